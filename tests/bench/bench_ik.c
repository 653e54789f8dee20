/* bench_ik — joint-limited arm IK per frame, clip editing and foot locking on a
 * Bandai-Namco walk ($MOCAP_DIR/bandai-namco-research-motiondataset/dataset-2).
 *
 * Per frame, the right hand is moved a third of the way to its shoulder and
 * 8 cm forward and solved with the arm chain (Ceres through the shim); the
 * median over passes of the CPU time per frame is printed with iterations and
 * errors, then the time of ik_edit_clip on one hold and of footlock_apply on
 * the whole clip.  Figures only. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/footlock.h"
#include "runtime/synth/ik.h"
#include "tests/bench/benchutil.h"

#define PASSES 5
#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"

int main(void)
{
    const char *dir = getenv("MOCAP_DIR");
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir ? dir : "../shared/mocap", WALK);
    skeleton s;
    motion m;
    diag_sink d;
    diag_sink_init(&d);
    ik_rig rig;
    if (bvh_read_file(path, &s, &m, &d) != 0 || ik_rig_init(&rig, &s, motion_trans(&m, 0), motion_rot(&m, 0), &d) != 0) {
        diag_print(&d, stderr);
        return 1;
    }
    int hand = skel_find(&s, "Hand_R"), upper = skel_find(&s, "UpperArm_R"), nj = s.njoints, rc = 0;
    ik_chain arm;
    quat *pose = malloc(sizeof(quat) * (size_t)nj);
    if (!pose || ik_chain_arm(&rig, IK_SIDE_RIGHT, 0, &arm, &d) != 0) return 1;
    double times[PASSES], worst = 0;
    long iterations = 0;
    for (int pass = 0; pass < PASSES && rc == 0; pass++) {
        double t0 = bench_thread_cpu_s();
        for (int f = 0; f < m.nframes && rc == 0; f++) {
            vec3 g[SKEL_MAX_JOINTS];
            fk_frame(&s, &m, f, g, NULL);
            memcpy(pose, motion_rot(&m, f), sizeof(quat) * (size_t)nj);
            vec3 towards = vec3_scale(vec3_sub(g[upper], g[hand]), 1.0 / 3.0);
            ik_target t = {.joint = hand, .has_position = 1,
                           .position = vec3_add(vec3_add(g[hand], towards), vec3_scale(rig.forward, 8))};
            ik_report rep;
            rc = ik_solve_pose(&rig, &arm, &t, 1, NULL, motion_trans(&m, f), pose, &rep, &d);
            if (pass == 0) {
                iterations += rep.iterations;
                worst = rep.position_error > worst ? rep.position_error : worst;
            }
        }
        times[pass] = (bench_thread_cpu_s() - t0) / m.nframes;
    }
    qsort(times, PASSES, sizeof times[0], bench_by_value);
    if (rc == 0)
        printf("ik arm: %d frames, median %.3f ms/frame (CPU), %.1f iterations/frame, worst error %.4f cm\n", m.nframes,
               times[PASSES / 2] * 1e3, (double)iterations / m.nframes, worst);

    /* one hold of 5 frames mid-clip with 15-frame blends */
    motion edited = {0};
    if (rc == 0) rc = motion_copy(&edited, &m);
    if (rc == 0) {
        vec3 g[SKEL_MAX_JOINTS];
        int key = m.nframes / 2;
        fk_frame(&s, &m, key, g, NULL);
        ik_constraint c = {.first = key, .last = key + 4, .chain = arm,
                           .target = {.joint = hand, .has_position = 1,
                                      .position = vec3_add(g[hand], vec3_add(vec3_scale(rig.forward, 8), vec3_make(0, 10, 0)))}};
        ik_report rep;
        double t0 = bench_thread_cpu_s();
        rc = ik_edit_clip(&rig, &edited, &c, 1, 15, NULL, &rep, &d);
        if (rc == 0)
            printf("ik edit: 35 frames solved in %.3f ms, error %.4f cm\n", (bench_thread_cpu_s() - t0) * 1e3, rep.position_error);
    }
    footlock_leg legs[2];
    if (rc == 0) rc = footlock_leg_find(&s, FOOTLOCK_LEFT, &legs[0], &d) || footlock_leg_find(&s, FOOTLOCK_RIGHT, &legs[1], &d);
    unsigned char *contact[2] = {malloc((size_t)m.nframes), malloc((size_t)m.nframes)};
    if (rc == 0 && contact[0] && contact[1]) {
        footlock_options o;
        footlock_options_default(&o);
        double t0 = bench_thread_cpu_s();
        rc = footlock_detect(&s, &m, &legs[0], &o, contact[0], &d) || footlock_detect(&s, &m, &legs[1], &o, contact[1], &d);
        const unsigned char *labels[2] = {contact[0], contact[1]};
        footlock_report rep;
        if (rc == 0) rc = footlock_apply(&s, &m, legs, 2, labels, &o, &rep, &d);
        if (rc == 0)
            printf("footlock: %d frames in %.3f ms (%.2f us/frame), %d plants, max error %.4f cm, hips drop %.2f cm\n",
                   m.nframes, (bench_thread_cpu_s() - t0) * 1e3, (bench_thread_cpu_s() - t0) * 1e6 / m.nframes, rep.plants, rep.max_error_cm,
                   rep.max_hips_drop_cm);
    }
    if (rc != 0) diag_print(&d, stderr);
    free(contact[0]);
    free(contact[1]);
    free(pose);
    motion_free(&edited);
    ik_rig_free(&rig);
    motion_free(&m);
    skel_free(&s);
    diag_sink_free(&d);
    return rc != 0;
}
