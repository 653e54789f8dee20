/* ast.c — freeing, names, diagnostics at spans, and the small lexical tables
 * (units, edit distance) shared by the front end. */
#include <ctype.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "grammar/ast.h"
#include "grammar/grammar.h"
#include "grammar/internal.h"

void astb_np_free(ast_np *np)
{
    if (!np) return;
    for (size_t i = 0; i < np->nwords; i++) {
        free(np->words[i].text);
        free(np->words[i].lower);
    }
    free(np->words);
    free(np->text);
    free(np);
}

void astb_list_free(ast_np_list *l)
{
    if (!l) return;
    for (size_t i = 0; i < l->count; i++) astb_np_free(l->items[i]);
    free(l->items);
    free(l);
}

void astb_quantity_free(ast_quantity *q)
{
    if (!q) return;
    free(q->unit);
    free(q->text);
    free(q);
}

void astb_mod_free(ast_mod *m)
{
    if (!m) return;
    astb_np_free(m->np);
    astb_list_free(m->list);
    astb_quantity_free(m->qty);
    free(m);
}

void astb_instr_free(ast_instr *in)
{
    if (!in) return;
    free(in->verb);
    astb_np_free(in->object);
    astb_np_free(in->target);
    astb_np_free(in->from);
    for (size_t i = 0; i < in->via.count; i++) astb_np_free(in->via.items[i]);
    free(in->via.items);
    astb_np_free(in->facing_object);
    astb_quantity_free(in->facing_angle);
    astb_quantity_free(in->amount);
    astb_np_free(in->tool);
    free(in);
}

void ast_plan_free(ast_plan *plan)
{
    if (!plan) return;
    for (size_t i = 0; i < plan->count; i++) astb_instr_free(plan->items[i]);
    free(plan->items);
    free(plan->scene);
    free(plan->source);
    free(plan->file);
    free(plan);
}

const char *ast_kind_name(ast_kind k)
{
    static const char *const names[] = {
        [AST_WALK] = "walk",         [AST_TURN] = "turn",     [AST_TURN_TO] = "turn-to",
        [AST_SIDESTEP] = "sidestep", [AST_PICK] = "pick",     [AST_PLACE] = "place",
        [AST_CARRY] = "carry",       [AST_INSERT] = "insert", [AST_SCREW] = "screw",
        [AST_TRANSFER] = "transfer", [AST_LOOK] = "look",     [AST_WAIT] = "wait",
    };
    return (unsigned)k < sizeof names / sizeof names[0] ? names[k] : "?";
}

const char *ast_hand_name(ast_hand h)
{
    switch (h) {
    case AST_HAND_LEFT: return "left";
    case AST_HAND_RIGHT: return "right";
    case AST_HAND_BOTH: return "both";
    case AST_HAND_ANY: break;
    }
    return "any";
}

const char *ast_side_name(ast_side s)
{
    return s == AST_SIDE_LEFT ? "left" : s == AST_SIDE_RIGHT ? "right" : "none";
}

const char *ast_prep_name(ast_prep p)
{
    switch (p) {
    case AST_PREP_ON: return "on";
    case AST_PREP_IN: return "in";
    case AST_PREP_AT: return "at";
    case AST_PREP_NONE: break;
    }
    return "none";
}

const char *ast_qty_kind_name(ast_qty_kind k)
{
    return k == AST_QTY_DISTANCE ? "distance" : k == AST_QTY_ANGLE ? "angle" : "duration";
}

/* ---------------------------------------------------------------- diagnostics */

/* Lines longer than this are not echoed under the message. */
enum { DIAG_MAX_ECHO = 1000 };

int grammar_vdiag(diag_sink *d, const char *src, size_t len, diag_level level, ast_span at,
                  const char *fmt, va_list ap)
{
    char msg[900];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t kept = d->count;
    int rc = diag_add(d, level, at.file, at.line, at.col, "%s", msg);
    /* The sink drops errors past its limit: attach only to what it kept. */
    if (d->count == kept || !src || at.offset > len || at.col > DIAG_MAX_ECHO) return rc;
    const char *start = src + at.offset, *end = src + at.offset;
    while (start > src && start[-1] != '\n') start--;
    while (end < src + len && *end != '\n' && end - start < 4 * DIAG_MAX_ECHO) end++;
    const char *line_end = end;
    if (line_end > start && line_end[-1] == '\r') line_end--;
    /* caret width in characters, clipped to the line */
    const char *stop = src + at.offset + at.length;
    if (stop > line_end) stop = line_end;
    int width = 0;
    for (const char *p = src + at.offset; p < stop; p++)
        if (((unsigned char)*p & 0xC0) != 0x80) width++;
    diag_attach_source(d, start, (size_t)(line_end - start), width);
    return rc;
}

