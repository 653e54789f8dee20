/* grammar.h — the language front end: lexer + parser of work-instruction
 * plans (.wi) into the syntax tree of ast.h.
 *
 * One run reports every lexical and syntax error it finds (the parser
 * resynchronises at the next '.' or at an instruction verb that starts a
 * line), each as "file:line:col: error: message" with the source line. */
#ifndef MC_GRAMMAR_H
#define MC_GRAMMAR_H

#include <stddef.h>
#include <stdio.h>

#include "grammar/ast.h"
#include "runtime/core/diag.h"

/* Largest plan file grammar_parse_file accepts. */
#define GRAMMAR_MAX_SOURCE (16u << 20)

/* Parses text[0..len) (need not be NUL-terminated; may hold any bytes) named
 * `name` in diagnostics.  *out receives a plan holding every well-formed
 * instruction even when errors were reported (so a checker can go on), or
 * NULL when out of memory; free it with ast_plan_free.  Returns 0 when no
 * error was reported, -1 otherwise. */
int grammar_parse(const char *name, const char *text, size_t len, diag_sink *d, ast_plan **out);

/* Reads a file (at most GRAMMAR_MAX_SOURCE bytes) and parses it as above. */
int grammar_parse_file(const char *path, diag_sink *d, ast_plan **out);

/* --emit=tokens: one token per line, "line:col KIND 'text'", ending with
 * "line:col EOF".  Lexical errors go to d.  Returns 0, or -1 on any error. */
int grammar_dump_tokens(const char *name, const char *text, size_t len, FILE *out, diag_sink *d);

/* --emit=ast: deterministic S-expressions with positions, one instruction per
 * line, e.g.
 *   (plan "cell.wi"
 *     (scene 1:1 "Pick cell")
 *     (pick 2:1 (verb "pick up") (object (np 2:9 "the red box" (the) (adj "red") (noun "box"))) (hand left))
 *   ) */
void ast_dump(const ast_plan *plan, FILE *out);

/* Optimal-string-alignment distance (edits and swaps of neighbours, "wlak")
 * of two strings, ASCII case-insensitive, for "did you mean" hints: at most
 * cap, or cap+1 when larger or when a string is longer than 127 bytes. */
size_t grammar_edit_distance(const char *a, const char *b, size_t cap);

#endif
