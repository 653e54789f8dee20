/* turn.c — procedural turn and short move on the spot: stepping feet by IK,
 * the body turning about the hips' vertical axis while it shifts (see turn.h
 * for the timing). */
#include "runtime/synth/turn.h"

#include <math.h>
#include <string.h>

#define TURN_SWING_FRACTION 0.45 /* of a step, per foot */
#define TURN_LEAD_S 0.1          /* the shoulders finish turning this much before the hips */
#define TURN_MAX_FRAMES 1000000
#define TURN_SIDE_MIN_CM 2       /* a move this far sideways leads with the foot on that side */
#define TURN_SHIFT_CM_PER_S 25   /* a step shifting the body faster lasts longer than step_s */
#define TURN_STRETCH_CM 0.1      /* a leg may reach this much past its start length before the hips lower */
#define TURN_DROP_EASE 0.3       /* the hips' drop eases in and out over this much of a step */

void turn_options_default(turn_options *o)
{
    o->max_step_deg = 45;
    o->step_s = 0.5;
    o->lift_cm = 5;
    o->max_step_cm = 25;
}

/* Frames of the motion and its step count, or -1 with *why set. */
static int turn_plan(double angle, double dx, double dz, double fps, const turn_options *o, int *nsteps,
                     const char **why)
{
    if (!isfinite(angle)) {
        *why = "turn angle is not finite";
        return -1;
    }
    if (!isfinite(dx) || !isfinite(dz)) {
        *why = "move distance is not finite";
        return -1;
    }
    if (!isfinite(fps) || fps <= 0) {
        *why = "fps must be positive";
        return -1;
    }
    if (!(isfinite(o->max_step_deg) && o->max_step_deg > 0 && o->max_step_deg <= 90 && isfinite(o->step_s) &&
          o->step_s > 0 && isfinite(o->lift_cm) && o->lift_cm >= 0 && o->lift_cm <= 30 &&
          isfinite(o->max_step_cm) && o->max_step_cm > 0 && o->max_step_cm <= 50)) {
        *why = "invalid options (max_step_deg in (0, 90], step_s > 0, lift_cm in [0, 30], max_step_cm in (0, 50])";
        return -1;
    }
    /* the small tolerance keeps 90 / 45 at 2 steps whatever the rounding of the degrees */
    double distance = hypot(dx, dz);
    double steps = fmax(ceil(fabs(angle) / (o->max_step_deg * GEOM_DEG) - 1e-9),
                        ceil(distance / o->max_step_cm - 1e-9));
    if (steps < 1 && (angle != 0 || distance != 0)) steps = 1;
    /* a brisker shift would swing the feet harder than a captured walk does */
    double step_s = steps > 0 ? fmax(o->step_s, distance / steps / TURN_SHIFT_CM_PER_S) : o->step_s;
    double frames = steps * step_s * fps;
    if (frames > TURN_MAX_FRAMES) {
        *why = "turn or move too long (more than a million frames)";
        return -1;
    }
    *nsteps = (int)steps;
    int n = (int)lround(frames) + 1;
    return n < 2 ? 2 : n;
}

static const turn_options *turn_options_or_default(const turn_options *o, turn_options *defaults)
{
    if (o) return o;
    turn_options_default(defaults);
    return defaults;
}

int turn_move_nframes(double angle_rad, double dx, double dz, double fps, const turn_options *o)
{
    turn_options defaults;
    int nsteps;
    const char *why;
    return turn_plan(angle_rad, dx, dz, fps, turn_options_or_default(o, &defaults), &nsteps, &why);
}

int turn_nframes(double angle_rad, double fps, const turn_options *o)
{
    return turn_move_nframes(angle_rad, 0, 0, fps, o);
}

/* Body yaw in units of one step's angle at time u (in steps, 0..nsteps): on
 * each step the quintic Hermite from k to k+1 with zero acceleration at both
 * ends and speed 1 except 0 at the start and end of the whole turn. */
static double turn_body_yaw(double u, int nsteps)
{
    if (nsteps == 0 || u <= 0) return 0;
    if (u >= nsteps) return nsteps;
    int k = (int)floor(u);
    double t = u - k, t3 = t * t * t, t4 = t3 * t, t5 = t4 * t;
    double v0 = k > 0 ? 1 : 0, v1 = k < nsteps - 1 ? 1 : 0;
    double to_end = 10 * t3 - 15 * t4 + 6 * t5;        /* position basis of the end value */
    double start_speed = t - 6 * t3 + 8 * t4 - 3 * t5; /* velocity bases */
    double end_speed = -4 * t3 + 7 * t4 - 3 * t5;
    return k + to_end + v0 * start_speed + v1 * end_speed;
}

