/* motionc diff — compare two motions by joint positions (golden-motion checks). */
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/core/motion_diff.h"

static const char usage[] =
    "usage: motionc diff A.bvh B.bvh [--tol LENGTH] [--json]\n"
    "Compares two motions by forward-kinematics joint positions (not text): per joint the\n"
    "max and mean distance, and the first frame and joint over the tolerance.  Skeletons\n"
    "must have the same joint names; differing frame counts or rates count as a difference\n"
    "(the common frames are compared).\n"
    "  --tol LENGTH  tolerance with unit: 1cm (default), 5mm, 0.01m; a bare number is cm\n"
    "  --json        print the report as JSON\n"
    "Exit status: 0 same within tolerance, 1 different (or unreadable input), 2 usage.\n";

int cmd_diff(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *files[2] = {NULL, NULL};
    int nfiles = 0, json = 0;
    double tol = MDIFF_DEFAULT_TOL_CM;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--tol") == 0 && i + 1 < argc) {
            if (mdiff_parse_length(argv[++i], &tol)) return cli_usage_error(usage, "bad --tol '%s'", argv[i]);
        } else if (strcmp(argv[i], "--json") == 0) json = 1;
        else if (argv[i][0] == '-' && argv[i][1]) return cli_usage_error(usage, "unknown option '%s'", argv[i]);
        else if (nfiles < 2) files[nfiles++] = argv[i];
        else return cli_usage_error(usage, "more than two input files");
    }
    if (nfiles != 2) return cli_usage_error(usage, "need two motion files");

    diag_sink d;
    diag_sink_init(&d);
    skeleton sa, sb;
    motion ma, mb;
    mdiff_result r;
    int rc = CLI_INPUT_ERROR;
    int loaded_a = cli_load_motion(files[0], NULL, 0, &sa, &ma, &d) == 0;
    int loaded_b = loaded_a && cli_load_motion(files[1], NULL, 0, &sb, &mb, &d) == 0;
    if (loaded_b && mdiff_compare(files[0], &sa, &ma, files[1], &sb, &mb, tol, &r, &d) == 0) {
        if (json) mdiff_print_json(stdout, &r);
        else mdiff_print_text(stdout, &r);
        rc = r.differs ? CLI_INPUT_ERROR : CLI_OK;
        mdiff_free(&r);
    } else cli_report(&d);
    if (loaded_b) motion_free(&mb), skel_free(&sb);
    if (loaded_a) motion_free(&ma), skel_free(&sa);
    diag_sink_free(&d);
    return rc;
}
