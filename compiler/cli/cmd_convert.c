/* motionc convert — BVH or ASF/AMC in, BVH out; optionally resampled and
 * retargeted onto another skeleton. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/core/bvh.h"
#include "runtime/core/retarget.h"

static const char usage[] =
    "usage: motionc convert IN -o OUT.bvh [--asf FILE] [--in-fps N] [--fps N]\n"
    "                       [--retarget TARGET.bvh --map MAP]\n"
    "Reads a BVH (or an AMC with --asf) and writes BVH; ASF/AMC input is written in cm.\n"
    "  -o FILE            output BVH ('-' for standard output); written atomically\n"
    "  --asf FILE         the ASF skeleton of an AMC input\n"
    "  --in-fps N         AMC capture rate (default 120)\n"
    "  --fps N            resample to N frames per second (slerp)\n"
    "  --retarget T.bvh   retarget onto the skeleton of T.bvh; its first frame is the\n"
    "                     target's reference pose (best a standing frame)\n"
    "  --map FILE         joint map for --retarget: lines 'SOURCE TARGET', '#' comments\n";

/* Replaces *m by its retargeting onto the skeleton of target_path, whose first
 * frame is the target's reference pose (so the output's local rotations are
 * those of native motions of that skeleton). */
static int retarget_onto(const char *target_path, const char *map_path, skeleton *s, motion *m, diag_sink *d)
{
    skeleton ts;
    motion tm;
    joint_map map;
    if (bvh_read_file(target_path, &ts, &tm, d)) return -1;
    if (tm.nframes < 1 || joint_map_read_file(map_path, &map, d)) {
        if (tm.nframes < 1) diag_error(d, target_path, 0, 0, "has no frame to take the reference pose from");
        motion_free(&tm);
        skel_free(&ts);
        return -1;
    }
    motion out;
    int rc = retarget_motion_ref(s, m, &ts, &tm, &map, &out, d);
    joint_map_free(&map);
    motion_free(&tm);
    if (rc) {
        skel_free(&ts);
        return -1;
    }
    motion_free(m);
    skel_free(s);
    *m = out;
    *s = ts;
    return 0;
}

int cmd_convert(int argc, char **argv)
{
    const char *in, *out = NULL, *asf = NULL, *target = NULL, *map = NULL;
    double in_fps = 0, fps = 0;
    int nfiles, status;
    const cli_option options[] = {
        {"-o", CLI_STRING, &out, 0, 0},
        {"--asf", CLI_STRING, &asf, 0, 0},
        {"--retarget", CLI_STRING, &target, 0, 0},
        {"--map", CLI_STRING, &map, 0, 0},
        {"--in-fps", CLI_NUMBER, &in_fps, 1e-3, 1e4},
        {"--fps", CLI_NUMBER, &fps, 1e-3, 1e4},
    };
    if (cli_parse_args(argc, argv, usage, options, 6, &in, 1, &nfiles, &status)) return status;
    if (!nfiles) return cli_usage_error(usage, "no input file");
    if (!out) return cli_usage_error(usage, "no output file (-o)");
    if (!target != !map) return cli_usage_error(usage, "--retarget and --map go together");

    diag_sink d;
    diag_sink_init(&d);
    skeleton s = {0};
    motion m = {0};
    int rc = cli_load_motion(in, asf, in_fps, &s, &m, &d);
    if (rc == 0 && target) rc = retarget_onto(target, map, &s, &m, &d);
    if (rc == 0 && fps > 0 && fps != m.fps) {
        motion resampled;
        rc = motion_resample(&m, fps, &resampled);
        if (rc == 0) {
            motion_free(&m);
            m = resampled;
        } else {
            diag_error(&d, in, 0, 0, "cannot resample to %g fps", fps);
        }
    }
    if (rc == 0) rc = bvh_write_file(out, &s, &m, &d);
    motion_free(&m);
    skel_free(&s);
    int reported = cli_report(&d);
    diag_sink_free(&d);
    return rc ? CLI_INPUT_ERROR : reported;
}
