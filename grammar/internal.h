/* internal.h — what the lexer, the lemon grammar and the AST constructors of
 * grammar/ share.  Not for use outside grammar/ (see grammar.h and ast.h). */
#ifndef MC_GRAMMAR_INTERNAL_H
#define MC_GRAMMAR_INTERNAL_H

#include <stdarg.h>
#include <stddef.h>

#include "grammar/ast.h"
#include "runtime/core/diag.h"

/* Errors after which the front end stops reporting (and lexing): a binary
 * file fed by mistake should not produce a million messages. */
#define GRAMMAR_MAX_ERRORS 100

/* A token, as in SQLite's tokenizer: a span of the source (text, at.length
 * bytes) plus its position.  kind is a TK_* code of parser.h, 0 at the end. */
typedef struct {
    int kind;
    const char *text;
    ast_span at;
    int first_on_line; /* no other token precedes it on its line */
} grammar_token;

/* ---------------------------------------------------------------- lexer */

typedef struct {
    const char *file;
    const char *src; /* src[len] must be '\0' (re2c's sentinel) */
    size_t len;
    const char *cur;
    const char *line_start;
    int line;
    const char *col_pos; /* columns are counted incrementally from here */
    int col_at;
    int token_on_line;   /* a token was already returned on this line */
    grammar_token pending; /* the unit of "30cm", returned next */
    int has_pending;
    diag_sink *d;
    size_t error_base;   /* d->errors when lexing started */
    int stopped;         /* gave up after GRAMMAR_MAX_ERRORS */
} lexer;

void lexer_init(lexer *lx, const char *file, const char *src, size_t len, diag_sink *d);
/* Next token into *t; returns t->kind (0 at end of input).  Lexical errors
 * are reported to the sink and the offending bytes skipped. */
int lexer_next(lexer *lx, grammar_token *t);
/* Display name of a token kind for messages: "'to'", "'.'", "a word"
 * (keywords are quoted into buf). */
const char *lexer_kind_name(int kind, char *buf, size_t size);
/* The keyword spelling of a kind ("walk"), or NULL for non-keywords. */
const char *lexer_keyword(int kind);

/* ---------------------------------------------------------------- diagnostics */

/* Reports at a span of src (NUL-terminated, len bytes), attaching the source
 * line and a caret clipped to the line. Returns -1 for errors, 0 otherwise. */
int grammar_vdiag(diag_sink *d, const char *src, size_t len, diag_level level, ast_span at,
                  const char *fmt, va_list ap);
int grammar_diag(diag_sink *d, const char *src, size_t len, diag_level level, ast_span at,
                 const char *fmt, ...) __attribute__((format(printf, 6, 7)));

/* Looks up a unit spelling (case-insensitive): kind and the factor to metres,
 * degrees or seconds.  Returns 0, or -1 for an unknown unit. */
int grammar_unit_lookup(const char *text, size_t len, ast_qty_kind *kind, double *scale);
/* A known unit within one edit of text ("dg" → "deg"), or NULL. */
const char *grammar_unit_suggest(const char *text);

/* ---------------------------------------------------------------- parse context */

typedef struct {
    diag_sink *d;
    ast_plan *plan;
    void *parser;        /* the lemon parser, for look-ahead queries */
    grammar_token prev;  /* last token given to the parser (kind 0: none) */
    int sentence_verb;   /* kind of the first token of the current sentence */
    /* What the parser could shift, sampled before a token it will reject:
     * default reductions on that token would otherwise shrink the set. */
    unsigned char expected[64];
    int expected_valid;
    int oom;
    int overflow;        /* parser stack overflow: cannot happen with this
                            left-recursive grammar, reported if it does */
} grammar_ctx;

/* A modifier of an instruction ("from the shelf", "with the left hand", ...)
 * before it is folded into the instruction. */
typedef enum { MOD_FROM, MOD_VIA, MOD_FACING, MOD_HAND, MOD_USING, MOD_TURNS } mod_kind;

typedef struct {
    mod_kind kind;
    ast_span at; /* the modifier's keyword */
    ast_np *np;
    ast_np_list *list;
    ast_quantity *qty;
    ast_hand hand;
    double turns;
} ast_mod;

/* Constructors called by the grammar actions.  Each takes ownership of its
 * pointer arguments (freeing them on failure) and returns NULL after
 * reporting an error; NULL arguments mean an error was already reported. */