/* 64 s^3 (1-s)^3: 0 to 1 (at s = 1/2) and back over [0, 1], with zero
 * velocity and acceleration at both ends. */
static double turn_bump(double s)
{
    double rest = 1 - s;
    return 64 * s * s * s * rest * rest * rest;
}

typedef struct {
    double yaw;  /* placement turned and shifted so far, in steps */
    double lift; /* height above the placement, fraction of lift_cm */
    int planted;
} turn_foot_phase;

/* Where a foot is at time u (in steps): the leading foot swings around a
 * quarter of each step, the following one around three quarters. */
static turn_foot_phase turn_foot_at(double u, int nsteps, int leading)
{
    turn_foot_phase f = {0, 0, 1};
    if (nsteps == 0 || u <= 0) return f;
    if (u >= nsteps) {
        f.yaw = nsteps;
        return f;
    }
    int k = (int)floor(u);
    double centre = leading ? 0.25 : 0.75;
    double s = (u - k - (centre - 0.5 * TURN_SWING_FRACTION)) / TURN_SWING_FRACTION;
    if (s <= 0) {
        f.yaw = k;
    } else if (s >= 1) {
        f.yaw = k + 1;
    } else {
        f.yaw = k + ik_blend_weight(s);
        f.lift = turn_bump(s);
        f.planted = 0;
    }
    return f;
}

/* The floor motion after p steps: a turn by p * step_yaw about the vertical
 * through pivot, then a shift by p * step_shift (horizontal).  Step k + 1's
 * is step k's followed by one step's turn about the hips' axis where step k
 * left it, and one step's shift. */
typedef struct {
    vec3 pivot, step_shift;
    double step_yaw;
} turn_path;

static quat turn_path_rotation(const turn_path *tp, double p)
{
    return quat_from_axis_angle(vec3_make(0, 1, 0), tp->step_yaw * p);
}

static vec3 turn_path_point(const turn_path *tp, double p, vec3 x)
{
    vec3 turned = quat_rotate(turn_path_rotation(tp, p), vec3_sub(x, tp->pivot));
    return vec3_add(vec3_add(tp->pivot, vec3_scale(tp->step_shift, p)), turned);
}

/* The foot that steps first: the one on the side of the move (in the start
 * pose's frame) when it goes sideways by TURN_SIDE_MIN_CM or more, else the
 * one on the side of the turn, else (straight forward or back, or nothing)
 * the left, as for a turn by 0.  Leading with the other foot would cross the
 * legs on a sideways move; on a turn it would close the feet first. */
static int turn_leading_side(double angle, double dx, double dz, vec3 left_hip, vec3 right_hip)
{
    vec3 left = vec3_sub(left_hip, right_hip);
    double across = hypot(left.x, left.z);
    double sideways = across > 0 ? (dx * left.x + dz * left.z) / across : 0;
    if (fabs(sideways) >= TURN_SIDE_MIN_CM) return sideways > 0 ? IK_SIDE_LEFT : IK_SIDE_RIGHT;
    return angle >= 0 ? IK_SIDE_LEFT : IK_SIDE_RIGHT;
}

/* What a composition's frames are made of, fixed before the first. */
typedef struct {
    turn_path path;
    int nsteps, nframes, leading_side;
    int hip_joints[2], feet[2];
    const vec3 *g0; /* the start pose's global positions and rotations */
    const quat *r0;
    double leg_length[2]; /* hip to ankle in the start pose */
    double lift_cm;
} turn_stepping;

/* The feet's IK targets and plants at time u (in steps), and *need: how much
 * the hips must lower so that no leg reaches more than TURN_STRETCH_CM past
 * its start length (the body at its progress at u, not yet lowered). */
