/* json_out.h — the few pieces of JSON text the review reports print.
 *
 * Reports (motionc diff/eval --json) are written straight to a stream in a
 * fixed member order, so the same figures give the same bytes; reading JSON is
 * the IR module's business (jansson), this only writes. */
#ifndef MC_JSON_OUT_H
#define MC_JSON_OUT_H

#include <stdio.h>

/* A JSON string literal (quotes, backslashes and control characters escaped). */
void jout_string(FILE *out, const char *s);
/* A number with up to 6 significant digits; null when not finite. */
void jout_number(FILE *out, double v);
/* "key": (the key as a JSON string, then ": "). */
void jout_key(FILE *out, const char *key);

#endif
