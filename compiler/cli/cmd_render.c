/* motionc render — contact sheet and trajectory plots of a motion as PNG. */
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "compiler/cli/render.h"

static const char usage[] =
    "usage: motionc render MOTION.bvh -o OUT.png [--every N] [--sidecar OUT.json]\n"
    "Draws a contact sheet (side and top view of the stick figure every N frames)\n"
    "and plots of the hips' and hands' paths seen from above and of heights over\n"
    "time; with the synthesis sidecar, actions are labelled and constraint targets\n"
    "drawn against the motion.  The same input gives the same PNG bytes.\n"
    "  -o FILE         the PNG to write (atomically)\n"
    "  --every N       frames between panels (default: half a second, at most 60 panels)\n"
    "  --sidecar FILE  the JSON sidecar `motionc synth` wrote beside the BVH\n";

int cmd_render(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *file = NULL, *out = NULL, *sidecar_path = NULL;
    int every = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) out = argv[++i];
        else if (strcmp(argv[i], "--sidecar") == 0 && i + 1 < argc) sidecar_path = argv[++i];
        else if (strcmp(argv[i], "--every") == 0 && i + 1 < argc) {
            unsigned long long v;
            if (cli_parse_uint(argv[++i], 1000000, &v) || v < 1) return cli_usage_error(usage, "bad --every '%s'", argv[i]);
            every = (int)v;
        } else if (argv[i][0] == '-' && argv[i][1]) return cli_usage_error(usage, "unknown option '%s'", argv[i]);
        else if (!file) file = argv[i];
        else return cli_usage_error(usage, "more than one input file");
    }
    if (!file) return cli_usage_error(usage, "no input file");
    if (!out) return cli_usage_error(usage, "no output file (-o OUT.png)");

    diag_sink d;
    diag_sink_init(&d);
    skeleton s;
    motion m;
    sidecar sc;
    memset(&sc, 0, sizeof sc); /* sidecar_read_file initialises it; zeroed is safe to free */
    int rc = CLI_INPUT_ERROR;
    if (cli_load_motion(file, NULL, 0, &s, &m, &d) == 0) {
        render_options opt = {file, every, sidecar_path ? &sc : NULL};
        if ((!sidecar_path || sidecar_read_file(sidecar_path, &sc, &d) == 0) && render_png(out, &s, &m, &opt, &d) == 0)
            rc = CLI_OK;
        motion_free(&m);
        skel_free(&s);
    }
    if (rc) cli_report(&d);
    sidecar_free(&sc);
    diag_sink_free(&d);
    return rc;
}