static int turn_feet_at(const turn_stepping *ts, double u, ik_target targets[2], int planted[2], double *need,
                        diag_sink *d)
{
    double progress = turn_body_yaw(u, ts->nsteps);
    *need = 0;
    for (int side = 0; side < 2; side++) {
        turn_foot_phase ph = turn_foot_at(u, ts->nsteps, side == ts->leading_side);
        int foot = ts->feet[side];
        vec3 position = turn_path_point(&ts->path, ph.yaw, ts->g0[foot]);
        position.y += ts->lift_cm * ph.lift;
        targets[side] = (ik_target){.joint = foot,
                                    .has_position = 1,
                                    .position = position,
                                    .has_orientation = 1,
                                    .orientation = quat_mul(turn_path_rotation(&ts->path, ph.yaw), ts->r0[foot])};
        planted[side] = ph.planted;
        vec3 hip = turn_path_point(&ts->path, progress, ts->g0[ts->hip_joints[side]]);
        double across = hypot(position.x - hip.x, position.z - hip.z), length = ts->leg_length[side];
        if (across >= length) return diag_error(d, NULL, 0, 0, "turn: a step is too long for the legs");
        *need = fmax(*need, hip.y - position.y - sqrt(length * length - across * across) - TURN_STRETCH_CM);
    }
    return 0;
}

/* Shape of the hips' drop over a step, t in [0, 1]: a smootherstep up over
 * TURN_DROP_EASE, flat, and down again, so the height is C2 and at rest at
 * the step boundaries, where the feet are together and need nothing. */
static double turn_drop_shape(double t)
{
    return ik_blend_weight(fmin(t, 1 - t) / TURN_DROP_EASE);
}

/* The hips' drop over step k is peak * turn_drop_shape(u - k): the least
 * peak that covers every frame's need in the step (the spread feet need most
 * around double support). */
static int turn_step_drop(const turn_stepping *ts, int k, double *peak, diag_sink *d)
{
    *peak = 0;
    double frames_per_step = (ts->nframes - 1.0) / ts->nsteps;
    int first = (int)ceil(k * frames_per_step), last = (int)floor((k + 1) * frames_per_step);
    for (int f = first; f <= last; f++) {
        double u = ts->nsteps * (double)f / (ts->nframes - 1), t = u - k, need;
        ik_target targets[2];
        int planted[2];
        if (t <= 0 || t >= 1) continue;
        if (turn_feet_at(ts, u, targets, planted, &need, d) != 0) return -1;
        if (need > 0) *peak = fmax(*peak, need / turn_drop_shape(t));
    }
    return 0;
}

