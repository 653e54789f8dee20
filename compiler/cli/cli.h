/* cli.h — the motionc subcommands.  Each lives in its own cmd_*.c file and is
 * listed once in main.c.  Exit codes: 0 ok, 1 errors in the input, 2 usage. */
#ifndef MC_CLI_H
#define MC_CLI_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/sidecar.h"

enum { CLI_OK = 0, CLI_INPUT_ERROR = 1, CLI_USAGE = 2 };

typedef struct {
    const char *name;
    const char *summary;
    int (*run)(int argc, char **argv); /* argv[0] is the command name */
} cli_command;

/* Prints every diagnostic of a sink to stderr; CLI_INPUT_ERROR when it holds an error. */
int cli_report(const diag_sink *sink);

/* When argv has -h or --help: prints usage to stdout and returns 1; else 0. */
int cli_print_help(int argc, char **argv, const char *usage);

/* Declarative command-line options.  A value option takes the next argument or
 * its "--name=value" form; numbers are range-checked. */
typedef enum {
    CLI_FLAG,   /* int *: set to 1 */
    CLI_STRING, /* const char **: the argument */
    CLI_INT,    /* long *: decimal integer in [min, max] */
    CLI_NUMBER, /* double *: finite number in [min, max] */
} cli_option_kind;

typedef struct {
    const char *name; /* "-o", "--fps" */
    cli_option_kind kind;
    void *value;
    double min, max;  /* CLI_INT and CLI_NUMBER only */
} cli_option;

/* Parses argv[1..] (argv[0] is the command) against options, collecting at most
 * max_positional other arguments into positional[] and their count into
 * *npositional.  -h/--help prints usage to stdout and returns -1 with *status
 * CLI_OK; a bad argument prints the usage error and returns -1 with *status
 * CLI_USAGE.  0 when the caller should go on. */
int cli_parse_args(int argc, char **argv, const char *usage, const cli_option *options, int noptions,
                   const char **positional, int max_positional, int *npositional, int *status);

/* Prints "motionc CMD: message" and the usage text to stderr; returns CLI_USAGE. */
int cli_usage_error(const char *usage, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Loads a motion: BVH, or AMC with its ASF skeleton when asf_path is given
 * (AMC does not store its frame rate: amc_fps, 120 when <= 0).  Output in the
 * source's units (skel->unit_cm tells them). */
int cli_load_motion(const char *path, const char *asf_path, double amc_fps, skeleton *skel, motion *mot,
                    diag_sink *d);

/* Loads a BVH motion and, when sidecar_path is given, the sidecar `motionc
 * synth` wrote beside it (*sc stays zeroed without one).  0, or -1 with
 * nothing left to free. */
int cli_load_motion_sidecar(const char *path, const char *sidecar_path, skeleton *skel, motion *mot, sidecar *sc,
                            diag_sink *d);

/* Where the sidecar of a motion goes: OUT.bvh -> OUT.json, other names get
 * ".json" appended.  malloc'd; NULL when out of memory. */
char *cli_sidecar_path(const char *bvh_path);

/* Writes a synthesised motion and its sidecar, each atomically: both files or
 * neither (a BVH just written is removed when its sidecar cannot be). 0 or -1. */
int cli_write_motion(const char *bvh_path, const char *sidecar_path, const skeleton *s, const motion *m,
                     const sidecar *sc, diag_sink *d);

int cmd_info(int argc, char **argv);
int cmd_convert(int argc, char **argv);
int cmd_kb(int argc, char **argv);
int cmd_check(int argc, char **argv);
int cmd_compile(int argc, char **argv);
int cmd_train(int argc, char **argv);
int cmd_model_info(int argc, char **argv);
int cmd_sample(int argc, char **argv);
int cmd_synth(int argc, char **argv);
int cmd_diff(int argc, char **argv);
int cmd_eval(int argc, char **argv);
int cmd_render(int argc, char **argv);

#endif