int grammar_diag(diag_sink *d, const char *src, size_t len, diag_level level, ast_span at,
                 const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = grammar_vdiag(d, src, len, level, at, fmt, ap);
    va_end(ap);
    return rc;
}

int ast_diag(diag_sink *d, const ast_plan *plan, diag_level level, ast_span at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = grammar_vdiag(d, plan ? plan->source : NULL, plan ? plan->source_len : 0, level, at, fmt, ap);
    va_end(ap);
    return rc;
}

/* ---------------------------------------------------------------- tables */

/* A swap of two neighbours costs one edit, as typists make them. */
size_t grammar_edit_distance(const char *a, const char *b, size_t cap)
{
    size_t la = strlen(a), lb = strlen(b);
    if (la > 127 || lb > 127) return cap + 1;
    if ((la > lb ? la - lb : lb - la) > cap) return cap + 1;
    size_t rows[3][128], *prev2 = rows[0], *prev = rows[1], *cur = rows[2];
    for (size_t j = 0; j <= lb; j++) prev[j] = j;
    for (size_t i = 1; i <= la; i++) {
        cur[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            int ca = tolower((unsigned char)a[i - 1]), cb = tolower((unsigned char)b[j - 1]);
            size_t best = prev[j - 1] + (ca != cb);
            if (prev[j] + 1 < best) best = prev[j] + 1;
            if (cur[j - 1] + 1 < best) best = cur[j - 1] + 1;
            if (i > 1 && j > 1 && ca == tolower((unsigned char)b[j - 2]) && tolower((unsigned char)a[i - 2]) == cb &&
                prev2[j - 2] + 1 < best)
                best = prev2[j - 2] + 1;
            cur[j] = best;
        }
        size_t *t = prev2;
        prev2 = prev;
        prev = cur;
        cur = t;
    }
    return prev[lb] > cap ? cap + 1 : prev[lb];
}

static const struct {
    const char *name;
    ast_qty_kind kind;
    double scale;
} units[] = {
    {"m", AST_QTY_DISTANCE, 1},          {"metre", AST_QTY_DISTANCE, 1},
    {"metres", AST_QTY_DISTANCE, 1},     {"meter", AST_QTY_DISTANCE, 1},
    {"meters", AST_QTY_DISTANCE, 1},     {"cm", AST_QTY_DISTANCE, 0.01},
    {"centimetre", AST_QTY_DISTANCE, 0.01}, {"centimetres", AST_QTY_DISTANCE, 0.01},
    {"centimeter", AST_QTY_DISTANCE, 0.01}, {"centimeters", AST_QTY_DISTANCE, 0.01},
    {"mm", AST_QTY_DISTANCE, 0.001},     {"millimetre", AST_QTY_DISTANCE, 0.001},
    {"millimetres", AST_QTY_DISTANCE, 0.001}, {"millimeter", AST_QTY_DISTANCE, 0.001},
    {"millimeters", AST_QTY_DISTANCE, 0.001},
    {"deg", AST_QTY_ANGLE, 1},           {"degree", AST_QTY_ANGLE, 1},
    {"degrees", AST_QTY_ANGLE, 1},       {"\xc2\xb0", AST_QTY_ANGLE, 1},
    {"s", AST_QTY_DURATION, 1},          {"sec", AST_QTY_DURATION, 1},
    {"secs", AST_QTY_DURATION, 1},       {"second", AST_QTY_DURATION, 1},
    {"seconds", AST_QTY_DURATION, 1},    {"ms", AST_QTY_DURATION, 0.001},
};

int grammar_unit_lookup(const char *text, size_t len, ast_qty_kind *kind, double *scale)
{
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strlen(units[i].name) == len && strncasecmp(units[i].name, text, len) == 0) {
            *kind = units[i].kind;
            *scale = units[i].scale;
            return 0;
        }
    return -1;
}

/* The closest unit spelling within edit distance 1, for "did you mean". */
const char *grammar_unit_suggest(const char *text)
{
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strlen(units[i].name) > 1 && grammar_edit_distance(text, units[i].name, 1) <= 1)
            return units[i].name;
    return NULL;
}
