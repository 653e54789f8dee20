#include "runtime/core/diag.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

void diag_sink_init(diag_sink *s) { memset(s, 0, sizeof *s); }

void diag_sink_free(diag_sink *s)
{
    for (size_t i = 0; i < s->count; i++) {
        free(s->items[i].file);
        free(s->items[i].message);
        free(s->items[i].source_line);
    }
    free(s->items);
    memset(s, 0, sizeof *s);
}

static char *dup_or_null(const char *t) { return t ? strdup(t) : NULL; }

static int diag_vadd(diag_sink *s, diag_level level, const char *file, int line, int col,
                     const char *fmt, va_list ap)
{
    if (!s) return level == DIAG_ERROR ? -1 : 0; /* a NULL sink discards */
    if (level == DIAG_ERROR) s->errors++;
    if (level == DIAG_WARNING) s->warnings++;
    int rc = level == DIAG_ERROR ? -1 : 0;
    if (level == DIAG_ERROR && s->max_errors && s->errors > s->max_errors) return rc;
    if (s->count == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 8;
        diag *items = realloc(s->items, cap * sizeof *items);
        if (!items) return rc; /* out of memory: the count still says an error happened */
        s->items = items;
        s->cap = cap;
    }
    char msg[1024];
    vsnprintf(msg, sizeof msg, fmt, ap);
    diag *d = &s->items[s->count++];
    memset(d, 0, sizeof *d);
    d->level = level;
    d->file = dup_or_null(file);
    d->line = line;
    d->col = col;
    d->message = strdup(msg);
    return rc;
}

int diag_add(diag_sink *s, diag_level level, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = diag_vadd(s, level, file, line, col, fmt, ap);
    va_end(ap);
    return rc;
}

int diag_error(diag_sink *s, const char *file, int line, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = diag_vadd(s, DIAG_ERROR, file, line, col, fmt, ap);
    va_end(ap);
    return rc;
}

void diag_attach_source(diag_sink *s, const char *line_start, size_t line_len, int span)
{
    if (!s || !s->count || !line_start) return;
    diag *d = &s->items[s->count - 1];
    free(d->source_line);
    d->source_line = strndup(line_start, line_len);
    d->span = span < 1 ? 1 : span;
}

static const char *level_name(diag_level l)
{
    return l == DIAG_ERROR ? "error" : l == DIAG_WARNING ? "warning" : "note";
}

void diag_format(const diag *d, char *buf, size_t size)
{
    if (!size) return;
    const char *file = d->file ? d->file : "<input>";
    if (d->line > 0 && d->col > 0)
        snprintf(buf, size, "%s:%d:%d: %s: %s", file, d->line, d->col, level_name(d->level), d->message);
    else if (d->line > 0)
        snprintf(buf, size, "%s:%d: %s: %s", file, d->line, level_name(d->level), d->message);
    else
        snprintf(buf, size, "%s: %s: %s", file, level_name(d->level), d->message);
}

const char *diag_first_error(const diag_sink *s, char *buf, size_t size)
{
    if (size) buf[0] = 0;
    for (size_t i = 0; i < s->count; i++)
        if (s->items[i].level == DIAG_ERROR) {
            diag_format(&s->items[i], buf, size);
            break;
        }
    return buf;
}

void diag_print(const diag_sink *s, FILE *out)
{
    char line[1400];
    for (size_t i = 0; i < s->count; i++) {
        const diag *d = &s->items[i];
        diag_format(d, line, sizeof line);
        fprintf(out, "%s\n", line);
        if (d->source_line && d->col > 0) {
            fprintf(out, "  %s\n  ", d->source_line);
            /* keep tabs so the caret lines up under tab-indented source */
            for (int c = 1; c < d->col && d->source_line[c - 1]; c++)
                fputc(d->source_line[c - 1] == '\t' ? '\t' : ' ', out);
            fputc('^', out);
            for (int k = 1; k < d->span; k++) fputc('~', out);
            fputc('\n', out);
        }
    }
    if (s->max_errors && s->errors > s->max_errors)
        fprintf(out, "(%zu more errors not shown)\n", s->errors - s->max_errors);
}
