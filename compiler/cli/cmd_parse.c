/* motionc parse — the language front end alone: syntax-check a plan and
 * optionally print its tokens or syntax tree. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "grammar/grammar.h"
#include "runtime/core/fileio.h"

static const char usage[] =
    "usage: motionc parse PLAN.wi [--emit=tokens|ast]\n"
    "Checks the syntax of a work-instruction plan and reports every error.\n"
    "  --emit=tokens  print the tokens, one per line: line:col KIND 'text'\n"
    "  --emit=ast     print the syntax tree as S-expressions (only when it parses)\n";

int cmd_parse(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *path = NULL, *emit = NULL;
    for (int i = 1; i < argc; i++) {
        if (strncmp(argv[i], "--emit=", 7) == 0) emit = argv[i] + 7;
        else if (argv[i][0] == '-' && argv[i][1]) return cli_usage_error(usage, "unknown option '%s'", argv[i]);
        else if (!path) path = argv[i];
        else return cli_usage_error(usage, "more than one plan file");
    }
    if (!path) return cli_usage_error(usage, "no plan file");
    if (emit && strcmp(emit, "tokens") != 0 && strcmp(emit, "ast") != 0)
        return cli_usage_error(usage, "unknown --emit '%s' (tokens or ast)", emit);

    diag_sink d;
    diag_sink_init(&d);
    if (emit && strcmp(emit, "tokens") == 0) {
        char *text;
        size_t len;
        if (file_read_all(path, GRAMMAR_MAX_SOURCE, &text, &len, &d) == 0) {
            grammar_dump_tokens(path, text, len, stdout, &d);
            free(text);
        }
    } else {
        ast_plan *plan;
        if (grammar_parse_file(path, &d, &plan) == 0 && emit) ast_dump(plan, stdout);
        ast_plan_free(plan);
    }
    if (fflush(stdout) != 0) diag_error(&d, NULL, 0, 0, "cannot write to standard output");
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
