#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/core/diag.h"

int cli_report(const void *sink)
{
    const diag_sink *s = sink;
    diag_print(s, stderr);
    return s->errors ? CLI_INPUT_ERROR : CLI_OK;
}

int cli_wants_help(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) return 1;
    return 0;
}