int turn_compose_move(const ik_rig *rig, const vec3 *trans0, const quat *rot0, double angle_rad, double dx, double dz,
                      double fps, const turn_options *o, motion *out, unsigned char *contact_left,
                      unsigned char *contact_right, diag_sink *d)
{
    turn_options defaults;
    o = turn_options_or_default(o, &defaults);
    if (!rig || !rig->skel || !trans0 || !rot0 || !out)
        return diag_error(d, NULL, 0, 0, "turn: missing rig, start pose or output motion");
    const skeleton *s = rig->skel;
    int nj = s->njoints, nsteps;
    const char *why = "";
    int nframes = turn_plan(angle_rad, dx, dz, fps, o, &nsteps, &why);
    if (nframes < 0) return diag_error(d, NULL, 0, 0, "turn: %s", why);
    if (nj < 1 || nj > SKEL_MAX_JOINTS) return diag_error(d, NULL, 0, 0, "turn: skeleton has %d joints", nj);
    if (out->njoints != nj || out->nframes != nframes || !out->trans || !out->rot)
        return diag_error(d, NULL, 0, 0, "turn: output motion has %d frames of %d joints, the turn needs %d of %d",
                          out->nframes, out->njoints, nframes, nj);
    for (int j = 0; j < nj; j++) {
        quat q = rot0[j];
        if (!vec3_isfinite(trans0[j]) || !(isfinite(q.w) && isfinite(q.x) && isfinite(q.y) && isfinite(q.z)))
            return diag_error(d, NULL, 0, 0, "turn: start pose of joint '%s' is not finite", s->joints[j].name);
    }
    int hips = skel_find(s, "Hips");
    if (hips < 0) return diag_error(d, NULL, 0, 0, "turn: skeleton has no joint 'Hips'");
    static const char *const leg_names[2][3] = {{"UpperLeg_L", "LowerLeg_L", "Foot_L"},
                                                {"UpperLeg_R", "LowerLeg_R", "Foot_R"}};
    ik_chain legs[2];
    turn_stepping ts = {.nsteps = nsteps, .nframes = nframes, .lift_cm = o->lift_cm};
    for (int side = 0; side < 2; side++) {
        if (ik_chain_named(rig, leg_names[side], 3, &legs[side], d) != 0) return -1;
        ts.hip_joints[side] = skel_find(s, leg_names[side][0]);
        ts.feet[side] = skel_find(s, leg_names[side][2]);
    }
    /* the upper body's lead is shared by the spine joints the skeleton has */
    int spine[2] = {skel_find(s, "Spine"), skel_find(s, "Chest")}, nspine = (spine[0] >= 0) + (spine[1] >= 0);

    vec3 g0[SKEL_MAX_JOINTS];
    quat r0[SKEL_MAX_JOINTS], grot[SKEL_MAX_JOINTS];
    fk_pose(s, trans0, rot0, g0, r0);
    ts.g0 = g0;
    ts.r0 = r0;
    for (int side = 0; side < 2; side++) ts.leg_length[side] = vec3_dist(g0[ts.hip_joints[side]], g0[ts.feet[side]]);
    ts.leading_side =
        turn_leading_side(angle_rad, dx, dz, g0[ts.hip_joints[IK_SIDE_LEFT]], g0[ts.hip_joints[IK_SIDE_RIGHT]]);
    /* rotations about Y through the pivot: its height is moot */
    ts.path = (turn_path){.pivot = g0[hips],
                          .step_shift = nsteps ? vec3_make(dx / nsteps, 0, dz / nsteps) : vec3_zero(),
                          .step_yaw = nsteps ? angle_rad / nsteps : 0};
    /* the upper body runs the hips' yaw profile compressed so that it ends
     * TURN_LEAD_S earlier (unless that is most of the turn) */
    double lead_u = TURN_LEAD_S * nsteps * fps / (nframes - 1), upper_speed = 1;
    if (nsteps > 0 && lead_u < 0.5 * nsteps) upper_speed = nsteps / (nsteps - lead_u);
    const vec3 up = vec3_make(0, 1, 0);
    unsigned char *contact[2] = {contact_left, contact_right};
    ik_options ik_opt;
    ik_options_default(&ik_opt);

    int drop_step = -1;
    double drop_peak = 0;
    for (int f = 0; f < nframes; f++) {
        vec3 *trans = motion_trans(out, f);
        quat *rot = motion_rot(out, f);
        memcpy(trans, trans0, sizeof(vec3) * nj);
        memcpy(rot, rot0, sizeof(quat) * nj);
        double u = nsteps * (double)f / (nframes - 1), progress = turn_body_yaw(u, nsteps);
        trans[0] = turn_path_point(&ts.path, progress, trans0[0]);
        rot[0] = quat_normalize(quat_mul(turn_path_rotation(&ts.path, progress), rot0[0]));
        if (nsteps > 0) {
            int k = u < nsteps ? (int)floor(u) : nsteps - 1;
            if (k != drop_step && turn_step_drop(&ts, k, &drop_peak, d) != 0) return -1;
            drop_step = k;
            trans[0].y -= drop_peak * turn_drop_shape(u - k);
        }
        if (nspine > 0 && ts.path.step_yaw != 0) {
            double lead = ts.path.step_yaw * (turn_body_yaw(u * upper_speed, nsteps) - progress) / nspine;
            fk_pose(s, trans, rot, NULL, grot);
            for (int i = 0; i < 2; i++) {
                int j = spine[i], p = j >= 0 ? s->joints[j].parent : -1;
                if (p < 0) continue;
                /* a yaw about the global vertical, expressed in the parent's frame
                 * (its unedited global rotation, so the shares add up) */
                quat twist = quat_mul(quat_conj(grot[p]), quat_mul(quat_from_axis_angle(up, lead), grot[p]));
                rot[j] = quat_normalize(quat_mul(twist, rot[j]));
            }
        }
        ik_target targets[2];
        int planted[2];
        double need;
        if (turn_feet_at(&ts, u, targets, planted, &need, d) != 0) return -1;
        for (int side = 0; side < 2; side++) {
            if (ik_solve_pose(rig, &legs[side], &targets[side], 1, &ik_opt, trans, rot, NULL, d) != 0) return -1;
            if (contact[side]) contact[side][f] = (unsigned char)planted[side];
        }
        if (f > 0) {
            const quat *prev = motion_rot(out, f - 1);
            for (int j = 0; j < nj; j++) rot[j] = quat_hemisphere(rot[j], prev[j]);
        }
    }
    out->fps = fps;
    return 0;
}

int turn_compose(const ik_rig *rig, const vec3 *trans0, const quat *rot0, double angle_rad, double fps,
                 const turn_options *o, motion *out, unsigned char *contact_left, unsigned char *contact_right,
                 diag_sink *d)
{
    return turn_compose_move(rig, trans0, rot0, angle_rad, 0, 0, fps, o, out, contact_left, contact_right, d);
}
