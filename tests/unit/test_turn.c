/* Procedural turn and short move on the spot on a real Bandai-Namco standing
 * pose, checked by forward kinematics of the output: final facing and hips'
 * floor point, the hips staying on their floor path, planted feet not
 * sliding, swing clearance, smoothness (no acceleration spikes), leg joint
 * limits, the last frame being the start pose turned and shifted, the leading
 * foot, frame counts and errors on bad input. */
#include "tests/support/testrig.h"
#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/ik.h"
#include "runtime/synth/turn.h"

/* frame 0: relaxed standing, arms hanging (the rig's reference stance) */
#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"
#define STAND "bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh"

typedef test_rig fixture;

static double wrap_angle(double a) { return atan2(sin(a), cos(a)); }

/* Facing angle (forward = (sin a, 0, cos a)) of the line from a right to a left joint. */
static double facing_of(const vec3 *g, int left, int right)
{
    vec3 l = vec3_sub(g[left], g[right]);
    return atan2(-l.z, l.x); /* forward is the left vector turned by -90 degrees about Y */
}

typedef struct {
    int nframes, nsteps;
    double facing_err_deg;      /* hips and shoulders, largest */
    double hips_end_cm;         /* hips' floor point on the last frame from its start + (dx, dz) */
    double hips_drift_cm;       /* hips' floor point from the segment start..end, largest over frames */
    double hips_drop_cm;        /* hips below their start height, largest */
    double slide_cm;            /* planted Foot or Toes joint from where its plant began, largest */
    double slide_deg;           /* planted foot's orientation, likewise */
    double lift_min, lift_max;  /* peak ankle lift of the swings, smallest and largest, cm */
    double accel_cm[2];         /* largest second difference of a leg / other joint's position, cm per frame^2 */
    /* the hips' yaw and progress along (dx, dz), each where it changes: */
    double yaw_accel_ratio;     /* largest frame-to-frame change of speed, in units of one step's share / T^2 */
    double end_speed_ratio;     /* speed (also the shoulders' yaw) on the first and last frame, / the mean speed */
    double boundary_speed_ratio; /* speed between steps, slowest, / the mean speed (1 without inner steps) */
    double lead_deg;            /* shoulders ahead of the hips in the turn's direction (either way without one), largest */
    double final_err_cm;        /* last frame vs the start pose turned, largest joint distance */
    double ms_per_frame;
    int first_side;             /* the foot that lifts first: 0 left, 1 right */
} turn_result;

/* Speed profile of a quantity x over frames (yaw, radians, or progress, cm)
 * that changes by total over nsteps steps: folds its largest speed change,
 * speed at the ends and slowest speed between steps into r (see turn_result). */
static void speed_profile(const double *x, int nframes, int nsteps, double total, int ends_only, turn_result *r)
{
    double step_frames = (nframes - 1.0) / nsteps, unit = fabs(total) / nsteps / (step_frames * step_frames);
    double mean_speed = fabs(total) / (nframes - 1), prev_speed = 0;
    for (int f = 1; f < nframes; f++) {
        double speed = x[f] - x[f - 1];
        if (f == 1 || f == nframes - 1) r->end_speed_ratio = fmax(r->end_speed_ratio, fabs(speed) / mean_speed);
        if (ends_only) continue;
        if (f > 1) r->yaw_accel_ratio = fmax(r->yaw_accel_ratio, fabs(speed - prev_speed) / unit);
        int boundary = (int)lround(step_frames * lround(f / step_frames));
        if (f == boundary && f < nframes - 1) r->boundary_speed_ratio = fmin(r->boundary_speed_ratio, fabs(speed) / mean_speed);
        prev_speed = speed;
    }
}

/* Every leg coordinate inside its range (or not beyond the start pose's where that is outside). */
static void assert_legs_within_limits(const fixture *fx, const quat *start, const quat *pose)
{
    static const char *const names[] = {"UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"};
    for (int k = 0; k < 6; k++) {
        int j = test_rig_joint(fx, names[k]);
        vec3 in = ik_joint_coords(&fx->rig, j, start[j]), out = ik_joint_coords(&fx->rig, j, pose[j]);
        for (int i = 0; i < 3; i++) {
            double lo = fmin(fx->rig.joints[j].lo[i], vec3_get(in, i));
            double hi = fmax(fx->rig.joints[j].hi[i], vec3_get(in, i));
            double v = vec3_get(out, i);
            if (v < lo - 1e-6 || v > hi + 1e-6) fail_msg("%s coordinate %d = %g outside [%g, %g]", names[k], i, v, lo, hi);
        }
    }
}