ast_np *astb_words_start(grammar_ctx *c, const grammar_token *w);
ast_np *astb_words_add(grammar_ctx *c, ast_np *np, const grammar_token *w);
/* Completes a word phrase (optional "the"): text, span, noun/identifier split. */
ast_np *astb_np_finish(grammar_ctx *c, const grammar_token *the, ast_np *np);
ast_np *astb_np_pronoun(grammar_ctx *c, const grammar_token *t);
ast_np *astb_np_name(grammar_ctx *c, const grammar_token *str);
ast_np_list *astb_list_start(grammar_ctx *c, ast_np *np);
ast_np_list *astb_list_add(grammar_ctx *c, ast_np_list *l, ast_np *np);
ast_quantity *astb_quantity(grammar_ctx *c, const grammar_token *num, const grammar_token *unit);

ast_mod *astb_mod_np(grammar_ctx *c, mod_kind kind, const grammar_token *kw, ast_np *np);
ast_mod *astb_mod_via(grammar_ctx *c, const grammar_token *kw, ast_np_list *l);
ast_mod *astb_mod_facing_angle(grammar_ctx *c, const grammar_token *kw, ast_quantity *q);
ast_mod *astb_mod_hand(grammar_ctx *c, const grammar_token *with, const grammar_token *side,
                       const grammar_token *last);
ast_mod *astb_mod_turns(grammar_ctx *c, const grammar_token *with, const grammar_token *num,
                        const grammar_token *last);

/* Modifier lists accumulate into a blank instruction. */
ast_instr *astb_mods_empty(grammar_ctx *c);
ast_instr *astb_mods_add(grammar_ctx *c, ast_instr *in, ast_mod *m);

/* Instructions: verb (and a second verb word such as "up"), operands, mods. */
ast_instr *astb_walk(grammar_ctx *c, const grammar_token *v, ast_np *place, ast_instr *mods);
/* has_angle: an angle was written (q NULL then means it was in error). */
ast_instr *astb_turn(grammar_ctx *c, const grammar_token *v, const grammar_token *side, ast_quantity *q,
                     int has_angle);
ast_instr *astb_turn_to(grammar_ctx *c, const grammar_token *v, ast_np *object);
ast_instr *astb_sidestep(grammar_ctx *c, const grammar_token *v, const grammar_token *side, ast_quantity *q);
ast_instr *astb_pick(grammar_ctx *c, const grammar_token *v, const grammar_token *up, ast_np *object,
                     ast_instr *mods);
ast_instr *astb_place(grammar_ctx *c, const grammar_token *v, ast_np *object, const grammar_token *prep,
                      ast_np *place, ast_instr *mods);
ast_instr *astb_carry(grammar_ctx *c, const grammar_token *v, ast_np *object, ast_np *place, ast_instr *mods);
ast_instr *astb_insert(grammar_ctx *c, ast_kind kind, const grammar_token *v, ast_np *object, ast_np *into,
                       ast_instr *mods);
ast_instr *astb_transfer(grammar_ctx *c, const grammar_token *v, ast_np *object, const grammar_token *side);
ast_instr *astb_look(grammar_ctx *c, const grammar_token *v, ast_np *object);
ast_instr *astb_wait(grammar_ctx *c, const grammar_token *v, ast_quantity *q);

/* Sentence-level actions: append a finished instruction (ending at dot), set
 * the scene header. */
void astb_sentence(grammar_ctx *c, ast_instr *in, const grammar_token *dot);
void astb_scene(grammar_ctx *c, const grammar_token *kw, const grammar_token *name, const grammar_token *dot);

void astb_np_free(ast_np *np);
void astb_list_free(ast_np_list *l);
void astb_quantity_free(ast_quantity *q);
void astb_mod_free(ast_mod *m);
void astb_instr_free(ast_instr *in);

/* Generated parser (lemon, %name mc_parse) and look-ahead queries on it. */
void *mc_parseAlloc(void *(*malloc_fn)(size_t));
void mc_parseFree(void *p, void (*free_fn)(void *));
void mc_parse(void *p, int kind, grammar_token tok, grammar_ctx *ctx);
/* The token a keyword falls back to (TK_WORD) where it is not expected, or 0. */
int mc_parseFallback(int kind);
/* Would the parser shift `kind` next (after any reductions)? */
int mc_parse_accepts(void *p, int kind);
/* Is the parser discarding tokens after a syntax error? */
int mc_parse_in_recovery(void *p);

/* Called from %syntax_error: composes and reports the message. */
void grammar_syntax_error(grammar_ctx *c, int kind, const grammar_token *tok);

#endif
