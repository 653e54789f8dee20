/* cli.h — the motionc subcommands.  Each lives in its own cmd_*.c file and is
 * listed once in main.c.  Exit codes: 0 ok, 1 errors in the input, 2 usage. */
#ifndef MC_CLI_H
#define MC_CLI_H

enum { CLI_OK = 0, CLI_INPUT_ERROR = 1, CLI_USAGE = 2 };

typedef struct {
    const char *name;
    const char *summary;
    int (*run)(int argc, char **argv); /* argv[0] is the command name */
} cli_command;

/* Prints every diagnostic of a sink to stderr and returns CLI_INPUT_ERROR
 * when it holds an error (CLI_OK otherwise). */
int cli_report(const void *sink);

/* True when argv has -h or --help. */
int cli_wants_help(int argc, char **argv);

int cmd_info(int argc, char **argv);
int cmd_convert(int argc, char **argv);

#endif
