/* motionc kb — the scene knowledge base: build a database from scene SQL, or
 * print the schema scenes are written against. */
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "kb/kb.h"

static const char usage[] =
    "usage: motionc kb load SCENE.sql -o SCENE.db\n"
    "       motionc kb schema\n"
    "  load    check a scene (SQL that inserts rows into the schema's tables) and\n"
    "          write it as a scene database; nothing is written when it has errors\n"
    "  schema  print the schema (tables, columns, units and frames, documented)\n";

static int kb_load_command(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    for (int i = 2; i < argc; i++) {
        if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) out = argv[++i];
        else if (argv[i][0] == '-' && argv[i][1]) return cli_usage_error(usage, "unknown option '%s'", argv[i]);
        else if (!in) in = argv[i];
        else return cli_usage_error(usage, "more than one scene file");
    }
    if (!in) return cli_usage_error(usage, "no scene file");
    if (!out) return cli_usage_error(usage, "no output database (-o SCENE.db)");
    diag_sink d;
    diag_sink_init(&d);
    kb_load_sql(in, out, &d);
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}

int cmd_kb(int argc, char **argv)
{
    if (cli_print_help(argc, argv, usage)) return CLI_OK;
    if (argc < 2) return cli_usage_error(usage, "kb needs a subcommand");
    if (strcmp(argv[1], "load") == 0) return kb_load_command(argc, argv);
    if (strcmp(argv[1], "schema") == 0) {
        if (argc > 2) return cli_usage_error(usage, "kb schema takes no arguments");
        fputs(kb_schema_sql(), stdout);
        return fflush(stdout) == 0 ? CLI_OK : CLI_INPUT_ERROR;
    }
    return cli_usage_error(usage, "unknown kb subcommand '%s'", argv[1]);
}
