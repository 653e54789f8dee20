/* build.c — AST constructors called by the grammar actions (parser.y).
 *
 * Every constructor owns its pointer arguments: on failure it frees them,
 * reports through the context's sink and returns NULL, and a NULL argument
 * (an error already reported below) makes the enclosing node NULL too, so a
 * broken sentence never reaches the plan. */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "grammar/internal.h"
#include "parser.h"

static void *error_at(grammar_ctx *c, ast_span at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static void *error_at(grammar_ctx *c, ast_span at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    grammar_vdiag(c->d, c->plan->source, c->plan->source_len, DIAG_ERROR, at, fmt, ap);
    va_end(ap);
    return NULL;
}

static void *alloc(grammar_ctx *c, size_t size)
{
    void *p = calloc(1, size);
    if (!p) c->oom = 1;
    return p;
}

static char *dup_n(grammar_ctx *c, const char *s, size_t n)
{
    char *p = malloc(n + 1);
    if (!p) {
        c->oom = 1;
        return NULL;
    }
    memcpy(p, s, n);
    p[n] = 0;
    return p;
}

static char *dup_lower(grammar_ctx *c, const char *s, size_t n)
{
    char *p = dup_n(c, s, n);
    for (size_t i = 0; p && i < n; i++) p[i] = (char)tolower((unsigned char)p[i]);
    return p;
}

/* Grows an array whose capacity is the next power of two of its count. */
static int grow(grammar_ctx *c, void **items, size_t count, size_t elem)
{
    if (count && (count & (count - 1))) return 0;
    void *p = realloc(*items, (count ? 2 * count : 1) * elem);
    if (!p) {
        c->oom = 1;
        return -1;
    }
    *items = p;
    return 0;
}

/* The span from the start of a to the end of b. */
static ast_span join(ast_span a, ast_span b)
{
    ast_span s = a;
    s.length = b.offset + b.length - a.offset;
    return s;
}


/* ---------------------------------------------------------------- noun phrases */

static int looks_like_id(const grammar_token *t)
{
    if (t->kind == TK_NUMBER) return 1;
    for (size_t i = 0; i < t->at.length; i++)
        if (isdigit((unsigned char)t->text[i])) return 1;
    return t->at.length == 1 && isupper((unsigned char)t->text[0]);
}

ast_np *astb_words_start(grammar_ctx *c, const grammar_token *w)
{
    ast_np *np = alloc(c, sizeof *np);
    if (!np) return NULL;
    np->kind = AST_NP_WORDS;
    np->span = w->at;
    np->ident = -1;
    return astb_words_add(c, np, w);
}

ast_np *astb_words_add(grammar_ctx *c, ast_np *np, const grammar_token *w)
{
    if (!np) return NULL;
    if (grow(c, (void **)&np->words, np->nwords, sizeof *np->words) < 0) {
        astb_np_free(np);
        return NULL;
    }
    ast_word *word = &np->words[np->nwords];
    memset(word, 0, sizeof *word);
    word->text = dup_n(c, w->text, w->at.length);
    word->lower = dup_lower(c, w->text, w->at.length);
    np->nwords++; /* counted before the check so astb_np_free sees it */
    if (!word->text || !word->lower) {
        astb_np_free(np);
        return NULL;
    }
    word->is_number = w->kind == TK_NUMBER;
    word->looks_like_id = looks_like_id(w);
    word->span = w->at;
    np->span = join(np->span, w->at);
    return np;
}

ast_np *astb_np_finish(grammar_ctx *c, const grammar_token *the, ast_np *np)
{
    if (!np) return NULL;
    if (the) {
        np->has_article = 1;
        np->span = join(the->at, np->span);
    }
    size_t n = np->nwords;
    np->ident = n >= 2 && np->words[n - 1].looks_like_id ? (int)(n - 1) : -1;
    np->noun = np->ident >= 0 ? n - 2 : n - 1;
    size_t len = the ? the->at.length : 0;
    for (size_t i = 0; i < n; i++) len += strlen(np->words[i].text) + 1;
    np->text = malloc(len + 1);
    if (!np->text) {
        c->oom = 1;
        astb_np_free(np);
        return NULL;
    }
    char *p = np->text;
    if (the) p = (char *)memcpy(p, the->text, the->at.length) + the->at.length;
    for (size_t i = 0; i < n; i++) {
        if (p != np->text) *p++ = ' ';
        p = stpcpy(p, np->words[i].text);
    }
    return np;
}

ast_np *astb_np_pronoun(grammar_ctx *c, const grammar_token *t)
{
    ast_np *np = alloc(c, sizeof *np);
    if (!np) return NULL;
    np->kind = t->kind == TK_IT ? AST_NP_IT : AST_NP_THEM;
    np->span = t->at;
    np->ident = -1;
    np->text = dup_lower(c, t->text, t->at.length);
    if (!np->text) {
        astb_np_free(np);
        return NULL;
    }
    return np;
}

/* The contents of a string token up to its closing quote, with \" and \\
 * decoded (the lexer has reported other escapes and a missing quote). */
static char *string_value(grammar_ctx *c, const grammar_token *t)
{
    const char *s = t->text + 1, *end = t->text + t->at.length;
    char *out = dup_n(c, s, (size_t)(end - s));
    if (!out) return NULL;
    char *w = out;
    for (const char *r = s; r < end && *r != '"'; r++) {
        if (*r == '\\' && r + 1 < end) r++;
        *w++ = *r;
    }
    *w = 0;
    return out;
}

ast_np *astb_np_name(grammar_ctx *c, const grammar_token *str)
{
    char *name = string_value(c, str);
    if (!name) return NULL;
    if (!*name) {
        free(name);
        return error_at(c, str->at, "empty name \"\"");
    }
    ast_np *np = alloc(c, sizeof *np);
    if (!np) {
        free(name);
        return NULL;
    }
    np->kind = AST_NP_NAME;
    np->span = str->at;
    np->ident = -1;
    np->text = name;
    return np;
}

ast_np_list *astb_list_start(grammar_ctx *c, ast_np *np)
{
    if (!np) return NULL;
    ast_np_list *l = alloc(c, sizeof *l);
    if (!l) {
        astb_np_free(np);
        return NULL;
    }
    return astb_list_add(c, l, np);
}

ast_np_list *astb_list_add(grammar_ctx *c, ast_np_list *l, ast_np *np)
{
    if (!l || !np || grow(c, (void **)&l->items, l->count, sizeof *l->items) < 0) {
        astb_list_free(l);
        astb_np_free(np);
        return NULL;
    }
    l->items[l->count++] = np;
    return l;
}

/* ---------------------------------------------------------------- quantities */

/* A number token's value; NUMBER tokens are [-]digits[.digits]. */
static int number_value(grammar_ctx *c, const grammar_token *t, double *out)
{
    char buf[64];
    if (t->at.length >= sizeof buf) {
        error_at(c, t->at, "number '%.20s...' is too long", t->text);
        return -1;
    }
    memcpy(buf, t->text, t->at.length);
    buf[t->at.length] = 0;
    *out = strtod(buf, NULL);
    if (!isfinite(*out)) {
        error_at(c, t->at, "number '%s' is too large", buf);
        return -1;
    }
    return 0;
}

ast_quantity *astb_quantity(grammar_ctx *c, const grammar_token *num, const grammar_token *unit)
{
    double number;
    if (number_value(c, num, &number) < 0) return NULL;
    if (!unit)
        return error_at(c, num->at, "missing unit after '%.*s' (m, cm, mm, deg, °, s)", (int)num->at.length,
                        num->text);
    ast_qty_kind kind;
    double scale;
    if (grammar_unit_lookup(unit->text, unit->at.length, &kind, &scale) < 0) {
        char name[64];
        snprintf(name, sizeof name, "%.*s", (int)unit->at.length, unit->text);
        const char *hint = grammar_unit_suggest(name);
        if (hint) return error_at(c, unit->at, "unknown unit '%s'; did you mean '%s'?", name, hint);
        return error_at(c, unit->at, "unknown unit '%s' (m, cm, mm, deg, °, s)", name);
    }
    ast_quantity *q = alloc(c, sizeof *q);
    if (!q) return NULL;
    q->kind = kind;
    q->number = number;
    q->value = number * scale;
    q->span = join(num->at, unit->at);
    q->unit = dup_n(c, unit->text, unit->at.length);
    int attached = unit->at.offset == num->at.offset + num->at.length;
    size_t n = num->at.length + !attached + unit->at.length;
    q->text = malloc(n + 1);
    if (!q->unit || !q->text) {
        c->oom = 1;
        astb_quantity_free(q);
        return NULL;
    }
    snprintf(q->text, n + 1, "%.*s%s%.*s", (int)num->at.length, num->text, attached ? "" : " ",
             (int)unit->at.length, unit->text);
    return q;
}

/* Checks a quantity's kind for a role ("'turn' needs an angle"). */
static ast_quantity *expect_kind(grammar_ctx *c, ast_quantity *q, ast_qty_kind kind, const char *who)
{
    if (!q || q->kind == kind) return q;
    const char *article = kind == AST_QTY_ANGLE ? "an" : "a";
    error_at(c, q->span, "'%s' needs %s %s, not the %s '%s'", who, article, ast_qty_kind_name(kind),
             ast_qty_kind_name(q->kind), q->text);
    astb_quantity_free(q);
    return NULL;
}

static ast_quantity *expect_positive(grammar_ctx *c, ast_quantity *q, const char *what)
{
    if (!q || q->value > 0) return q;
    error_at(c, q->span, "%s must be positive, not '%s'", what, q->text);
    astb_quantity_free(q);
    return NULL;
}

/* ---------------------------------------------------------------- modifiers */

static ast_mod *mod_new(grammar_ctx *c, mod_kind kind, const grammar_token *kw)
{
    ast_mod *m = alloc(c, sizeof *m);
    if (!m) return NULL;
    m->kind = kind;
    m->at = kw->at;
    return m;
}

ast_mod *astb_mod_np(grammar_ctx *c, mod_kind kind, const grammar_token *kw, ast_np *np)
{
    if (!np) return NULL;
    ast_mod *m = mod_new(c, kind, kw);
    if (!m) {
        astb_np_free(np);
        return NULL;
    }
    m->np = np;
    m->at = join(kw->at, np->span);
    return m;
}

ast_mod *astb_mod_via(grammar_ctx *c, const grammar_token *kw, ast_np_list *l)
{
    if (!l) return NULL;
    ast_mod *m = mod_new(c, MOD_VIA, kw);
    if (!m) {
        astb_list_free(l);
        return NULL;
    }
    m->list = l;
    m->at = join(kw->at, l->items[l->count - 1]->span);
    return m;
}

ast_mod *astb_mod_facing_angle(grammar_ctx *c, const grammar_token *kw, ast_quantity *q)
{
    q = expect_kind(c, q, AST_QTY_ANGLE, "facing");
    if (!q) return NULL;
    ast_mod *m = mod_new(c, MOD_FACING, kw);
    if (!m) {
        astb_quantity_free(q);
        return NULL;
    }
    m->qty = q;
    m->at = join(kw->at, q->span);
    return m;
}

ast_mod *astb_mod_hand(grammar_ctx *c, const grammar_token *with, const grammar_token *side,
                       const grammar_token *last)
{
    ast_mod *m = mod_new(c, MOD_HAND, with);
    if (!m) return NULL;
    m->hand = side->kind == TK_LEFT ? AST_HAND_LEFT : side->kind == TK_RIGHT ? AST_HAND_RIGHT : AST_HAND_BOTH;
    m->at = join(with->at, last->at);
    return m;
}

ast_mod *astb_mod_turns(grammar_ctx *c, const grammar_token *with, const grammar_token *num,
                        const grammar_token *last)
{
    double turns;
    if (number_value(c, num, &turns) < 0) return NULL;
    if (turns <= 0) return error_at(c, num->at, "the number of turns must be positive");
    ast_mod *m = mod_new(c, MOD_TURNS, with);
    if (!m) return NULL;
    m->turns = turns;
    m->at = join(with->at, last->at);
    return m;
}

ast_instr *astb_mods_empty(grammar_ctx *c) { return alloc(c, sizeof(ast_instr)); }

ast_instr *astb_mods_add(grammar_ctx *c, ast_instr *in, ast_mod *m)
{
    if (!in || !m) {
        astb_instr_free(in);
        astb_mod_free(m);
        return NULL;
    }
    const char *twice = NULL;
    switch (m->kind) {
    case MOD_FROM:
        if (in->from) twice = "'from' is given twice";
        else in->from = m->np, m->np = NULL;
        break;
    case MOD_VIA:
        if (in->via.count) twice = "'via' is given twice; list every place in one 'via' (A, B and C)";
        else in->via = *m->list, free(m->list), m->list = NULL;
        break;
    case MOD_FACING:
        if (in->facing_object || in->facing_angle) twice = "'facing' is given twice";
        else in->facing_object = m->np, in->facing_angle = m->qty, m->np = NULL, m->qty = NULL;
        break;
    case MOD_HAND:
        if (in->hand != AST_HAND_ANY) twice = "the hand is given twice";
        else in->hand = m->hand, in->hand_span = m->at;
        break;
    case MOD_USING:
        if (in->tool) twice = "'using' is given twice";
        else in->tool = m->np, m->np = NULL;
        break;
    case MOD_TURNS:
        if (in->turns > 0) twice = "the number of turns is given twice";
        else in->turns = m->turns, in->turns_span = m->at;
        break;
    }
    if (twice) {
        error_at(c, m->at, "%s", twice);
        astb_instr_free(in);
        in = NULL;
    }
    astb_mod_free(m);
    return in;
}

/* ---------------------------------------------------------------- instructions */

/* Starts an instruction from its verb (and a second verb word, "pick up").
 * Takes over mods when given; NULL mods means an error was reported. */
static ast_instr *instr_begin(grammar_ctx *c, ast_kind kind, const grammar_token *v, const grammar_token *v2,
                              ast_instr *mods, int has_mods)
{
    ast_instr *in = has_mods ? mods : alloc(c, sizeof *in);
    if (!in) return NULL;
    in->kind = kind;
    in->span = v->at;
    size_t n = v->at.length + (v2 ? 1 + v2->at.length : 0);
    in->verb = malloc(n + 1);
    if (!in->verb) {
        c->oom = 1;
        astb_instr_free(in);
        return NULL;
    }
    snprintf(in->verb, n + 1, "%.*s%s%.*s", (int)v->at.length, v->text, v2 ? " " : "", v2 ? (int)v2->at.length : 0,
             v2 ? v2->text : "");
    for (char *p = in->verb; *p; p++) *p = (char)tolower((unsigned char)*p);
    return in;
}

static ast_side side_of(const grammar_token *t) { return t->kind == TK_LEFT ? AST_SIDE_LEFT : AST_SIDE_RIGHT; }

/* Frees everything and returns 0 when any required operand is missing. */
static int all_present(ast_instr *mods, int has_mods, ast_np *a, ast_np *b, int need_b)
{
    if ((has_mods && !mods) || !a || (need_b && !b)) {
        astb_instr_free(mods);
        astb_np_free(a);
        astb_np_free(b);
        return 0;
    }
    return 1;
}

/* An instruction with one noun-phrase operand, which the caller stores once
 * the instruction exists; frees the operand when it does not. */
static ast_instr *np_instr(grammar_ctx *c, ast_kind kind, const grammar_token *v, const grammar_token *v2,
                           ast_np *np, ast_instr *mods, int has_mods)
{
    if (!all_present(mods, has_mods, np, NULL, 0)) return NULL;
    ast_instr *in = instr_begin(c, kind, v, v2, mods, has_mods);
    if (!in) astb_np_free(np);
    return in;
}

/* An instruction whose operand is a (checked or absent) quantity. */
static ast_instr *amount_instr(grammar_ctx *c, ast_kind kind, const grammar_token *v, ast_quantity *q)
{
    ast_instr *in = instr_begin(c, kind, v, NULL, NULL, 0);
    if (!in) {
        astb_quantity_free(q);
        return NULL;
    }
    in->amount = q;
    return in;
}

ast_instr *astb_walk(grammar_ctx *c, const grammar_token *v, ast_np *place, ast_instr *mods)
{
    ast_instr *in = np_instr(c, AST_WALK, v, NULL, place, mods, 1);
    if (in) in->target = place;
    return in;
}

ast_instr *astb_turn(grammar_ctx *c, const grammar_token *v, const grammar_token *side, ast_quantity *q,
                     int has_angle)
{
    if (has_angle) {
        q = expect_kind(c, q, AST_QTY_ANGLE, "turn");
        if (q && (q->value <= 0 || q->value > 360)) {
            error_at(c, q->span, "a turn angle must be more than 0 and at most 360 degrees, not '%s'", q->text);
            astb_quantity_free(q);
            q = NULL;
        }
        if (!q) return NULL;
    }
    ast_instr *in = amount_instr(c, AST_TURN, v, q);
    if (in) in->side = side_of(side);
    return in;
}

ast_instr *astb_turn_to(grammar_ctx *c, const grammar_token *v, ast_np *object)
{
    ast_instr *in = np_instr(c, AST_TURN_TO, v, NULL, object, NULL, 0);
    if (in) in->object = object;
    return in;
}

ast_instr *astb_sidestep(grammar_ctx *c, const grammar_token *v, const grammar_token *side, ast_quantity *q)
{
    q = expect_positive(c, expect_kind(c, q, AST_QTY_DISTANCE, "sidestep"), "a sidestep distance");
    if (!q) return NULL;
    ast_instr *in = amount_instr(c, AST_SIDESTEP, v, q);
    if (in) in->side = side_of(side);
    return in;
}

ast_instr *astb_pick(grammar_ctx *c, const grammar_token *v, const grammar_token *up, ast_np *object,
                     ast_instr *mods)
{
    ast_instr *in = np_instr(c, AST_PICK, v, up, object, mods, 1);
    if (in) in->object = object;
    return in;
}

static ast_instr *two_operands(grammar_ctx *c, ast_kind kind, const grammar_token *v, ast_np *object,
                               ast_np *target, ast_instr *mods)
{
    if (!all_present(mods, 1, object, target, 1)) return NULL;
    ast_instr *in = instr_begin(c, kind, v, NULL, mods, 1);
    if (!in) {
        astb_np_free(object);
        astb_np_free(target);
        return NULL;
    }
    in->object = object;
    in->target = target;
    return in;
}

ast_instr *astb_place(grammar_ctx *c, const grammar_token *v, ast_np *object, const grammar_token *prep,
                      ast_np *place, ast_instr *mods)
{
    ast_instr *in = two_operands(c, AST_PLACE, v, object, place, mods);
    if (in) in->prep = prep->kind == TK_ON ? AST_PREP_ON : prep->kind == TK_IN ? AST_PREP_IN : AST_PREP_AT;
    return in;
}

ast_instr *astb_carry(grammar_ctx *c, const grammar_token *v, ast_np *object, ast_np *place, ast_instr *mods)
{
    return two_operands(c, AST_CARRY, v, object, place, mods);
}

ast_instr *astb_insert(grammar_ctx *c, ast_kind kind, const grammar_token *v, ast_np *object, ast_np *into,
                       ast_instr *mods)
{
    return two_operands(c, kind, v, object, into, mods);
}

ast_instr *astb_transfer(grammar_ctx *c, const grammar_token *v, ast_np *object, const grammar_token *side)
{
    ast_instr *in = np_instr(c, AST_TRANSFER, v, NULL, object, NULL, 0);
    if (!in) return NULL;
    in->object = object;
    in->hand = side->kind == TK_LEFT ? AST_HAND_LEFT : AST_HAND_RIGHT;
    in->hand_span = side->at;
    return in;
}

ast_instr *astb_look(grammar_ctx *c, const grammar_token *v, ast_np *object)
{
    ast_instr *in = np_instr(c, AST_LOOK, v, NULL, object, NULL, 0);
    if (in) in->object = object;
    return in;
}

ast_instr *astb_wait(grammar_ctx *c, const grammar_token *v, ast_quantity *q)
{
    q = expect_positive(c, expect_kind(c, q, AST_QTY_DURATION, "wait"), "a wait duration");
    if (!q) return NULL;
    return amount_instr(c, AST_WAIT, v, q);
}

/* ---------------------------------------------------------------- sentences */

void astb_sentence(grammar_ctx *c, ast_instr *in, const grammar_token *dot)
{
    if (!in) return;
    in->span = join(in->span, dot->at);
    ast_plan *p = c->plan;
    if (grow(c, (void **)&p->items, p->count, sizeof *p->items) < 0) {
        astb_instr_free(in);
        return;
    }
    p->items[p->count++] = in;
}

void astb_scene(grammar_ctx *c, const grammar_token *kw, const grammar_token *name, const grammar_token *dot)
{
    ast_plan *p = c->plan;
    if (p->scene) {
        error_at(c, kw->at, "the scene is already named \"%s\" at line %d", p->scene, p->scene_span.line);
        return;
    }
    if (p->count) {
        error_at(c, kw->at, "the scene header must come before the first instruction");
        return;
    }
    char *value = string_value(c, name);
    if (!value) return;
    if (!*value) {
        free(value);
        error_at(c, name->at, "empty scene name");
        return;
    }
    p->scene = value;
    p->scene_span = join(kw->at, dot->at);
}
