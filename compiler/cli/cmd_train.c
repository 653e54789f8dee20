/* motionc train — builds the statistical motion model from a training manifest. */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "compiler/cli/cli.h"
#include "runtime/offline/train.h"

static const char usage[] =
    "usage: motionc train MANIFEST -o MODEL [--mocap DIR] [--threads N] [--quiet]\n"
    "Segments, aligns and models the capture a training manifest names (format: runtime/offline/train.h,\n"
    "example: examples/models/default.train) and writes one SQLite model file atomically.\n"
    "  -o MODEL      the model file to write\n"
    "  --mocap DIR   the capture folder (overrides the manifest's data_root)\n"
    "  --threads N   worker threads, 1 or 2 (default 2; the model is the same)\n"
    "  --quiet       no training report on stdout\n";

int cmd_train(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *manifest = NULL, *out = NULL, *mocap = NULL;
    int threads = 2, quiet = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (strcmp(a, "-o") == 0 && has_value) out = argv[++i];
        else if (strcmp(a, "--mocap") == 0 && has_value) mocap = argv[++i];
        else if (strcmp(a, "--threads") == 0 && has_value) {
            const char *v = argv[++i];
            if (strcmp(v, "1") != 0 && strcmp(v, "2") != 0) return cli_usage_error(usage, "--threads takes 1 or 2");
            threads = v[0] - '0';
        } else if (strcmp(a, "--quiet") == 0) quiet = 1;
        else if (a[0] == '-') return cli_usage_error(usage, "unknown or incomplete option '%s'", a);
        else if (!manifest) manifest = a;
        else return cli_usage_error(usage, "more than one manifest");
    }
    if (!manifest || !out) return cli_usage_error(usage, "a MANIFEST and -o MODEL are required");
    diag_sink d;
    diag_sink_init(&d);
    train_options o = {isatty(STDERR_FILENO) ? stderr : NULL, quiet ? NULL : stdout, threads};
    train_model_file(manifest, mocap, out, &o, NULL, &d);
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
