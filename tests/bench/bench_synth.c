/* bench_synth — the synthesis runtime on the benchmark plans examples/ir/ (every .json)
 * with the default model (build/models/default.model, or $SYNTH_MODEL):
 * per plan the frames, primitives, time (frames/s; goal >= 20 000) and per
 * primitive, the hips' distance from the path's end (goal <= 5 cm), hand
 * keyframe errors (goal median <= 1 cm, max <= 2 cm), the planted-foot slide
 * against the capture's, every step's latent log-likelihood against the
 * 5th percentile of its primitive's training latents (model_stats), frames
 * with a joint beyond its limit (goal none; motion_eval.h, against the model's
 * standing pose) and seams above the model's own accelerations (goal none).
 * Figures only: plans the model cannot do are listed with the reason. */
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/motion_eval.h"
#include "runtime/synth/synth.h"
#include "tests/bench/benchutil.h"

static double capture_slide(const char *mocap)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh",
             mocap);
    skeleton s;
    motion m;
    meval_report r;
    if (bvh_read_file(path, &s, &m, NULL)) return NAN;
    double v = meval_run(path, &s, &m, NULL, &r, NULL) ? NAN : r.slide_cm_s;
    if (!isnan(v)) meval_free(&r);
    motion_free(&m);
    skel_free(&s);
    return v;
}

int main(void)
{
    const char *model_path = getenv("SYNTH_MODEL") ? getenv("SYNTH_MODEL") : "build/models/default.model";
    struct stat st;
    if (stat(model_path, &st)) {
        printf("bench_synth: no model at %s (make model); skipped\n", model_path);
        return 0;
    }
    motion_model m;
    diag_sink d;
    diag_sink_init(&d);
    if (model_load(model_path, &m, &d)) {
        diag_print(&d, stderr);
        diag_sink_free(&d);
        return 1;
    }
    const char *mocap = getenv("MOCAP_DIR");
    double cap_slide = mocap ? capture_slide(mocap) : NAN;
    glob_t g;
    if (glob("examples/ir/*.json", 0, NULL, &g)) {
        printf("bench_synth: no plans in examples/ir\n");
        return 1;
    }
    double hand[256];
    int nhand = 0, limit_frames = 0, seams = 0, seams_above = 0;
    double worst_seam = 0;
    long frames = 0;
    double seconds = 0, worst_hips = 0, worst_prim = 0;
    int prims = 0, low_ll = 0;
    synth_options o;
    synth_options_default(&o);
    for (size_t f = 0; f < g.gl_pathc; f++) {
        const char *name = g.gl_pathv[f];
        ir_plan plan;
        diag_sink pd;
        diag_sink_init(&pd);
        motion mo;
        sidecar sc;
        synth_stats ss;
        if (ir_read_file(name, &plan, &pd) || synth_plan(&m, model_path, &plan, &o, &mo, &sc, &ss, &pd)) {
            char buf[512];
            printf("%-44s refused: %s\n", name, diag_first_error(&pd, buf, sizeof buf));
            ir_free(&plan);
            diag_sink_free(&pd);
            continue;
        }
        double hips = 0;
        for (size_t a = 0; a < sc.nactions; a++) {
            const sidecar_action *sa = &sc.actions[a];
            for (size_t k = 0; k < sa->nconstraints; k++) {
                const sidecar_constraint *c = &sa->constraints[k];
                if (c->kind == IR_TRAJECTORY && c->error_cm > hips) hips = c->error_cm;
                if (c->kind == IR_KEYFRAME && nhand < 256) hand[nhand++] = c->error_cm;
            }
            for (size_t p = 0; p < sa->nprims; p++) {
                int pi = model_find(&m, sa->prims[p].name);
                if (pi >= 0 && sa->prims[p].loglik < m.prims[pi].stats.loglik_p5) {
                    low_ll++;
                    printf("  below the 5th percentile: %s step %zu (%s), log-likelihood %.1f < %.1f\n", name, p,
                           sa->prims[p].name, sa->prims[p].loglik, m.prims[pi].stats.loglik_p5);
                }
            }
        }
        meval_report r;
        double slide = NAN;
        if (!meval_run(name, &m.skel, &mo, &sc, &r, NULL)) {
            slide = r.slide_cm_s;
            if (!meval_model_limits(&r, &m, model_path, &m.skel, &mo, NULL)) limit_frames += r.limit_frames;
            if (!meval_model_seams(&r, &m, model_path, &m.skel, &sc, NULL)) {
                seams += r.nseams;
                seams_above += r.seams_above_model;
                if (r.max_vs_model > worst_seam) worst_seam = r.max_vs_model;
            }
            meval_free(&r);
        }
        printf("%-44s %4d frames %3d prims %7.1f ms (%6.0f frames/s, %5.2f ms/prim max)  hips end %.2f cm  "
               "slide %.2f cm/s\n",
               name, ss.nframes, ss.nprims, 1e3 * ss.seconds, ss.nframes / ss.seconds, 1e3 * ss.prim_seconds_max, hips,
               slide);
        frames += ss.nframes;
        seconds += ss.seconds;
        prims += ss.nprims;
        if (hips > worst_hips) worst_hips = hips;
        if (ss.prim_seconds_max > worst_prim) worst_prim = ss.prim_seconds_max;
        motion_free(&mo);
        sidecar_free(&sc);
        ir_free(&plan);
        diag_sink_free(&pd);
    }
    globfree(&g);
    qsort(hand, (size_t)nhand, sizeof *hand, bench_by_value);
    printf("synthesis: %ld frames in %.3f s = %.0f frames/s (goal >= 20000); %.2f ms per primitive mean, %.2f max\n",
           frames, seconds, seconds > 0 ? frames / seconds : 0.0, prims ? 1e3 * seconds / prims : 0.0,
           1e3 * worst_prim);
    printf("hips at path end: worst %.2f cm (goal <= 5)\n", worst_hips);
    if (nhand) {
        double median = nhand % 2 ? hand[nhand / 2] : 0.5 * (hand[nhand / 2 - 1] + hand[nhand / 2]);
        printf("hand keyframes: %d, median %.3f cm, max %.3f cm (goals 1 and 2 inside the reach envelope):", nhand,
               median, hand[nhand - 1]);
        for (int i = 0; i < nhand && i < 16; i++) printf(" %.2f", hand[i]);
        printf("\n");
    }
    printf("steps below the 5th percentile log-likelihood of their training latents: %d of %d\n", low_ll, prims);
    printf("capture foot slide (walk_normal_001): %.2f cm/s\n", cap_slide);
    printf("joint limits: %d of %ld frames with a joint beyond its limit (goal 0)\n", limit_frames, frames);
    printf("seams above the model's own accelerations: %d of %d, worst %.2f x (goal 0)\n", seams_above, seams,
           worst_seam);
    model_free(&m);
    diag_sink_free(&d);
    return 0;
}
