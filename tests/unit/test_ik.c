/* Joint-limited IK on real Bandai-Namco poses: hand targets at low, table and
 * high heights, unreachable targets, orientation and look-at targets, speed,
 * and IK editing of a walking clip with smooth blends. */
#include "tests/support/testrig.h"
#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/ik.h"

#define STAND "bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh"
#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"

typedef test_rig fixture;

/* Every chain coordinate inside its range (or not beyond the input where the input was outside). */
static void assert_within_limits(const fixture *fx, const ik_chain *c, const quat *before, const quat *after)
{
    for (int k = 0; k < c->njoints; k++) {
        int j = c->joints[k];
        vec3 in = ik_joint_coords(&fx->rig, j, before[j]), out = ik_joint_coords(&fx->rig, j, after[j]);
        for (int i = 0; i < 3; i++) {
            double lo = fmin(fx->rig.joints[j].lo[i], vec3_get(in, i));
            double hi = fmax(fx->rig.joints[j].hi[i], vec3_get(in, i));
            double v = vec3_get(out, i);
            if (v < lo - 1e-6 || v > hi + 1e-6) fail_msg("%s coordinate %d = %g outside [%g, %g]", fx->s.joints[j].name, i, v, lo, hi);
        }
    }
}

/* Joint coordinates are swing-twist below the shoulder's range: a forearm
 * turned about itself and then bent reads as exactly that turn and that bend
 * (a rotation vector would read a sideways swing as well); coordinates
 * round-trip through rotations either way. */
static void test_joint_coords_swing_twist(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    const char *names[] = {"LowerArm_L", "Hand_R", "Spine", "UpperLeg_L", "UpperArm_R"};
    for (int n = 0; n < 5; n++) {
        int j = test_rig_joint(&fx, names[n]);
        const ik_joint *jt = &fx.rig.joints[j];
        /* the shoulder swings up to 170 degrees, where a twist is not defined: a rotation vector */
        assert_int_equal(jt->swing_twist, n < 4);
        for (int i = 0; i < 3; i++) /* an orthonormal frame: twist about the bone, swings across it */
            for (int k = 0; k < 3; k++) assert_true(fabs(vec3_dot(jt->axis[i], jt->axis[k]) - (i == k)) < 1e-9);
        double turn = 1.4, bend = 1.1;
        quat q = quat_mul(jt->ref, quat_mul(quat_from_axis_angle(jt->axis[1], bend), quat_from_axis_angle(jt->axis[0], turn)));
        vec3 c = ik_joint_coords(&fx.rig, j, q);
        if (jt->swing_twist && (fabs(c.x - turn) > 1e-9 || fabs(c.y - bend) > 1e-9 || fabs(c.z) > 1e-9))
            fail_msg("%s: turn %.2f then bend %.2f reads (%g, %g, %g)", names[n], turn, bend, c.x, c.y, c.z);
        vec3 v = vec3_make(-0.7, 0.4, 0.9);
        vec3 back = ik_joint_coords(&fx.rig, j, ik_joint_rotation(&fx.rig, j, v));
        assert_true(vec3_dist(back, v) < 1e-9);
        /* q and -q are one rotation */
        assert_true(vec3_dist(ik_joint_coords(&fx.rig, j, quat_neg(q)), c) < 1e-9);
    }
    test_rig_unload(&fx);
}

/* A pose beyond the limits is brought inside: a limb joint is set to its bound;
 * a spine bent further than its range passes the rest up to the chest, whose
 * global rotation stays where the chest's own range allows. */
