/* ast.h — the syntax tree of a work-instruction plan (.wi), as the parser
 * builds it and as semantic analysis reads it.
 *
 * The tree is purely syntactic: noun phrases are word sequences, not KB
 * objects.  A default split of each phrase into adjectives / noun / identifier
 * is provided (see ast_np) but sema may re-decide against the KB.  Quantities
 * are already normalised: metres, degrees, seconds.
 *
 * Ownership: every node belongs to its parent; ast_plan_free releases all.
 * Strings are NUL-terminated copies (they do not point into the caller's
 * buffer); the plan keeps its own copy of the source text for diagnostics. */
#ifndef MC_AST_H
#define MC_AST_H

#include <stddef.h>

#include "runtime/core/diag.h"

/* A place in the source.  col counts characters (UTF-8 code points) from 1, so
 * carets line up; offset/length are bytes into ast_plan.source.  file points to
 * ast_plan.file. */
typedef struct {
    const char *file;
    int line, col;
    size_t offset, length;
} ast_span;

/* ---------------------------------------------------------------- noun phrases */

typedef struct {
    char *text;        /* as written: "M6", "Red", "3" */
    char *lower;       /* ASCII-lowercased copy, for case-insensitive matching */
    int is_number;     /* lexed as a number ("3", "2.5") */
    int looks_like_id; /* a number, a word containing a digit ("M6"), or one
                          capital letter ("A"): likely an identifier */
    ast_span span;
} ast_word;

typedef enum {
    AST_NP_WORDS, /* [the] word word ... */
    AST_NP_IT,    /* "it": what the worker holds (one object) */
    AST_NP_THEM,  /* "them": what the worker holds (several / both hands) */
    AST_NP_NAME   /* a quoted exact name: "Box 1" (text = the name, no words) */
} ast_np_kind;

/* A noun phrase.  For AST_NP_WORDS the default split is:
 *   identifier = the last word when there are >= 2 words and it looks_like_id
 *                ("bolt M6", "bin 3", "fixture A"), else none (ident < 0);
 *   noun       = the last word that is not the identifier;
 *   adjectives = words[0 .. noun) ("the red box" → red; "the M6 bolt" → M6).
 * "the" is not a word; has_article records it. */
typedef struct {
    ast_np_kind kind;
    ast_span span;    /* whole phrase, including "the" */
    char *text;       /* the phrase as written, words joined by one space
                         ("the red box", "it"); for AST_NP_NAME the name */
    int has_article;
    ast_word *words;
    size_t nwords;
    size_t noun;      /* index of the noun in words (AST_NP_WORDS only) */
    int ident;        /* index of the identifier in words, or -1 */
} ast_np;

typedef struct {
    ast_np **items;
    size_t count;
} ast_np_list;

/* ---------------------------------------------------------------- quantities */

typedef enum { AST_QTY_DISTANCE, AST_QTY_ANGLE, AST_QTY_DURATION } ast_qty_kind;

typedef struct {
    ast_qty_kind kind;
    double value;  /* normalised: metres, degrees or seconds */
    double number; /* the number as written */
    char *unit;    /* the unit as written: "cm", "°", "degrees" */
    char *text;    /* the quantity as written: "30 cm", "90°" */
    ast_span span;
} ast_quantity;

/* ---------------------------------------------------------------- instructions */

typedef enum {
    AST_WALK,     /* walk to TARGET [via VIA…] [facing FACING_OBJECT | FACING_ANGLE] */
    AST_TURN,     /* turn SIDE [AMOUNT (angle)]; AMOUNT NULL = a quarter turn, sema decides */
    AST_TURN_TO,  /* turn to OBJECT */
    AST_SIDESTEP, /* sidestep SIDE AMOUNT (distance) */
    AST_PICK,     /* pick [up] OBJECT [up] [from FROM] [with HAND] */
    AST_PLACE,    /* place|put OBJECT on|onto|in|at TARGET [with HAND] */
    AST_CARRY,    /* carry OBJECT to TARGET [via VIA…] [with HAND] */
    AST_INSERT,   /* insert OBJECT into TARGET [with HAND] */
    AST_SCREW,    /* screw OBJECT into TARGET [with HAND] [using TOOL] [with TURNS turns] */
    AST_TRANSFER, /* transfer OBJECT to the HAND (left|right) hand */
    AST_LOOK,     /* look at OBJECT */
    AST_WAIT      /* wait [for] AMOUNT (duration) */
} ast_kind;

typedef enum { AST_HAND_ANY, AST_HAND_LEFT, AST_HAND_RIGHT, AST_HAND_BOTH } ast_hand;
typedef enum { AST_SIDE_NONE, AST_SIDE_LEFT, AST_SIDE_RIGHT } ast_side;
typedef enum { AST_PREP_NONE, AST_PREP_ON, AST_PREP_IN, AST_PREP_AT } ast_prep;

/* One sentence.  Fields that an instruction kind does not use are NULL / 0 /
 * *_NONE / AST_HAND_ANY.  Optional spans (hand_span, turns_span) have line 0
 * when absent. */
typedef struct {
    ast_kind kind;
    ast_span span;         /* from the verb to the closing '.' */
    char *verb;            /* as written, lowercased: "pick up", "put", "go" */

    ast_np *object;        /* pick/place/carry/insert/screw/transfer/look/turn-to */
    ast_np *target;        /* walk/carry: destination place; place: surface;
                              insert/screw: the receiving object (hole, socket) */
    ast_prep prep;         /* place: on / in / at */
    ast_np *from;          /* pick … from PLACE */
    ast_np_list via;       /* walk/carry … via PLACE, PLACE */
    ast_np *facing_object; /* walk … facing OBJECT */
    ast_quantity *facing_angle; /* walk … facing ANGLE */

    ast_side side;         /* turn / sidestep direction */
    ast_quantity *amount;  /* turn angle, sidestep distance, wait duration */

    ast_hand hand;         /* requested hand; transfer: the receiving hand */
    ast_span hand_span;
    ast_np *tool;          /* screw … using TOOL */
    double turns;          /* screw … with N turns; 0 = not given */
    ast_span turns_span;
} ast_instr;

typedef struct {
    char *file;            /* the name given to grammar_parse */
    char *source;          /* copy of the text (NUL-terminated) */
    size_t source_len;
    char *scene;           /* scene "NAME" header, or NULL */
    ast_span scene_span;
    ast_instr **items;     /* in source order */
    size_t count;
} ast_plan;

void ast_plan_free(ast_plan *plan);

/* Names for messages and dumps: "walk", "left", "both", "on"... */
const char *ast_kind_name(ast_kind k);
const char *ast_hand_name(ast_hand h);
const char *ast_side_name(ast_side s);
const char *ast_prep_name(ast_prep p);
const char *ast_qty_kind_name(ast_qty_kind k);

/* Reports a diagnostic at a span of the plan, with its source line and a caret
 * under the span (clipped to the line).  Returns -1 for errors, 0 otherwise —
 * the way sema reports "unknown object 'the red bx'" at the noun phrase. */
int ast_diag(diag_sink *d, const ast_plan *plan, diag_level level, ast_span at, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

#endif
