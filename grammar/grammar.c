/* grammar.c — the parse driver: feeds the lexer's tokens to the lemon parser,
 * diagnoses a missing '.', resynchronises after errors at instruction verbs,
 * and words syntax errors from what the parser could have accepted. */
#include <ctype.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "grammar/grammar.h"
#include "grammar/internal.h"
#include "parser.h"
#include "runtime/core/fileio.h"

/* ---------------------------------------------------------------- token classes */

static int is_verb(int k)
{
    return k == TK_WALK || k == TK_TURN || k == TK_SIDESTEP || k == TK_PICK || k == TK_PLACE || k == TK_PUT ||
           k == TK_CARRY || k == TK_INSERT || k == TK_SCREW || k == TK_TRANSFER || k == TK_LOOK ||
           k == TK_WAIT || k == TK_SCENE;
}

/* Verbs that also serve as words of a name ("the screw"): see %fallback. */
static int is_word_verb(int k) { return k == TK_PLACE || k == TK_INSERT || k == TK_SCREW; }

/* ---------------------------------------------------------------- syntax errors */

enum { MAX_KIND = TK_THEM + 1 };
_Static_assert(MAX_KIND <= 64, "grammar_ctx.expected is too small");

/* What a noun phrase after prev means in the current instruction. */
static const char *np_role(int verb, int prev)
{
    switch (prev) {
    case TK_TO: return verb == TK_TURN ? "an object" : "a place";
    case TK_VIA: case TK_COMMA: case TK_AND: case TK_FROM: return "a place";
    case TK_ON: case TK_IN: return "a place";
    case TK_AT: return verb == TK_LOOK ? "an object" : "a place";
    case TK_INTO: return "an object";
    case TK_USING: return "a tool";
    case TK_FACING: return "an object or an angle";
    default: return "an object";
    }
}

static const char *quantity_role(int verb)
{
    switch (verb) {
    case TK_WAIT: return "a duration (such as '2 s')";
    case TK_SIDESTEP: return "a distance (such as '30 cm')";
    default: return "an angle (such as '90 deg')";
    }
}

/* "'on', 'in' or 'at'": the tokens of the set in code order ('.' last), skipping the
 * words and numbers that would merely continue a noun phrase. */
static void list_expected(const int *ok, int skip_words, char *buf, size_t size)
{
    int kinds[MAX_KIND], n = 0;
    for (int k = 1; k < MAX_KIND; k++) {
        if (!ok[k] || k == TK_DOT) continue;
        if (skip_words && (k == TK_WORD || k == TK_NUMBER)) continue;
        /* keywords that fall back to WORD are accepted wherever words are */
        if (ok[TK_WORD] && k != TK_WORD && mc_parseFallback(k) == TK_WORD) continue;
        kinds[n++] = k;
    }
    if (ok[TK_DOT]) kinds[n++] = TK_DOT; /* "'via', 'facing' or '.'" reads best */
    buf[0] = 0;
    size_t used = 0;
    for (int i = 0; i < n && used < size; i++) {
        const char *sep = i == 0 ? "" : i == n - 1 ? " or " : ", ";
        char name[24];
        used += (size_t)snprintf(buf + used, size - used, "%s%s", sep, lexer_kind_name(kinds[i], name, sizeof name));
    }
}

static const char *const verb_names[] = {"walk", "turn", "sidestep", "pick", "place", "put", "carry",
                                         "insert", "screw", "transfer", "look", "wait", "scene"};

static const char *verb_suggest(const grammar_token *tok)
{
    char word[32];
    if (tok->kind != TK_WORD || tok->at.length >= sizeof word) return NULL;
    snprintf(word, sizeof word, "%.*s", (int)tok->at.length, tok->text);
    for (size_t i = 0; i < sizeof verb_names / sizeof verb_names[0]; i++)
        if (grammar_edit_distance(word, verb_names[i], 2) <= (strlen(word) > 4 ? 2u : 1u))
            return verb_names[i];
    return NULL;
}

/* The position just after a token, for "missing '.'" and end of input. */
static ast_span after(const grammar_token *t)
{
    ast_span s = t->at;
    const char *p = t->text;
    for (size_t i = 0; i < t->at.length; i++)
        if (((unsigned char)p[i] & 0xC0) != 0x80) s.col++;
    s.offset += s.length;
    s.length = 0;
    return s;
}

