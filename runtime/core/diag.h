/* diag.h — the one error sink.
 *
 * Every reader, checker and compiler pass reports problems here as values; the
 * caller decides what to print.  A diagnostic prints as
 *     file:line:col: error: message
 * (line/col omitted when 0), optionally followed by the source line and a caret,
 * as compilers do. */
#ifndef MC_DIAG_H
#define MC_DIAG_H

#include <stddef.h>
#include <stdio.h>

typedef enum { DIAG_ERROR, DIAG_WARNING, DIAG_NOTE } diag_level;

typedef struct {
    diag_level level;
    char *file;        /* may be NULL */
    int line, col;     /* 1-based; 0 = unknown */
    int span;          /* caret width, >= 1 when a source line is kept */
    char *message;
    char *source_line; /* the offending line without its newline, or NULL */
} diag;

typedef struct {
    diag *items;
    size_t count, cap;
    size_t errors, warnings;
    size_t max_errors; /* 0 = unlimited; further errors are counted, not kept */
} diag_sink;

void diag_sink_init(diag_sink *s);
void diag_sink_free(diag_sink *s);

/* Adds a diagnostic (printf-style message). Returns -1 for errors, 0 otherwise,
 * so readers can write `return diag_error(...)`.  A NULL sink discards (for
 * callers that only need the return value). */
int diag_add(diag_sink *s, diag_level level, const char *file, int line, int col,
             const char *fmt, ...) __attribute__((format(printf, 6, 7)));
int diag_error(diag_sink *s, const char *file, int line, int col, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/* Attaches the source line and caret span to the last diagnostic added. */
void diag_attach_source(diag_sink *s, const char *line_start, size_t line_len, int span);

/* "file:line:col: error: message" into buf (always NUL-terminated). */
void diag_format(const diag *d, char *buf, size_t size);
/* Text of the first error, or "" — convenient for tests and one-line reports. */
const char *diag_first_error(const diag_sink *s, char *buf, size_t size);
/* Prints every diagnostic (with source line and caret where known). */
void diag_print(const diag_sink *s, FILE *out);

#endif