static void test_clamp_pose(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    int spine = test_rig_joint(&fx, "Spine"), chest = test_rig_joint(&fx, "Chest");
    int elbow = test_rig_joint(&fx, "LowerArm_R"), hips = test_rig_joint(&fx, "Hips");
    const ik_joint *js = &fx.rig.joints[spine], *jc = &fx.rig.joints[chest], *je = &fx.rig.joints[elbow];
    assert_int_equal(js->spill_to, chest);
    assert_int_equal(je->spill_to, -1);
    assert_false(fx.rig.joints[hips].limited); /* the hips carry the body */
    quat rot[SKEL_MAX_JOINTS];
    memcpy(rot, motion_rot(&fx.m, 0), sizeof(quat) * (size_t)fx.s.njoints);
    quat stance[SKEL_MAX_JOINTS];
    memcpy(stance, rot, sizeof(quat) * (size_t)fx.s.njoints);
    ik_clamp_pose(&fx.rig, rot); /* the stance is inside: nothing moves */
    for (int j = 0; j < fx.s.njoints; j++) assert_true(fabs(quat_dot(stance[j], rot[j])) > 1 - 1e-12);
    double over = 15 * GEOM_DEG;
    rot[spine] = ik_joint_rotation(&fx.rig, spine, vec3_make(0, js->hi[1] + over, 0));
    rot[elbow] = ik_joint_rotation(&fx.rig, elbow, vec3_make(je->hi[0] + 2 * over, 0.5, 0));
    quat chest_global = quat_mul(rot[spine], rot[chest]);
    ik_clamp_pose(&fx.rig, rot);
    vec3 cs = ik_joint_coords(&fx.rig, spine, rot[spine]), ce = ik_joint_coords(&fx.rig, elbow, rot[elbow]);
    assert_true(fabs(cs.y - js->hi[1]) < 1e-9);
    assert_true(fabs(ce.x - je->hi[0]) < 1e-9 && fabs(ce.y - 0.5) < 1e-9);
    vec3 cc = ik_joint_coords(&fx.rig, chest, rot[chest]);
    assert_true(cc.y > jc->lo[1] - 1e-9 && cc.y < jc->hi[1] + 1e-9);
    double kept = 2 * acos(fmin(1, fabs(quat_dot(quat_mul(rot[spine], rot[chest]), chest_global))));
    printf("clamp: spine %.0f deg over passes on to the chest, whose global rotation moved %.2f deg\n", over / GEOM_DEG,
           kept / GEOM_DEG);
    assert_true(kept < 1e-6); /* 15 degrees fit in the chest's range */
    /* the quick test that skips a joint (turned less than its nearest bound) never skips one beyond */
    unsigned seed = 7;
    for (int j = 0; j < fx.s.njoints; j++) {
        const ik_joint *jt = &fx.rig.joints[j];
        if (!jt->limited) continue;
        for (int k = 0; k < 200; k++) {
            vec3 axis = vec3_norm(vec3_make(rand_r(&seed) / (double)RAND_MAX - 0.5, rand_r(&seed) / (double)RAND_MAX - 0.5,
                                            rand_r(&seed) / (double)RAND_MAX - 0.5));
            quat q = quat_mul(jt->ref, quat_from_axis_angle(axis, 2 * acos(jt->inside_cos) * (rand_r(&seed) / (double)RAND_MAX)));
            vec3 c = ik_joint_coords(&fx.rig, j, q);
            for (int i = 0; i < 3; i++) assert_true(vec3_get(c, i) >= jt->lo[i] - 1e-9 && vec3_get(c, i) <= jt->hi[i] + 1e-9);
        }
    }
    test_rig_unload(&fx);
}

/* Blending towards an aim: the gaze turns by the weight's share of the angle
 * (a point behind the head is not reached through the eye), and the pull
 * fades with the weight. */
