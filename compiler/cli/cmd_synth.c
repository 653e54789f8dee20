/* motionc synth — synthesises the motion of a constraint IR plan: OUT.bvh and the OUT.json sidecar. */
#include <errno.h>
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
    "  --seed N        seed of the initial-guess sampling (default 1)\n"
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
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *ir_path = NULL, *model_path = NULL, *out = NULL, *side = NULL;
    synth_options o;
    synth_options_default(&o);
    int verbose = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (strcmp(a, "--model") == 0 && has_value) model_path = argv[++i];
        else if (strcmp(a, "-o") == 0 && has_value) out = argv[++i];
        else if (strcmp(a, "--sidecar") == 0 && has_value) side = argv[++i];
        else if (strcmp(a, "--seed") == 0 && has_value) {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(argv[++i], &end, 10);
            if (end == argv[i] || *end || errno || argv[i][0] == '-')
                return cli_usage_error(usage, "--seed takes a non-negative integer");
            o.seed = v;
        } else if (strcmp(a, "--no-ik") == 0) o.ik = 0;
        else if (strcmp(a, "--no-footlock") == 0) o.footlock = 0;
        else if (strcmp(a, "-v") == 0) verbose = 1;
        else if (a[0] == '-' && a[1]) return cli_usage_error(usage, "unknown or incomplete option '%s'", a);
        else if (!ir_path) ir_path = a;
        else return cli_usage_error(usage, "unexpected argument '%s'", a);
    }
    if (!ir_path || !model_path || !out) return cli_usage_error(usage, "IR.json, --model MODEL and -o OUT.bvh are required");
    if (strcmp(out, "-") == 0 && !side) return cli_usage_error(usage, "-o - needs --sidecar PATH");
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
