/* motionc eval — quality figures of a motion (foot slide, ground, accelerations, constraints). */
#include <stdio.h>

#include "compiler/cli/cli.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/motion_eval.h"

static const char usage[] =
    "usage: motionc eval MOTION.bvh [--sidecar OUT.json] [--model MODEL] [--limits-ref STAND.bvh] [--json]\n"
    "Quality figures measured on the motion by forward kinematics (cm, s):\n"
    "  planted-foot slide per foot joint (cm/s), lowest foot point vs the floor y=0\n"
    "  (max penetration, median float), joint accelerations (max, 99th percentile,\n"
    "  spike frames above the clip's own distribution), joint-limit violations; with\n"
    "  the synthesis sidecar also each action's frames and duration and every\n"
    "  constraint's error.\n"
    "  --sidecar FILE  the JSON sidecar `motionc synth` wrote beside the BVH\n"
    "  --model MODEL   with the sidecar: judge each seam against the model's own\n"
    "                  accelerations of the two primitives it joins (decoded samples)\n"
    "  --limits-ref F  standing pose (frame 0 of F) the joint limits are relative to;\n"
    "                  default: with --model the model's standing pose (what synthesis\n"
    "                  limits its IK by), else the motion's own frame 0\n"
    "  --json          print the figures as JSON\n";

/* Joint limits against a given standing pose (errors are errors), the
 * model's, or the motion's own first frame (a skeleton the limits do not fit
 * is only noted). */
static int add_limits(meval_report *r, const char *file, const skeleton *s, const motion *m, const char *ref_path,
                      const motion_model *model, const char *model_path, diag_sink *d)
{
    if (!ref_path && model) return meval_model_limits(r, model, model_path, s, m, d);
    if (ref_path) {
        skeleton rs;
        motion rm;
        if (cli_load_motion(ref_path, NULL, 0, &rs, &rm, d)) return -1;
        int rc = meval_limits(r, s, m, ref_path, &rs, &rm, d);
        motion_free(&rm);
        skel_free(&rs);
        return rc;
    }
    diag_sink own;
    diag_sink_init(&own);
    if (meval_limits(r, s, m, file, s, m, &own) && own.count)
        fprintf(stderr, "motionc eval: note: %s: %s (not checked)\n", file, own.items[0].message);
    diag_sink_free(&own);
    return 0;
}

int cmd_eval(int argc, char **argv)
{
    const char *file, *sidecar_path = NULL, *ref_path = NULL, *model_path = NULL;
    int json = 0, nfiles, status;
    const cli_option options[] = {
        {"--sidecar", CLI_STRING, &sidecar_path, 0, 0},
        {"--model", CLI_STRING, &model_path, 0, 0},
        {"--limits-ref", CLI_STRING, &ref_path, 0, 0},
        {"--json", CLI_FLAG, &json, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, 4, &file, 1, &nfiles, &status)) return status;
    if (!nfiles) return cli_usage_error(usage, "no input file");
    if (model_path && !sidecar_path) return cli_usage_error(usage, "--model needs --sidecar (the seams are its joins)");

    diag_sink d;
    diag_sink_init(&d);
    skeleton s;
    motion m;
    sidecar sc;
    meval_report r;
    int rc = CLI_INPUT_ERROR;
    if (cli_load_motion_sidecar(file, sidecar_path, &s, &m, &sc, &d) == 0) {
        if (meval_run(sidecar_path ? sidecar_path : file, &s, &m, sidecar_path ? &sc : NULL, &r, &d) == 0) {
            motion_model model;
            int have_model = 0, ok = 1;
            if (model_path) ok = have_model = model_load(model_path, &model, &d) == 0;
            if (ok) ok = add_limits(&r, file, &s, &m, ref_path, have_model ? &model : NULL, model_path, &d) == 0;
            if (ok && have_model) ok = meval_model_seams(&r, &model, model_path, &s, &sc, &d) == 0;
            if (have_model) model_free(&model);
            if (ok) {
                if (json) meval_print_json(stdout, &r);
                else meval_print_text(stdout, &r);
                rc = CLI_OK;
            }
            meval_free(&r);
        }
        sidecar_free(&sc);
        motion_free(&m);
        skel_free(&s);
    }
    if (rc) cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
