/* motionc diff — compare two motions by joint positions (golden-motion checks). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "compiler/cli/cli.h"
#include "runtime/core/motion_diff.h"
#include "runtime/synth/motion_eval.h"

static const char usage[] =
    "usage: motionc diff A.bvh B.bvh [--tol LENGTH] [--sidecar-a A.json --sidecar-b B.json] [--frame-tol N] [--json]\n"
    "Compares two motions by forward-kinematics joint positions (not text): per joint the\n"
    "max and mean distance, and the first frame and joint over the tolerance.  Skeletons\n"
    "must have the same joint names; differing frame counts or rates count as a difference\n"
    "(the common frames are compared).  With synthesis sidecars (given, or A.json and B.json\n"
    "beside the BVH files) the timing of actions, keyframe labels and events is compared too.\n"
    "  --tol LENGTH   tolerance with unit: 1cm (default), 5mm, 0.01m; a bare number is cm\n"
    "  --sidecar-a F, --sidecar-b F  the sidecars of A and of B\n"
    "  --frame-tol N  frames an action boundary or label may move (default 0)\n"
    "  --json         print the report as JSON\n"
    "Exit status: 0 same within tolerance, 1 different (or unreadable input), 2 usage.\n";

/* The sidecar beside a motion (X.bvh -> X.json) when that file exists; NULL otherwise. */
static char *sidecar_beside(const char *bvh)
{
    char *p = cli_sidecar_path(bvh);
    if (p && access(p, R_OK) == 0) return p;
    free(p);
    return NULL;
}

/* Reads both sidecars and adds the timing comparison; 0 or -1 (diagnostic in d). */
static int compare_timing(const char *path_a, const char *path_b, int frame_tol, mdiff_result *r, diag_sink *d)
{
    sidecar sa, sb;
    memset(&sa, 0, sizeof sa); /* sidecar_read_file initialises them; zeroed is safe to free */
    memset(&sb, 0, sizeof sb);
    mdiff_span *spa = NULL, *spb = NULL;
    int na = 0, nb = 0, rc = -1;
    if (sidecar_read_file(path_a, &sa, d) == 0 && sidecar_read_file(path_b, &sb, d) == 0) {
        if (meval_timing_spans(&sa, &spa, &na) || meval_timing_spans(&sb, &spb, &nb) ||
            mdiff_compare_timing(r, spa, na, spb, nb, frame_tol))
            diag_error(d, path_a, 0, 0, "out of memory");
        else rc = 0;
    }
    free(spa);
    free(spb);
    sidecar_free(&sa);
    sidecar_free(&sb);
    return rc;
}

int cmd_diff(int argc, char **argv)
{
    const char *files[2], *sidecars[2] = {NULL, NULL}, *tol_text = NULL;
    long frame_tol = 0;
    int nfiles, json = 0, status;
    double tol = MDIFF_DEFAULT_TOL_CM;
    const cli_option options[] = {
        {"--tol", CLI_STRING, &tol_text, 0, 0},
        {"--frame-tol", CLI_INT, &frame_tol, 0, 1000000},
        {"--sidecar-a", CLI_STRING, &sidecars[0], 0, 0},
        {"--sidecar-b", CLI_STRING, &sidecars[1], 0, 0},
        {"--json", CLI_FLAG, &json, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, 5, files, 2, &nfiles, &status)) return status;
    if (nfiles != 2) return cli_usage_error(usage, "need two motion files");
    if (tol_text && mdiff_parse_length(tol_text, &tol)) return cli_usage_error(usage, "bad --tol '%s'", tol_text);
    if (!sidecars[0] != !sidecars[1]) return cli_usage_error(usage, "--sidecar-a and --sidecar-b go together");
    char *beside[2] = {NULL, NULL};
    if (!sidecars[0]) {
        beside[0] = sidecar_beside(files[0]);
        beside[1] = sidecar_beside(files[1]);
        if (beside[0] && beside[1]) sidecars[0] = beside[0], sidecars[1] = beside[1];
        else if (beside[0] || beside[1])
            fprintf(stderr, "motionc diff: note: only %s has a sidecar; timing not compared\n",
                    beside[0] ? beside[0] : beside[1]);
    }

    diag_sink d;
    diag_sink_init(&d);
    skeleton sa, sb;
    motion ma, mb;
    mdiff_result r;
    int rc = CLI_INPUT_ERROR;
    int loaded_a = cli_load_motion(files[0], NULL, 0, &sa, &ma, &d) == 0;
    int loaded_b = loaded_a && cli_load_motion(files[1], NULL, 0, &sb, &mb, &d) == 0;
    if (loaded_b && mdiff_compare(files[0], &sa, &ma, files[1], &sb, &mb, tol, &r, &d) == 0) {
        if (!sidecars[0] || compare_timing(sidecars[0], sidecars[1], (int)frame_tol, &r, &d) == 0) {
            if (json) mdiff_print_json(stdout, &r);
            else mdiff_print_text(stdout, &r);
            rc = r.differs ? CLI_INPUT_ERROR : CLI_OK;
        }
        mdiff_free(&r);
    }
    if (d.count) cli_report(&d);
    if (loaded_b) motion_free(&mb), skel_free(&sb);
    if (loaded_a) motion_free(&ma), skel_free(&sa);
    free(beside[0]);
    free(beside[1]);
    diag_sink_free(&d);
    return rc;
}