static void test_blend_target_turns_the_gaze(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    int head = test_rig_joint(&fx, "Head");
    vec3 g[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    fk_frame(&fx.s, &fx.m, 0, g, gr);
    vec3 axis = quat_rotate(quat_conj(gr[head]), fx.rig.forward); /* the gaze looks ahead */
    ik_target t = {0};
    t.joint = head;
    t.has_aim = 1;
    t.aim_axis = axis;
    t.aim_point = vec3_sub(g[head], vec3_scale(fx.rig.forward, 100)); /* straight behind */
    for (int k = 1; k < 4; k++) {
        double w = 0.25 * k;
        ik_target b = ik_blend_target(&t, w, g, gr);
        vec3 to = vec3_sub(b.aim_point, g[head]);
        double angle = acos(fmax(-1, fmin(1, vec3_dot(vec3_norm(to), fx.rig.forward))));
        assert_true(fabs(angle - w * GEOM_PI) < 1e-6);
        assert_true(fabs(vec3_len(to) - 100) < 1e-6);
        assert_true(b.fade == w && b.aim_weight == t.aim_weight);
    }
    test_rig_unload(&fx);
}

/* Elbow bend straight from the positions: 0 (straight) .. 150 degrees. */
static double elbow_bend_deg(const vec3 *g, int upper, int lower, int hand)
{
    vec3 a = vec3_norm(vec3_sub(g[lower], g[upper])), b = vec3_norm(vec3_sub(g[hand], g[lower]));
    return atan2(vec3_len(vec3_cross(a, b)), vec3_dot(a, b)) / GEOM_DEG;
}

typedef struct {
    double error, bend, shoulder_dist;
    ik_report rep;
} reach_result;

/* A hand of the pose (trans, start) to a point at the given height, forward
 * of its UpperArm joint. */
static reach_result reach_from(fixture *fx, const vec3 *trans, const quat *start, ik_side side, int with_spine,
                               double height, double forward)
{
    const char *names[2][3] = {{"UpperArm_L", "LowerArm_L", "Hand_L"}, {"UpperArm_R", "LowerArm_R", "Hand_R"}};
    int ua = test_rig_joint(fx, names[side][0]), la = test_rig_joint(fx, names[side][1]), hand = test_rig_joint(fx, names[side][2]);
    int nj = fx->s.njoints;
    vec3 g[SKEL_MAX_JOINTS];
    quat *pose = malloc(sizeof(quat) * nj), *before = malloc(sizeof(quat) * nj);
    memcpy(pose, start, sizeof(quat) * nj);
    memcpy(before, pose, sizeof(quat) * nj);
    fk_pose(&fx->s, trans, pose, g, NULL);
    vec3 target = vec3_add(g[ua], vec3_scale(fx->rig.forward, forward));
    target.y = height;
    ik_chain chain;
    assert_int_equal(ik_chain_arm(&fx->rig, side, with_spine, &chain, &fx->d), 0);
    ik_target t = {.joint = hand, .has_position = 1, .position = target};
    reach_result r;
    assert_int_equal(ik_solve_pose(&fx->rig, &chain, &t, 1, NULL, trans, pose, &r.rep, &fx->d), 0);
    assert_within_limits(fx, &chain, before, pose);
    fk_pose(&fx->s, trans, pose, g, NULL);
    r.error = vec3_dist(g[hand], target);
    assert_true(fabs(r.error - r.rep.position_error) < 1e-9);
    r.bend = elbow_bend_deg(g, ua, la, hand);
    assert_true(r.bend <= 150.5);
    r.shoulder_dist = vec3_dist(g[ua], target);
    /* joints outside the chain keep their rotation */
    for (int j = 0; j < nj; j++) {
        int in_chain = 0;
        for (int k = 0; k < chain.njoints; k++) in_chain |= chain.joints[k] == j;
        if (!in_chain) assert_memory_equal(&pose[j], &before[j], sizeof(quat));
    }
    free(pose);
    free(before);
    return r;
}

static reach_result reach(fixture *fx, ik_side side, int with_spine, double height, double forward)
{
    return reach_from(fx, motion_trans(&fx->m, 0), motion_rot(&fx->m, 0), side, with_spine, height, forward);
}

static double arm_length(fixture *fx, ik_side side)
{
    const char *la = side == IK_SIDE_LEFT ? "LowerArm_L" : "LowerArm_R", *h = side == IK_SIDE_LEFT ? "Hand_L" : "Hand_R";
    return vec3_len(fx->s.joints[test_rig_joint(fx, la)].offset) + vec3_len(fx->s.joints[test_rig_joint(fx, h)].offset);
}

static void test_reach_heights(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    double L = arm_length(&fx, IK_SIDE_RIGHT);
    assert_true(L > 40 && L < 55);
    for (int side = IK_SIDE_LEFT; side <= IK_SIDE_RIGHT; side++) {
        /* high (160 cm): in front of and above the shoulder, with the arm alone */
        reach_result high = reach(&fx, side, 0, 160, 25);
        assert_true(high.shoulder_dist < 0.95 * L);
        if (high.error >= 1.0) fail_msg("high reach error %.3f cm", high.error);
        /* table (90 cm) in front: needs a little spine flexion */
        reach_result table = reach(&fx, side, 1, 90, 30);
        if (table.error >= 1.0) fail_msg("table reach error %.3f cm", table.error);
        printf("reach %s: high %.4f cm (%d it), table %.4f cm (%d it)\n", side == IK_SIDE_LEFT ? "left" : "right",
               high.error, high.rep.iterations, table.error, table.rep.iterations);
    }
    test_rig_unload(&fx);
}

static void test_unreachable_low_target_closest_pose(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    double L = arm_length(&fx, IK_SIDE_RIGHT);
    /* 30 cm above the floor while standing: out of reach even with the spine bent to its limit */
    reach_result low = reach(&fx, IK_SIDE_RIGHT, 1, 30, 20);
    assert_true(low.error > 10);
    /* closest feasible: the arm is straight (the elbow on its 0 degree limit) and points at the target */
    assert_true(low.bend < 2.0);
    assert_true(low.error < low.shoulder_dist - L + 0.5);
    assert_true(low.rep.joints_at_limit >= 1);
    test_rig_unload(&fx);
}

/* A squat made by the IK itself (hips 40 cm lower, feet kept where they
 * stand, legs within their limits); from there the 30 cm target is in reach. */
static void test_low_target_from_squat(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    int nj = fx.s.njoints, hips = test_rig_joint(&fx, "Hips"), feet[2] = {test_rig_joint(&fx, "Foot_L"), test_rig_joint(&fx, "Foot_R")};
    vec3 *trans = malloc(sizeof(vec3) * nj);
    quat *pose = malloc(sizeof(quat) * nj);
    memcpy(trans, motion_trans(&fx.m, 0), sizeof(vec3) * nj);
    memcpy(pose, motion_rot(&fx.m, 0), sizeof(quat) * nj);
    vec3 g[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    fk_pose(&fx.s, trans, pose, g, gr);
    int root = fx.s.joints[hips].parent;
    quat to_local = root >= 0 ? quat_conj(gr[root]) : quat_identity();
    trans[hips] = vec3_add(trans[hips], quat_rotate(to_local, vec3_make(0, -40, 0)));
    ik_chain legs, right_leg;
    assert_int_equal(ik_chain_leg(&fx.rig, IK_SIDE_LEFT, &legs, &fx.d), 0);
    assert_int_equal(ik_chain_leg(&fx.rig, IK_SIDE_RIGHT, &right_leg, &fx.d), 0);
    assert_int_equal(ik_chain_merge(&legs, &right_leg, &fx.d), 0);
    ik_target stand[2] = {{.joint = feet[0], .has_position = 1, .position = g[feet[0]]},
                          {.joint = feet[1], .has_position = 1, .position = g[feet[1]]}};
    ik_report rep;
    assert_int_equal(ik_solve_pose(&fx.rig, &legs, stand, 2, NULL, trans, pose, &rep, &fx.d), 0);
    if (rep.position_error > 1.0) fail_msg("squat: foot %.3f cm off", rep.position_error);
    assert_within_limits(&fx, &legs, motion_rot(&fx.m, 0), pose);
    reach_result low = reach_from(&fx, trans, pose, IK_SIDE_RIGHT, 1, 30, 25);
    if (low.error >= 1.0) fail_msg("low reach from the squat: error %.3f cm", low.error);
    printf("reach low from a squat: feet %.4f cm, hand %.4f cm (%d it)\n", rep.position_error, low.error, low.rep.iterations);
    free(trans);
    free(pose);
    test_rig_unload(&fx);
}

static void test_orientation_and_look_at(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    int nj = fx.s.njoints, hand = test_rig_joint(&fx, "Hand_R"), head = test_rig_joint(&fx, "Head");
    vec3 g[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    quat *pose = malloc(sizeof(quat) * nj), *before = malloc(sizeof(quat) * nj);
    memcpy(pose, motion_rot(&fx.m, 0), sizeof(quat) * nj);
    memcpy(before, pose, sizeof(quat) * nj);
    fk_pose(&fx.s, motion_trans(&fx.m, 0), pose, g, gr);

    /* hand forward and up a bit, turned 40 degrees about the forearm */
    vec3 forearm = vec3_norm(vec3_sub(g[hand], g[test_rig_joint(&fx, "LowerArm_R")]));
    ik_target t = {.joint = hand, .has_position = 1, .position = vec3_add(g[hand], vec3_make(0, 15, 0)),
                   .has_orientation = 1, .orientation = quat_mul(quat_from_axis_angle(forearm, 40 * GEOM_DEG), gr[hand])};
    t.position = vec3_add(t.position, vec3_scale(fx.rig.forward, 15));
    ik_chain arm;
    assert_int_equal(ik_chain_arm(&fx.rig, IK_SIDE_RIGHT, 0, &arm, &fx.d), 0);
    ik_report rep;
    assert_int_equal(ik_solve_pose(&fx.rig, &arm, &t, 1, NULL, motion_trans(&fx.m, 0), pose, &rep, &fx.d), 0);
    assert_within_limits(&fx, &arm, before, pose);
    if (rep.position_error > 1.0 || rep.orientation_error > 1.0 * GEOM_DEG)
        fail_msg("hand pose error %.3f cm %.3f deg", rep.position_error, rep.orientation_error / GEOM_DEG);

    /* look at a point 2 m away, 35 degrees to the left and 20 degrees down */
    memcpy(pose, before, sizeof(quat) * nj);
    vec3 face = quat_rotate(quat_conj(gr[head]), fx.rig.forward); /* the head's forward, local */
    vec3 dir = quat_rotate(quat_from_axis_angle(vec3_make(0, 1, 0), 35 * GEOM_DEG), fx.rig.forward);
    dir = quat_rotate(quat_from_axis_angle(fx.rig.left, 20 * GEOM_DEG), dir);
    ik_target look = {.joint = head, .has_aim = 1, .aim_axis = face, .aim_point = vec3_add(g[head], vec3_scale(dir, 200))};
    ik_chain neck;
    assert_int_equal(ik_chain_head(&fx.rig, &neck, &fx.d), 0);
    assert_int_equal(ik_solve_pose(&fx.rig, &neck, &look, 1, NULL, motion_trans(&fx.m, 0), pose, &rep, &fx.d), 0);
    assert_within_limits(&fx, &neck, before, pose);
    if (rep.aim_error > 1.0 * GEOM_DEG) fail_msg("look-at error %.3f deg", rep.aim_error / GEOM_DEG);

    /* looking straight back is beyond the neck: the head turns as far as its limits let it */
    memcpy(pose, before, sizeof(quat) * nj);
    look.aim_point = vec3_sub(g[head], vec3_scale(fx.rig.forward, 200));
    look.aim_point = vec3_add(look.aim_point, vec3_scale(fx.rig.left, 20));
    assert_int_equal(ik_solve_pose(&fx.rig, &neck, &look, 1, NULL, motion_trans(&fx.m, 0), pose, &rep, &fx.d), 0);
    assert_within_limits(&fx, &neck, before, pose);
    assert_true(rep.aim_error > 60 * GEOM_DEG);
    assert_true(rep.joints_at_limit >= 2); /* neck and head twist */
    free(pose);
    free(before);
    test_rig_unload(&fx);
}

static void test_rejects_bad_targets(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    ik_chain arm;
    assert_int_equal(ik_chain_arm(&fx.rig, IK_SIDE_RIGHT, 0, &arm, &fx.d), 0);
    quat *pose = malloc(sizeof(quat) * fx.s.njoints);
    memcpy(pose, motion_rot(&fx.m, 0), sizeof(quat) * fx.s.njoints);
    ik_target t = {.joint = test_rig_joint(&fx, "Hand_R"), .has_position = 1, .position = vec3_make(NAN, 0, 0)};
    assert_int_equal(ik_solve_pose(&fx.rig, &arm, &t, 1, NULL, motion_trans(&fx.m, 0), pose, NULL, &fx.d), -1);
    t.has_position = 0;
    assert_int_equal(ik_solve_pose(&fx.rig, &arm, &t, 1, NULL, motion_trans(&fx.m, 0), pose, NULL, &fx.d), -1);
    t.joint = 999;
    assert_int_equal(ik_solve_pose(&fx.rig, &arm, &t, 1, NULL, motion_trans(&fx.m, 0), pose, NULL, &fx.d), -1);
    t.joint = test_rig_joint(&fx, "Hand_R");
    t.has_position = 1;
    t.position = vec3_make(0, 100, 0);
    ik_chain twice = arm;
    twice.joints[twice.njoints++] = arm.joints[0];
    assert_int_equal(ik_solve_pose(&fx.rig, &twice, &t, 1, NULL, motion_trans(&fx.m, 0), pose, NULL, &fx.d), -1);
    ik_constraint c = {.first = 5, .last = fx.m.nframes, .chain = arm, .target = t};
    assert_int_equal(ik_edit_clip(&fx.rig, &fx.m, &c, 1, 5, NULL, NULL, &fx.d), -1);
    assert_memory_equal(pose, motion_rot(&fx.m, 0), sizeof(quat) * fx.s.njoints);
    assert_int_equal(fx.d.errors, 5);
    free(pose);
    test_rig_unload(&fx);
}

/* CPU time of this thread: less disturbed by other load than wall time. */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Arm IK per frame of a walk: the hand a third of the way towards its
 * shoulder and 8 cm forward (within reach on every frame). */
static void test_speed_per_frame(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, WALK);
    int hand = test_rig_joint(&fx, "Hand_R"), upper = test_rig_joint(&fx, "UpperArm_R"), nj = fx.s.njoints;
    ik_chain arm;
    assert_int_equal(ik_chain_arm(&fx.rig, IK_SIDE_RIGHT, 0, &arm, &fx.d), 0);
    quat *pose = malloc(sizeof(quat) * nj);
    vec3 g[SKEL_MAX_JOINTS];
    int frames = fx.m.nframes < 200 ? fx.m.nframes : 200;
    double worst = 0, t0 = now_s();
    long iterations = 0;
    for (int f = 0; f < frames; f++) {
        memcpy(pose, motion_rot(&fx.m, f), sizeof(quat) * nj);
        fk_frame(&fx.s, &fx.m, f, g, NULL);
        vec3 towards = vec3_scale(vec3_sub(g[upper], g[hand]), 1.0 / 3.0);
        ik_target t = {.joint = hand, .has_position = 1,
                       .position = vec3_add(vec3_add(g[hand], towards), vec3_scale(fx.rig.forward, 8))};
        ik_report rep;
        assert_int_equal(ik_solve_pose(&fx.rig, &arm, &t, 1, NULL, motion_trans(&fx.m, f), pose, &rep, &fx.d), 0);
        worst = fmax(worst, rep.position_error);
        iterations += rep.iterations;
    }
    double per_frame_ms = (now_s() - t0) / frames * 1e3;
    printf("ik: %d frames, %.3f ms per frame, %.1f iterations per frame, worst error %.4f cm\n", frames,
           per_frame_ms, (double)iterations / frames, worst);
    assert_true(worst < 1.0); /* speed: bench_ik gives the optimised figure */
    free(pose);
    test_rig_unload(&fx);
}

/* Largest second difference of a joint's global position over frames [a, b]. */
static double max_accel(const fixture *fx, const motion *m, int j, int a, int b)
{
    vec3 g0[SKEL_MAX_JOINTS], g1[SKEL_MAX_JOINTS], g2[SKEL_MAX_JOINTS];
    double worst = 0;
    for (int f = a + 1; f < b; f++) {
        fk_frame(&fx->s, m, f - 1, g0, NULL);
        fk_frame(&fx->s, m, f, g1, NULL);
        fk_frame(&fx->s, m, f + 1, g2, NULL);
        vec3 acc = vec3_add(vec3_sub(g2[j], vec3_scale(g1[j], 2)), g0[j]);
        worst = fmax(worst, vec3_len(acc));
    }
    return worst;
}

/* Moves the right hand 8 cm forward and 10 cm up from where it is mid-walk and
 * holds it there for 5 frames.  Over the blend windows, *reach is the largest
 * distance of the unedited hand from the target and *speed its largest speed
 * (cm per frame). */
static double edit_walk(fixture *fx, int blend, motion *edited, double *reach, double *speed)
{
    int hand = test_rig_joint(fx, "Hand_R");
    assert_int_equal(motion_copy(edited, &fx->m), 0);
    vec3 g[SKEL_MAX_JOINTS];
    int key = fx->m.nframes / 2;
    fk_frame(&fx->s, &fx->m, key, g, NULL);
    vec3 offset = vec3_add(vec3_scale(fx->rig.forward, 8), vec3_make(0, 10, 0));
    ik_constraint c = {.first = key, .last = key + 4,
                       .target = {.joint = hand, .has_position = 1, .position = vec3_add(g[hand], offset)}};
    assert_int_equal(ik_chain_arm(&fx->rig, IK_SIDE_RIGHT, 0, &c.chain, &fx->d), 0);
    *reach = *speed = 0;
    vec3 last = vec3_zero();
    for (int f = c.first - blend; f <= c.last + blend; f++) {
        fk_frame(&fx->s, &fx->m, f, g, NULL);
        *reach = fmax(*reach, vec3_dist(g[hand], c.target.position));
        if (f > c.first - blend) *speed = fmax(*speed, vec3_dist(g[hand], last));
        last = g[hand];
    }
    ik_report rep;
    assert_int_equal(ik_edit_clip(&fx->rig, edited, &c, 1, blend, NULL, &rep, &fx->d), 0);
    /* the hold: hand at the point on every constrained frame */
    for (int f = c.first; f <= c.last; f++) {
        fk_frame(&fx->s, edited, f, g, NULL);
        if (vec3_dist(g[hand], c.target.position) >= 1.0)
            fail_msg("frame %d: hand %.3f cm from the target", f, vec3_dist(g[hand], c.target.position));
    }
    return rep.position_error;
}

static void test_edit_clip_blends_smoothly(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, WALK);
    int hand = test_rig_joint(&fx, "Hand_R"), nf = fx.m.nframes, key = nf / 2;
    int blend = 15; /* 0.5 s at 30 fps */
    motion edited;
    double reach, speed;
    edit_walk(&fx, blend, &edited, &reach, &speed);
    /* frames outside the blend windows are untouched */
    for (int f = 0; f < nf; f++)
        if (f <= key - blend || f >= key + 4 + blend)
            for (int j = 0; j < fx.s.njoints; j++)
                assert_true(quat_angle_between(motion_rot(&edited, f)[j], motion_rot(&fx.m, f)[j]) < 1e-9);
    /* the hand goes from its walk to rest at the target and back within the
     * windows along h(t) = lerp(walk(t), target, w(t)), so its acceleration is
     * at most the walk's + 2 max|w'| max|walk'| + max|w''| max|target - walk|
     * with smootherstep's max|w'| = 1.875 / blend, max|w''| = 5.77 / blend^2 */
    double before = max_accel(&fx, &fx.m, hand, 1, nf - 2), after = max_accel(&fx, &edited, hand, 1, nf - 2);
    double bound = before + 2 * 1.875 * speed / blend + 5.77 * reach / (blend * blend);
    printf("edit: hand max acceleration %.3f -> %.3f cm/frame^2 (bound %.3f)\n", before, after, bound);
    assert_true(after <= bound);
    /* without blending, the edit is a jump: the same check must fail */
    motion hard;
    edit_walk(&fx, 0, &hard, &reach, &speed);
    assert_true(max_accel(&fx, &hard, hand, 1, nf - 2) > bound);
    motion_free(&hard);
    motion_free(&edited);
    test_rig_unload(&fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_joint_coords_swing_twist),
        cmocka_unit_test(test_clamp_pose),
        cmocka_unit_test(test_blend_target_turns_the_gaze),
        cmocka_unit_test(test_reach_heights),
        cmocka_unit_test(test_unreachable_low_target_closest_pose),
        cmocka_unit_test(test_low_target_from_squat),
        cmocka_unit_test(test_orientation_and_look_at),
        cmocka_unit_test(test_rejects_bad_targets),
        cmocka_unit_test(test_speed_per_frame),
        cmocka_unit_test(test_edit_clip_blends_smoothly),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