/* Largest second difference of joint positions over frames of gpos (nframes
 * x njoints), for the leg joints ([0]: UpperLeg, LowerLeg, Foot, Toes) and
 * the others ([1]), in cm per frame^2. */
static void max_accel(const skeleton *s, const vec3 *g, int nframes, double out[2])
{
    int nj = s->njoints;
    out[0] = out[1] = 0;
    for (int j = 0; j < nj; j++) {
        const char *n = s->joints[j].name;
        int leg = !strncmp(n, "UpperLeg", 8) || !strncmp(n, "LowerLeg", 8) || !strncmp(n, "Foot", 4) || !strncmp(n, "Toes", 4);
        for (int f = 1; f + 1 < nframes; f++) {
            vec3 a = g[(size_t)(f - 1) * nj + j], b = g[(size_t)f * nj + j], c = g[(size_t)(f + 1) * nj + j];
            out[!leg] = fmax(out[!leg], vec3_len(vec3_add(vec3_sub(a, b), vec3_sub(c, b))));
        }
    }
}

/* Composes a turn by angle_deg with a move by (dx, dz) from (trans0, rot0)
 * and measures it; turn_compose itself when dx = dz = 0. */
static turn_result run_move(fixture *fx, const vec3 *trans0, const quat *rot0, double angle_deg, double dx, double dz,
                            const turn_options *o)
{
    turn_result r;
    memset(&r, 0, sizeof r);
    const double fps = 30, angle = angle_deg * GEOM_DEG, distance = hypot(dx, dz);
    const int moves = distance > 0;
    int nj = fx->s.njoints;
    r.nframes = turn_move_nframes(angle, dx, dz, fps, o);
    r.nsteps = (int)fmax(ceil(fabs(angle_deg) / o->max_step_deg - 1e-9), ceil(distance / o->max_step_cm - 1e-9));
    double step_s = fmax(o->step_s, distance / r.nsteps / 25); /* a shift lasts at least 1 s per 25 cm */
    assert_int_equal(r.nframes, (int)lround(r.nsteps * step_s * fps) + 1);
    if (!moves) assert_int_equal(turn_nframes(angle, fps, o), r.nframes);
    motion out;
    assert_int_equal(motion_init(&out, r.nframes, nj, 1), 0);
    unsigned char *contact[2] = {malloc((size_t)r.nframes), malloc((size_t)r.nframes)};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int rc = moves ? turn_compose_move(&fx->rig, trans0, rot0, angle, dx, dz, fps, o, &out, contact[0], contact[1], &fx->d)
                   : turn_compose(&fx->rig, trans0, rot0, angle, fps, o, &out, contact[0], contact[1], &fx->d);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (rc != 0) {
        diag_print(&fx->d, stderr);
        fail_msg("turn_compose failed");
    }
    r.ms_per_frame = ((t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6) / r.nframes;
    assert_true(out.fps == fps);

    vec3 *g = malloc(sizeof(vec3) * nj * r.nframes);
    quat *gr = malloc(sizeof(quat) * nj * r.nframes);
    for (int f = 0; f < r.nframes; f++) fk_frame(&fx->s, &out, f, g + (size_t)f * nj, gr + (size_t)f * nj);
    const vec3 *g0 = g, *gl = g + (size_t)(r.nframes - 1) * nj;
    int hips = test_rig_joint(fx, "Hips"), ul = test_rig_joint(fx, "UpperLeg_L"), ur = test_rig_joint(fx, "UpperLeg_R");
    int al = test_rig_joint(fx, "UpperArm_L"), ar = test_rig_joint(fx, "UpperArm_R");
    int foot[2] = {test_rig_joint(fx, "Foot_L"), test_rig_joint(fx, "Foot_R")}, toes[2] = {test_rig_joint(fx, "Toes_L"), test_rig_joint(fx, "Toes_R")};

    /* frame 0 is the start pose */
    vec3 gs[SKEL_MAX_JOINTS];
    fk_pose(&fx->s, trans0, rot0, gs, NULL);
    for (int j = 0; j < nj; j++)
        if (vec3_dist(g0[j], gs[j]) > 1e-6) fail_msg("frame 0: %s %.3g cm from the start pose", fx->s.joints[j].name, vec3_dist(g0[j], gs[j]));

    r.facing_err_deg = fmax(fabs(wrap_angle(facing_of(gl, ul, ur) - facing_of(g0, ul, ur) - angle)),
                            fabs(wrap_angle(facing_of(gl, al, ar) - facing_of(g0, al, ar) - angle))) / GEOM_DEG;
    vec3 pivot = g0[hips], shift = vec3_make(dx, 0, dz);
    quat turned = quat_from_axis_angle(vec3_make(0, 1, 0), angle);
    for (int j = 0; j < nj; j++) {
        vec3 want = vec3_add(vec3_add(pivot, shift), quat_rotate(turned, vec3_sub(g0[j], pivot)));
        r.final_err_cm = fmax(r.final_err_cm, vec3_dist(gl[j], want));
    }
    r.hips_end_cm = hypot(gl[hips].x - pivot.x - dx, gl[hips].z - pivot.z - dz);
    double *progress = malloc(sizeof(double) * r.nframes); /* hips' floor point along (dx, dz), cm */
    for (int f = 0; f < r.nframes; f++) {
        vec3 h = vec3_sub(g[(size_t)f * nj + hips], pivot);
        h.y = 0;
        double along = moves ? vec3_dot(h, shift) / distance : 0, t = moves ? fmin(fmax(along / distance, 0), 1) : 0;
        r.hips_drift_cm = fmax(r.hips_drift_cm, vec3_dist(h, vec3_scale(shift, t)));
        r.hips_drop_cm = fmax(r.hips_drop_cm, pivot.y - g[(size_t)f * nj + hips].y);
        progress[f] = along;
        assert_legs_within_limits(fx, rot0, motion_rot(&out, f));
    }

    /* plants and swings, per foot */
    r.lift_min = INFINITY;
    int first_lift[2] = {-1, -1}, swings[2] = {0, 0};
    for (int side = 0; side < 2; side++) {
        int plant_start = 0;
        double peak = 0;
        for (int f = 0; f < r.nframes; f++) {
            const vec3 *gf = g + (size_t)f * nj;
            if (contact[side][f]) {
                if (f > 0 && !contact[side][f - 1]) { /* landed: close the swing */
                    r.lift_min = fmin(r.lift_min, peak);
                    r.lift_max = fmax(r.lift_max, peak);
                    plant_start = f;
                }
                const vec3 *gp = g + (size_t)plant_start * nj;
                r.slide_cm = fmax(r.slide_cm, vec3_dist(gf[foot[side]], gp[foot[side]]));
                r.slide_cm = fmax(r.slide_cm, vec3_dist(gf[toes[side]], gp[toes[side]]));
                r.slide_deg = fmax(r.slide_deg, quat_angle_between(gr[(size_t)f * nj + foot[side]],
                                                                   gr[(size_t)plant_start * nj + foot[side]]) / GEOM_DEG);
            } else {
                if (f == 0 || contact[side][f - 1]) {
                    swings[side]++;
                    peak = 0;
                    if (first_lift[side] < 0) first_lift[side] = f;
                }
                peak = fmax(peak, gf[foot[side]].y - g0[foot[side]].y);
            }
        }
        assert_int_equal(contact[side][r.nframes - 1], 1);
        assert_int_equal(swings[side], r.nsteps); /* one swing per step and foot */
    }
    r.first_side = first_lift[0] >= 0 && first_lift[0] < first_lift[1] ? 0 : 1;

    /* The body's yaw and shift ease in and out and their speed does not jump:
     * with delta a step's share and T the step, a smootherstep (one step)
     * peaks at 5.77 delta / T^2, the eased first and last steps of longer
     * motions at 3.9 delta / T^2, while a speed jump from rest to one step
     * per step within a frame would be delta / (T dt) = 15 delta / T^2 at 30 fps. */
    r.boundary_speed_ratio = 1;
    if (moves) speed_profile(progress, r.nframes, r.nsteps, distance, 0, &r);
    if (angle != 0) {
        const int line[2][2] = {{ul, ur}, {al, ar}};
        for (int k = 0; k < 2; k++) { /* unwrapped yaw of the hips' (k = 0) and the shoulders' line */
            progress[0] = 0;
            for (int f = 1; f < r.nframes; f++)
                progress[f] = progress[f - 1] + wrap_angle(facing_of(g + (size_t)f * nj, line[k][0], line[k][1]) -
                                                           facing_of(g + (size_t)(f - 1) * nj, line[k][0], line[k][1]));
            speed_profile(progress, r.nframes, r.nsteps, angle, k, &r);
        }
    }
    free(progress);

    double twist0 = facing_of(g0, al, ar) - facing_of(g0, ul, ur);
    for (int f = 0; f < r.nframes; f++) {
        const vec3 *gf = g + (size_t)f * nj;
        double lead_rad = wrap_angle(facing_of(gf, al, ar) - facing_of(gf, ul, ur) - twist0);
        r.lead_deg = fmax(r.lead_deg, (angle > 0 ? lead_rad : angle < 0 ? -lead_rad : fabs(lead_rad)) / GEOM_DEG);
    }

    /* Smoothness: no joint accelerates harder than anywhere in a captured
     * normal walk (legs and upper body separately), which a pop — an IK flip,
     * a speed jump between steps — would exceed by far. */
    max_accel(&fx->s, g, r.nframes, r.accel_cm);
    printf("turn %+6.1f deg move (%+.0f, %+.0f) cm: %d frames %d steps, %s foot first, facing err %.3f deg, hips end %.3f cm, drift %.3f cm, drop %.2f cm, slide %.4f cm %.4f deg, "
           "lift %.2f..%.2f cm, yaw accel %.2f delta/T^2, speed at ends %.3f between steps %.2f of mean, accel legs %.3f rest %.3f cm/frame^2, shoulder lead %.2f deg, final %.4f cm, %.2f ms/frame\n",
           angle_deg, dx, dz, r.nframes, r.nsteps, r.first_side ? "right" : "left", r.facing_err_deg, r.hips_end_cm, r.hips_drift_cm, r.hips_drop_cm, r.slide_cm, r.slide_deg, r.lift_min,
           r.lift_max, r.yaw_accel_ratio, r.end_speed_ratio, r.boundary_speed_ratio, r.accel_cm[0], r.accel_cm[1], r.lead_deg, r.final_err_cm, r.ms_per_frame);
    free(contact[0]);
    free(contact[1]);
    free(g);
    free(gr);
    motion_free(&out);
    return r;
}

/* max_accel of a captured normal walk at 30 fps, like the turns. */
static void walk_accel(double out[2])
{
    skeleton s;
    motion m;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(bvh_read_file(test_mocap_path(WALK), &s, &m, &d), 0);
    assert_true(m.fps == 30);
    vec3 *g = malloc(sizeof(vec3) * s.njoints * m.nframes);
    for (int f = 0; f < m.nframes; f++) fk_frame(&s, &m, f, g + (size_t)f * s.njoints, NULL);
    max_accel(&s, g, m.nframes, out);
    printf("captured walk: accel legs %.3f rest %.3f cm/frame^2\n", out[0], out[1]);
    free(g);
    motion_free(&m);
    skel_free(&s);
    diag_sink_free(&d);
}

/* A turn by angle_deg with a move by forward_cm and left_cm in the start
 * pose's frame, from the captured stance or (synthetic_start) the same stance
 * elsewhere; lead_side is the foot expected to step first (0 left, 1 right). */
static void check_move(double angle_deg, double forward_cm, double left_cm, int synthetic_start, int lead_side)
{
    fixture fx;
    test_rig_load(&fx, STAND);
    int nj = fx.s.njoints;
    vec3 *trans = malloc(sizeof(vec3) * nj);
    quat *rot = malloc(sizeof(quat) * nj);
    memcpy(trans, motion_trans(&fx.m, 0), sizeof(vec3) * nj);
    memcpy(rot, motion_rot(&fx.m, 0), sizeof(quat) * nj);
    if (synthetic_start) { /* the same stance elsewhere, facing 70 degrees left: the turn is relative to it */
        quat q = quat_from_axis_angle(vec3_make(0, 1, 0), 70 * GEOM_DEG);
        trans[0] = vec3_add(quat_rotate(q, trans[0]), vec3_make(150, 0, -80));
        rot[0] = quat_mul(q, rot[0]);
    }
    turn_options o;
    turn_options_default(&o);
    vec3 gs[SKEL_MAX_JOINTS];
    fk_pose(&fx.s, trans, rot, gs, NULL);
    double facing = facing_of(gs, test_rig_joint(&fx, "UpperLeg_L"), test_rig_joint(&fx, "UpperLeg_R"));
    double dx = forward_cm * sin(facing) + left_cm * cos(facing), dz = forward_cm * cos(facing) - left_cm * sin(facing);
    turn_result r = run_move(&fx, trans, rot, angle_deg, dx, dz, &o);
    if (r.facing_err_deg > 1.0) fail_msg("facing off by %.3f deg", r.facing_err_deg);
    if (r.hips_end_cm > 1.0) fail_msg("hips' floor point ends %.3f cm from start + (dx, dz)", r.hips_end_cm);
    if (r.hips_drift_cm > 3.0) fail_msg("hips drift %.3f cm off their floor path", r.hips_drift_cm);
    /* the hips lower only as the feet's spread needs: a few mm on a turn, about
     * 1.5 cm per 10 cm of step (3.2 cm for 22.5 cm on this stance) */
    double drop_max = 0.5 + 0.15 * hypot(forward_cm, left_cm) / r.nsteps;
    if (r.hips_drop_cm > drop_max) fail_msg("hips lower by %.2f cm, more than %.2f", r.hips_drop_cm, drop_max);
    if (r.slide_cm > 0.3) fail_msg("planted foot slides %.4f cm", r.slide_cm);
    if (r.slide_deg > 0.5) fail_msg("planted foot turns %.4f deg", r.slide_deg);
    if (r.lift_min < 0.5 * o.lift_cm || r.lift_max > 1.5 * o.lift_cm)
        fail_msg("swing lift %.2f..%.2f cm, wanted within [%.1f, %.1f]", r.lift_min, r.lift_max, 0.5 * o.lift_cm,
                 1.5 * o.lift_cm);
    if (r.yaw_accel_ratio > 7) fail_msg("hips' yaw or shift speed jumps by %.2f delta / T^2", r.yaw_accel_ratio);
    if (r.end_speed_ratio > 0.1) fail_msg("motion does not start or end at rest: %.3f of the mean speed", r.end_speed_ratio);
    if (angle_deg != 0 && !(r.lead_deg > 1 && r.lead_deg < 15))
        fail_msg("shoulders lead the hips by %.2f deg, wanted a little", r.lead_deg);
    if (angle_deg == 0 && fabs(r.lead_deg) > 0.01) fail_msg("shoulders twist by %.2f deg without a turn", r.lead_deg);
    if (r.boundary_speed_ratio < 0.5) fail_msg("body stops between steps (%.3f of the mean speed)", r.boundary_speed_ratio);
    double walk[2];
    walk_accel(walk);
    for (int i = 0; i < 2; i++)
        if (r.accel_cm[i] > walk[i])
            fail_msg("%s accelerate %.3f cm/frame^2, more than in a captured walk (%.3f)", i ? "upper body joints" : "legs",
                     r.accel_cm[i], walk[i]);
    if (r.final_err_cm > 0.5) fail_msg("last frame %.4f cm from the start pose turned and shifted", r.final_err_cm);
    if (r.first_side != lead_side) fail_msg("the %s foot steps first", r.first_side ? "right" : "left");
    free(trans);
    free(rot);
    test_rig_unload(&fx);
}

static void test_turn_left_90(void **state) { (void)state; check_move(90, 0, 0, 0, 0); }
static void test_turn_right_90(void **state) { (void)state; check_move(-90, 0, 0, 0, 1); }
static void test_turn_left_30(void **state) { (void)state; check_move(30, 0, 0, 0, 0); }
static void test_turn_around_180(void **state) { (void)state; check_move(180, 0, 0, 0, 0); }
static void test_turn_from_moved_start(void **state) { (void)state; check_move(-135, 0, 0, 1, 1); }
/* straight forward without a turn: the left foot by convention */
static void test_move_forward_20(void **state) { (void)state; check_move(0, 20, 0, 0, 0); }
static void test_move_left_30(void **state) { (void)state; check_move(0, 0, 30, 0, 0); }
/* straight back: the foot on the side of the turn */
static void test_move_back_15_turn_right_45(void **state) { (void)state; check_move(-45, -15, 0, 1, 1); }
static void test_move_diagonal_40(void **state) { (void)state; check_move(0, 40 * sqrt(0.5), -40 * sqrt(0.5), 1, 1); }
/* the ends of the range: 45 cm in 2 steps of 22.5, and a 5 cm nudge */
static void test_move_forward_45(void **state) { (void)state; check_move(0, 45, 0, 0, 0); }
static void test_move_right_45_turn_left_90(void **state) { (void)state; check_move(90, 0, -45, 1, 1); }
static void test_move_back_5(void **state) { (void)state; check_move(0, -5, 0, 0, 0); }

static void test_frame_counts(void **state)
{
    (void)state;
    turn_options o;
    turn_options_default(&o);
    assert_int_equal(turn_nframes(90 * GEOM_DEG, 30, &o), 31);  /* 2 steps of 0.5 s */
    assert_int_equal(turn_nframes(-90 * GEOM_DEG, 30, NULL), 31);
    assert_int_equal(turn_nframes(91 * GEOM_DEG, 30, &o), 46); /* 3 steps */
    assert_int_equal(turn_nframes(30 * GEOM_DEG, 30, &o), 16);
    assert_int_equal(turn_nframes(180 * GEOM_DEG, 60, &o), 121);
    assert_int_equal(turn_nframes(0, 30, &o), 2);
    /* moves: steps of at most 25 cm, at least 1 s per 25 cm */
    assert_int_equal(turn_move_nframes(0, 0, 20, 30, &o), 25);            /* 1 step of 0.8 s */
    assert_int_equal(turn_move_nframes(0, 30, 0, 30, NULL), 37);          /* 2 of 15 cm, 0.6 s */
    assert_int_equal(turn_move_nframes(0, -10, 0, 30, &o), 16);           /* 1 of step_s */
    assert_int_equal(turn_move_nframes(-45 * GEOM_DEG, 0, -15, 30, &o), 19);
    assert_int_equal(turn_move_nframes(180 * GEOM_DEG, 0, 10, 30, &o), 61); /* the turn's 4 steps */
    assert_int_equal(turn_move_nframes(0, 30, 40, 30, &o), 61);           /* 50 cm: 2 of 1 s */
    assert_int_equal(turn_move_nframes(90 * GEOM_DEG, 0, 0, 30, &o), turn_nframes(90 * GEOM_DEG, 30, &o));
    assert_int_equal(turn_move_nframes(0, 0, 0, 30, &o), 2);
    o.max_step_cm = 10;
    assert_int_equal(turn_move_nframes(0, 0, 20, 30, &o), 31);            /* 2 of 10 cm, step_s */
    o.step_s = 0.01;
    assert_int_equal(turn_nframes(10 * GEOM_DEG, 30, &o), 2);
}

static void test_bad_inputs(void **state)
{
    (void)state;
    fixture fx;
    test_rig_load(&fx, STAND);
    turn_options o;
    turn_options_default(&o);
    assert_int_equal(turn_nframes(NAN, 30, &o), -1);
    assert_int_equal(turn_nframes(INFINITY, 30, &o), -1);
    assert_int_equal(turn_nframes(1, 0, &o), -1);
    assert_int_equal(turn_nframes(1, -30, &o), -1);
    assert_int_equal(turn_nframes(1e9, 30, &o), -1); /* a million frames and more */
    turn_options bad = o;
    bad.max_step_deg = 0;
    assert_int_equal(turn_nframes(1, 30, &bad), -1);
    bad = o;
    bad.step_s = NAN;
    assert_int_equal(turn_nframes(1, 30, &bad), -1);
    bad = o;
    bad.lift_cm = -1;
    assert_int_equal(turn_nframes(1, 30, &bad), -1);
    assert_int_equal(turn_move_nframes(0, NAN, 0, 30, &o), -1);
    assert_int_equal(turn_move_nframes(0, 0, -INFINITY, 30, &o), -1);
    assert_int_equal(turn_move_nframes(0, 1e9, 0, 30, &o), -1); /* a million frames and more */
    turn_options bad_step = o;
    bad_step.max_step_cm = 0;
    assert_int_equal(turn_move_nframes(0, 10, 0, 30, &bad_step), -1);
    bad_step.max_step_cm = 60;
    assert_int_equal(turn_move_nframes(0, 10, 0, 30, &bad_step), -1);
    bad_step.max_step_cm = NAN;
    assert_int_equal(turn_nframes(1, 30, &bad_step), -1);

    int nj = fx.s.njoints, n = turn_nframes(GEOM_PI / 2, 30, &o);
    const vec3 *trans = motion_trans(&fx.m, 0);
    const quat *rot = motion_rot(&fx.m, 0);
    motion out;
    assert_int_equal(motion_init(&out, n, nj, 30), 0);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(turn_compose(&fx.rig, trans, rot, NAN, 30, &o, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose(&fx.rig, trans, rot, GEOM_PI / 2, 0, &o, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose(&fx.rig, trans, rot, GEOM_PI / 2, 30, &bad, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose(NULL, trans, rot, GEOM_PI / 2, 30, &o, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose_move(&fx.rig, trans, rot, GEOM_PI / 2, NAN, 0, 30, &o, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose_move(&fx.rig, trans, rot, GEOM_PI / 2, 0, INFINITY, 30, &o, &out, NULL, NULL, &d), -1);
    assert_int_equal(turn_compose_move(&fx.rig, trans, rot, GEOM_PI / 2, 0, 0, 30, &bad_step, &out, NULL, NULL, &d), -1);
    /* a move needs its own frame count: 90 degrees and 40 cm take 2 steps of 0.8 s, not 2 of 0.5 */
    diag_sink move_frames;
    diag_sink_init(&move_frames);
    assert_int_equal(turn_compose_move(&fx.rig, trans, rot, GEOM_PI / 2, 40, 0, 30, &o, &out, NULL, NULL, &move_frames), -1);
    char move_buf[256];
    assert_non_null(diag_first_error(&move_frames, move_buf, sizeof move_buf));
    assert_non_null(strstr(move_buf, "frames"));
    diag_sink_free(&move_frames);
    /* the output must have exactly the turn's frames */
    diag_sink frames;
    diag_sink_init(&frames);
    assert_int_equal(turn_compose(&fx.rig, trans, rot, GEOM_PI, 30, &o, &out, NULL, NULL, &frames), -1);
    char buf[256];
    assert_non_null(diag_first_error(&frames, buf, sizeof buf));
    assert_non_null(strstr(buf, "frames"));
    diag_sink_free(&frames);
    /* a non-finite start pose */
    quat *broken = malloc(sizeof(quat) * nj);
    memcpy(broken, rot, sizeof(quat) * nj);
    broken[nj - 1].x = NAN;
    assert_int_equal(turn_compose(&fx.rig, trans, broken, GEOM_PI / 2, 30, &o, &out, NULL, NULL, &d), -1);
    free(broken);
    /* and the right one works, with NULL contacts and default options, also as a move by 0 */
    assert_int_equal(turn_compose(&fx.rig, trans, rot, GEOM_PI / 2, 30, NULL, &out, NULL, NULL, &d), 0);
    assert_int_equal(turn_compose_move(&fx.rig, trans, rot, GEOM_PI / 2, 0, 0, 30, NULL, &out, NULL, NULL, &d), 0);
    diag_sink_free(&d);
    motion_free(&out);
    test_rig_unload(&fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_turn_left_90),  cmocka_unit_test(test_turn_right_90),
        cmocka_unit_test(test_turn_left_30),  cmocka_unit_test(test_turn_around_180),
        cmocka_unit_test(test_turn_from_moved_start), cmocka_unit_test(test_move_forward_20),
        cmocka_unit_test(test_move_left_30), cmocka_unit_test(test_move_back_15_turn_right_45),
        cmocka_unit_test(test_move_diagonal_40), cmocka_unit_test(test_move_forward_45),
        cmocka_unit_test(test_move_right_45_turn_left_90), cmocka_unit_test(test_move_back_5),
        cmocka_unit_test(test_frame_counts),
        cmocka_unit_test(test_bad_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
