/* motionc synth — synthesises the motion of a constraint IR plan: OUT.bvh and the OUT.json sidecar. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "compiler/cli/cli.h"
#include "runtime/synth/ir.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/sidecar.h"
#include "runtime/synth/synth.h"

static const char usage[] =
    "usage: motionc synth IR.json --model MODEL -o OUT.bvh [--seed N] [--sidecar OUT.json] [--no-ik]\n"
    "                    [--no-footlock] [-v]\n"
    "Synthesises the plan's motion on the model skeleton (cm, Y up, the model's frame rate) and writes\n"
    "OUT.bvh and, beside it, the sidecar OUT.json (per action its frames, primitives, labels, events and\n"
    "every constraint's target, achieved value and error).  Same plan, model and seed: same bytes.\n"
    "  --seed N        seed of the initial-guess sampling, 0 .. 2^31-1 (default 1)\n"
    "  --sidecar PATH  where the sidecar goes (default: OUT with .json for .bvh)\n"
    "  --no-ik         no IK editing of keyframe residuals\n"
    "  --no-footlock   no foot locking (planted feet may slide)\n"
    "  -v              timing on stderr (frames/s, time per primitive)\n";

/* Whether two paths name one existing file. */
static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    return stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

int cmd_synth(int argc, char **argv)
{
    const char *model_path = NULL, *out = NULL, *side = NULL, *args[1];
    long seed = SYNTH_DEFAULT_SEED;
    int no_ik = 0, no_footlock = 0, verbose = 0, nargs, status;
    const cli_option options[] = {
        {"--model", CLI_STRING, &model_path, 0, 0},
        {"-o", CLI_STRING, &out, 0, 0},
        {"--sidecar", CLI_STRING, &side, 0, 0},
        {"--seed", CLI_INT, &seed, 0, 0x7fffffffL},
        {"--no-ik", CLI_FLAG, &no_ik, 0, 0},
        {"--no-footlock", CLI_FLAG, &no_footlock, 0, 0},
        {"-v", CLI_FLAG, &verbose, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, (int)(sizeof options / sizeof options[0]), args, 1, &nargs,
                       &status))
        return status;
    if (nargs != 1 || !model_path || !out)
        return cli_usage_error(usage, "IR.json, --model MODEL and -o OUT.bvh are required");
    if (strcmp(out, "-") == 0 && !side) return cli_usage_error(usage, "-o - needs --sidecar PATH");
    const char *ir_path = args[0];
    synth_options o;
    synth_options_default(&o);
    o.seed = (uint64_t)seed;
    o.ik = !no_ik;
    o.footlock = !no_footlock;
    char *side_owned = side ? NULL : cli_sidecar_path(out);
    if (!side) side = side_owned;
    diag_sink d;
    diag_sink_init(&d);
    motion_model m;
    ir_plan plan;
    memset(&plan, 0, sizeof plan); /* ir_read_file fills it */
    model_init(&m);
    motion mo;
    sidecar sc;
    synth_stats st;
    int rc = side ? 0 : diag_error(&d, NULL, 0, 0, "out of memory");
    if (!rc && same_file(side, ir_path))
        rc = diag_error(&d, side, 0, 0, "the sidecar would overwrite the IR input; name it with --sidecar");
    if (!rc) rc = ir_read_file(ir_path, &plan, &d);
    if (!rc) rc = model_load(model_path, &m, &d);
    if (!rc) rc = synth_plan(&m, model_path, &plan, &o, &mo, &sc, &st, &d);
    if (!rc) {
        rc = cli_write_motion(out, side, &m.skel, &mo, &sc, &d);
        if (!rc && verbose)
            fprintf(stderr,
                    "motionc synth: %d frames, %d primitives in %.3f s (%.0f frames/s); per primitive %.2f ms mean, "
                    "%.2f ms max; %d solver fallbacks\n",
                    st.nframes, st.nprims, st.seconds, st.seconds > 0 ? st.nframes / st.seconds : 0.0,
                    1e3 * st.prim_seconds_mean, 1e3 * st.prim_seconds_max, st.solver_failures);
        motion_free(&mo);
        sidecar_free(&sc);
    }
    ir_free(&plan);
    model_free(&m);
    free(side_owned);
    int code = cli_report(&d);
    diag_sink_free(&d);
    return rc ? CLI_INPUT_ERROR : code;
}
