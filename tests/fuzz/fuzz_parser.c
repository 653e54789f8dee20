/* libFuzzer harness: the lexer and parser on arbitrary bytes.
 *
 * Besides the sanitizers' memory and UB checks it asserts the front end's
 * contract: success exactly when no error was reported, every diagnostic
 * placed inside the input, every AST span inside the source, and dumps that
 * do not fail. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "grammar/grammar.h"

static FILE *sink_file(void)
{
    static FILE *f;
    if (!f) f = fopen("/dev/null", "w");
    if (!f) abort();
    return f;
}

static void check_span(const ast_plan *p, ast_span s)
{
    if (s.line < 1 || s.col < 1 || s.offset + s.length > p->source_len) __builtin_trap();
}

static void check_np(const ast_plan *p, const ast_np *np)
{
    if (!np) return;
    check_span(p, np->span);
    if (np->kind == AST_NP_WORDS && (np->nwords == 0 || np->noun >= np->nwords)) __builtin_trap();
    for (size_t i = 0; i < np->nwords; i++) check_span(p, np->words[i].span);
}

static void check_plan(const ast_plan *p)
{
    for (size_t i = 0; i < p->count; i++) {
        const ast_instr *in = p->items[i];
        check_span(p, in->span);
        check_np(p, in->object);
        check_np(p, in->target);
        check_np(p, in->from);
        check_np(p, in->facing_object);
        check_np(p, in->tool);
        for (size_t k = 0; k < in->via.count; k++) check_np(p, in->via.items[k]);
    }
}

static void check_diags(const diag_sink *d, size_t lines)
{
    for (size_t i = 0; i < d->count; i++)
        if (d->items[i].level == DIAG_ERROR && (d->items[i].line < 1 || (size_t)d->items[i].line > lines))
            __builtin_trap();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t lines = 1;
    for (size_t i = 0; i < size; i++) lines += data[i] == '\n';

    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan = NULL;
    int rc = grammar_parse("fuzz.wi", (const char *)data, size, &d, &plan);
    if (!plan || (rc == 0) != (d.errors == 0)) __builtin_trap();
    check_plan(plan);
    check_diags(&d, lines);
    ast_dump(plan, sink_file());
    diag_print(&d, sink_file());
    ast_plan_free(plan);
    diag_sink_free(&d);

    diag_sink_init(&d);
    grammar_dump_tokens("fuzz.wi", (const char *)data, size, sink_file(), &d);
    check_diags(&d, lines);
    diag_sink_free(&d);
    return 0;
}
