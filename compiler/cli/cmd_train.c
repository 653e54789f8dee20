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
    const char *manifest, *out = NULL, *mocap = NULL;
    long threads = 2;
    int quiet = 0, nmanifests, status;
    const cli_option options[] = {
        {"-o", CLI_STRING, &out, 0, 0},
        {"--mocap", CLI_STRING, &mocap, 0, 0},
        {"--threads", CLI_INT, &threads, 1, 2},
        {"--quiet", CLI_FLAG, &quiet, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, 4, &manifest, 1, &nmanifests, &status)) return status;
    if (!nmanifests || !out) return cli_usage_error(usage, "a MANIFEST and -o MODEL are required");
    diag_sink d;
    diag_sink_init(&d);
    train_options o = {isatty(STDERR_FILENO) ? stderr : NULL, quiet ? NULL : stdout, (int)threads};
    train_model_file(manifest, mocap, out, &o, NULL, &d);
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
