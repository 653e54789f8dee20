#include "runtime/core/json_out.h"

#include <math.h>

void jout_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\') fprintf(out, "\\%c", *p);
        else if (*p < 0x20) fprintf(out, "\\u%04x", *p);
        else fputc(*p, out);
    }
    fputc('"', out);
}

void jout_number(FILE *out, double v)
{
    if (!isfinite(v)) fputs("null", out);
    else fprintf(out, "%.6g", v == 0 ? 0.0 : v); /* no "-0" */
}

void jout_key(FILE *out, const char *key)
{
    jout_string(out, key);
    fputs(": ", out);
}
