/* motionc render — contact sheet and trajectory plots of a motion as PNG. */
#include <stdio.h>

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
    const char *file, *out = NULL, *sidecar_path = NULL;
    long every = 0;
    int nfiles, status;
    const cli_option options[] = {
        {"-o", CLI_STRING, &out, 0, 0},
        {"--sidecar", CLI_STRING, &sidecar_path, 0, 0},
        {"--every", CLI_INT, &every, 1, 1000000},
    };
    if (cli_parse_args(argc, argv, usage, options, 3, &file, 1, &nfiles, &status)) return status;
    if (!nfiles) return cli_usage_error(usage, "no input file");
    if (!out) return cli_usage_error(usage, "no output file (-o OUT.png)");

    diag_sink d;
    diag_sink_init(&d);
    skeleton s;
    motion m;
    sidecar sc;
    int rc = CLI_INPUT_ERROR;
    if (cli_load_motion_sidecar(file, sidecar_path, &s, &m, &sc, &d) == 0) {
        render_options opt = {file, (int)every, sidecar_path ? &sc : NULL};
        if (render_png(out, &s, &m, &opt, &d) == 0) rc = CLI_OK;
        sidecar_free(&sc);
        motion_free(&m);
        skel_free(&s);
    }
    if (rc) cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