static void report(grammar_ctx *c, ast_span at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static void report(grammar_ctx *c, ast_span at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    grammar_vdiag(c->d, c->plan->source, c->plan->source_len, DIAG_ERROR, at, fmt, ap);
    va_end(ap);
}

static void missing_dot(grammar_ctx *c) { report(c, after(&c->prev), "missing '.' at end of instruction"); }

void grammar_syntax_error(grammar_ctx *c, int kind, const grammar_token *tok)
{
    int ok[MAX_KIND] = {0};
    for (int k = 1; k < MAX_KIND; k++) ok[k] = c->expected_valid ? c->expected[k] : mc_parse_accepts(c->parser, k);
    const grammar_token *prev = c->prev.kind ? &c->prev : NULL;
    ast_span at = kind == 0 && prev ? after(prev) : tok->at;
    char list[400];
    char ptext[64];
    if (prev) snprintf(ptext, sizeof ptext, "%.*s", (int)(prev->at.length < 40 ? prev->at.length : 40), prev->text);

    if (ok[TK_WALK] || !prev) { /* at the start of a sentence */
        const char *hint = verb_suggest(tok);
        if (hint)
            report(c, at, "unknown instruction '%.*s'; did you mean '%s'?", (int)tok->at.length, tok->text, hint);
        else if (tok->kind == TK_WORD)
            report(c, at, "unknown instruction '%.*s' (expected walk, turn, sidestep, pick, place, put, carry, "
                          "insert, screw, transfer, look or wait)", (int)tok->at.length, tok->text);
        else
            report(c, at, "expected an instruction before %s", lexer_kind_name(kind, list, sizeof list));
        return;
    }
    if (ok[TK_DOT] && (kind == 0 || tok->first_on_line)) {
        missing_dot(c);
        return;
    }
    if (ok[TK_BOTH]) {
        report(c, at, "expected 'the left hand', 'the right hand' or 'both hands'%s after '%s'",
               ok[TK_NUMBER] ? " or a number of turns" : "", ptext);
        return;
    }
    if (ok[TK_THE]) {
        report(c, at, "expected %s after '%s'", np_role(c->sentence_verb, prev->kind), ptext);
        return;
    }
    if (prev->kind == TK_THE && ok[TK_WORD]) {
        report(c, at, "expected a noun after '%s'", ptext);
        return;
    }
    if (ok[TK_STRING] && prev->kind == TK_SCENE) {
        report(c, at, "expected a quoted scene name after '%s', such as \"Assembly cell\"", ptext);
        return;
    }
    if (ok[TK_NUMBER] && !ok[TK_WORD]) {
        /* "wait 3kg" lexes as one word: name the unit */
        if (tok->kind == TK_WORD && tok->text[0] >= '0' && tok->text[0] <= '9') {
            size_t n = 0;
            while (n < tok->at.length && ((tok->text[n] >= '0' && tok->text[n] <= '9') || tok->text[n] == '.'))
                n++;
            report(c, at, "unknown unit '%.*s' (m, cm, mm, deg, °, s)", (int)(tok->at.length - n), tok->text + n);
            return;
        }
        report(c, at, "expected %s%s after '%s'", quantity_role(c->sentence_verb), ok[TK_DOT] ? " or '.'" : "",
               ptext);
        return;
    }
    list_expected(ok, prev->kind == TK_WORD || prev->kind == TK_NUMBER || mc_parseFallback(prev->kind), list,
                  sizeof list);
    if (kind == 0)
        report(c, at, "expected %s after '%s' before end of input", list, ptext);
    else
        report(c, at, "expected %s after '%s', not '%.*s'", list, ptext,
               (int)(tok->at.length < 40 ? tok->at.length : 40), tok->text);
}

/* ---------------------------------------------------------------- driver */

static void push(grammar_ctx *c, const grammar_token *t)
{
    if (!c->prev.kind || c->prev.kind == TK_DOT) c->sentence_verb = t->kind;
    c->expected_valid = !mc_parse_in_recovery(c->parser) && !mc_parse_accepts(c->parser, t->kind);
    for (int k = 1; c->expected_valid && k < MAX_KIND; k++) c->expected[k] = (unsigned char)mc_parse_accepts(c->parser, k);
    mc_parse(c->parser, t->kind, *t, c);
    c->prev = *t;
}

/* A '.' the writer left out, placed right after the previous token. */
static void push_dot(grammar_ctx *c)
{
    grammar_token dot = {TK_DOT, c->prev.text + c->prev.at.length, after(&c->prev), 0};
    push(c, &dot);
}

/* Feeds one token, handling the two places where the sentence structure is
 * clearer to the driver than to the LALR tables: a verb that cannot continue
 * the current sentence (a missing '.', or resynchronisation after an error),
 * and the end of input. */
static void feed(grammar_ctx *c, const grammar_token *t)
{
    int open = c->prev.kind && c->prev.kind != TK_DOT;
    if (t->kind == 0) {
        if (open && mc_parse_in_recovery(c->parser)) push_dot(c);
        else if (open && !mc_parse_accepts(c->parser, 0) && mc_parse_accepts(c->parser, TK_DOT)) {
            missing_dot(c);
            push_dot(c);
        }
        push(c, t);
        return;
    }
    /* A line-initial "screw" may start a sentence or continue a name: only
     * the line break decides, so such verbs count only at line starts. */
    int starts = is_verb(t->kind) && (!is_word_verb(t->kind) || t->first_on_line);
    if (open && starts) {
        if (mc_parse_in_recovery(c->parser)) {
            push_dot(c);
        } else if (mc_parse_accepts(c->parser, TK_DOT) && (t->first_on_line || !mc_parse_accepts(c->parser, t->kind))) {
            missing_dot(c);
            push_dot(c);
        }
    }
    size_t errors = c->d->errors;
    push(c, t);
    /* The verb caused an error and was discarded: start its sentence anew. */
    if (starts && c->d->errors != errors && mc_parse_in_recovery(c->parser)) {
        push_dot(c);
        push(c, t);
    }
}

int grammar_parse(const char *name, const char *text, size_t len, diag_sink *d, ast_plan **out)
{
    *out = NULL;
    size_t errors = d->errors;
    ast_plan *plan = calloc(1, sizeof *plan);
    void *parser = mc_parseAlloc(malloc);
    if (plan) {
        plan->file = strdup(name ? name : "<input>");
        plan->source = malloc(len + 1);
    }
    if (!plan || !parser || !plan->file || !plan->source) {
        ast_plan_free(plan);
        if (parser) mc_parseFree(parser, free);
        return diag_error(d, name, 0, 0, "out of memory");
    }
    if (len) memcpy(plan->source, text, len);
    plan->source[len] = 0;
    plan->source_len = len;

    grammar_ctx c = {.d = d, .plan = plan, .parser = parser};
    lexer lx;
    lexer_init(&lx, plan->file, plan->source, len, d);
    grammar_token t;
    do {
        lexer_next(&lx, &t);
        if (lx.stopped) {
            diag_add(d, DIAG_NOTE, plan->file, 0, 0, "too many errors; stopping after %d", GRAMMAR_MAX_ERRORS);
            break;
        }
        feed(&c, &t);
    } while (t.kind);
    mc_parseFree(parser, free);
    if (c.oom) diag_error(d, plan->file, 0, 0, "out of memory");
    if (c.overflow) diag_error(d, plan->file, 0, 0, "internal error: parser stack overflow");
    *out = plan;
    return d->errors == errors ? 0 : -1;
}

int grammar_parse_file(const char *path, diag_sink *d, ast_plan **out)
{
    char *text;
    size_t len;
    *out = NULL;
    if (file_read_all(path, GRAMMAR_MAX_SOURCE, &text, &len, d) < 0) return -1;
    int rc = grammar_parse(path, text, len, d, out);
    free(text);
    return rc;
}

/* ---------------------------------------------------------------- --emit=tokens */

/* "WORD", "NUMBER", ... or the keyword in capitals ("WALK"). */
static const char *kind_label(int kind, char *buf, size_t size)
{
    switch (kind) {
    case 0: return "EOF";
    case TK_DOT: return "DOT";
    case TK_COMMA: return "COMMA";
    case TK_WORD: return "WORD";
    case TK_NUMBER: return "NUMBER";
    case TK_STRING: return "STRING";
    case TK_DEGREE: return "DEGREE";
    default: break;
    }
    snprintf(buf, size, "%s", lexer_keyword(kind));
    for (char *p = buf; *p; p++) *p = (char)toupper((unsigned char)*p);
    return buf;
}

int grammar_dump_tokens(const char *name, const char *text, size_t len, FILE *out, diag_sink *d)
{
    size_t errors = d->errors;
    char *src = malloc(len + 1);
    if (!src) return diag_error(d, name, 0, 0, "out of memory");
    if (len) memcpy(src, text, len);
    src[len] = 0;
    lexer lx;
    lexer_init(&lx, name, src, len, d);
    grammar_token t;
    do {
        lexer_next(&lx, &t);
        if (t.kind == 0) {
            fprintf(out, "%d:%d EOF\n", t.at.line, t.at.col);
            break;
        }
        char label[16];
        fprintf(out, "%d:%d %s '", t.at.line, t.at.col, kind_label(t.kind, label, sizeof label));
        for (size_t i = 0; i < t.at.length; i++) {
            unsigned char ch = (unsigned char)t.text[i];
            if (ch == '\'' || ch == '\\') fprintf(out, "\\%c", ch);
            else if (ch < 0x20 || ch == 0x7F) fprintf(out, "\\x%02x", ch);
            else fputc(ch, out);
        }
        fputs("'\n", out);
    } while (t.kind);
    if (lx.stopped) diag_add(d, DIAG_NOTE, name, 0, 0, "too many errors; stopping after %d", GRAMMAR_MAX_ERRORS);
    free(src);
    return d->errors == errors ? 0 : -1;
}
