/* ik.c — joint-limited IK through the Ceres shim, and clip editing. */
#include "runtime/synth/ik.h"

#include <stdlib.h>
#include <string.h>

#include "runtime/core/body.h"

/* Ranges in degrees from the relaxed standing pose (arms hanging, looking
 * ahead), after the usual clinical ranges of motion, narrowed where a joint of
 * the Bandai-Namco skeleton shares the movement with a neighbour: the collar
 * bone (Shoulder) takes little of an arm raise, the forearm twist lives in
 * LowerArm so the wrist (Hand) twists little, and spine joints are stiff
 * helpers (the lumbar Spine bends 50 degrees, the Chest 30 more: a bend to the
 * floor in HDM05 reaches 90 over both).  The hip extends 30 degrees: captured
 * Bandai-Namco walks reach 26.  Hinges (elbow, knee) get +-12 degrees of sideways play: the
 * captured Bandai-Namco walks reach 8.6 degrees against the hinge axis that a
 * standing reference pose defines.  Stiffness is the regulariser weight in cm per radian: how many
 * centimetres of target error one radian of that joint's change is worth.  The arm's is 2: at 0.5
 * an arm following a target along its approach could swap a straight elbow for a bent one between
 * two frames (21 frames turning a joint more than 30 degrees over the example and benchmark plans,
 * 8 at 2, the hands' median error 0.006 cm then 0.05). */
static const ik_limit limit_table[] = {
    /* name          twist        flex          side         stiff hinge */
    {"Hips",        -30,  30,   -30,  30,    -20,  20,    8.0, 0},
    {"Spine",       -20,  20,   -15,  50,    -20,  20,    6.0, 0},
    {"Chest",       -20,  20,   -15,  30,    -15,  15,    6.0, 0},
    {"Neck",        -45,  45,   -40,  40,    -30,  30,    2.0, 0},
    {"Head",        -35,  35,   -35,  35,    -20,  20,    1.0, 0},
    {"Shoulder_L",  -10,  10,   -15,  20,    -10,  25,    4.0, 0},
    {"Shoulder_R",  -10,  10,   -15,  20,    -10,  25,    4.0, 0},
    {"UpperArm_L",  -80,  80,   -50, 170,    -30, 150,    2.0, 0},
    {"UpperArm_R",  -80,  80,   -50, 170,    -30, 150,    2.0, 0},
    {"LowerArm_L",  -80,  80,     0, 150,    -12,  12,    2.0, 1},
    {"LowerArm_R",  -80,  80,     0, 150,    -12,  12,    2.0, 1},
    {"Hand_L",      -20,  20,   -70,  70,    -25,  30,    1.0, 0},
    {"Hand_R",      -20,  20,   -70,  70,    -25,  30,    1.0, 0},
    {"UpperLeg_L",  -40,  40,   -30, 120,    -20,  45,    1.0, 0},
    {"UpperLeg_R",  -40,  40,   -30, 120,    -20,  45,    1.0, 0},
    {"LowerLeg_L",  -20,  20,  -150,   0,    -12,  12,    1.0, 1},
    {"LowerLeg_R",  -20,  20,  -150,   0,    -12,  12,    1.0, 1},
    {"Foot_L",      -20,  20,   -45,  30,    -25,  25,    1.0, 0},
    {"Foot_R",      -20,  20,   -45,  30,    -25,  25,    1.0, 0},
    {"Toes_L",      -10,  10,   -30,  60,    -10,  10,    1.0, 0},
    {"Toes_R",      -10,  10,   -30,  60,    -10,  10,    1.0, 0},
};
static const ik_limit limit_default = {"*", -30, 30, -45, 45, -45, 45, 2.0, 0};

const ik_limit *ik_limit_for(const char *joint_name)
{
    for (size_t i = 0; i < sizeof limit_table / sizeof limit_table[0]; i++)
        if (strcmp(limit_table[i].name, joint_name) == 0) return &limit_table[i];
    return &limit_default;
}

/* ------------------------------------------------------------------ rig */

/* Joints swinging further than this from the reference are parameterised by one rotation vector. */
#define IK_SWING_TWIST_MAX_DEG 150.0

static const vec3 up_axis = {0, 1, 0};

/* The direction of the bone joint j moves, in world space of the pose. */
static vec3 bone_direction(const skeleton *s, int j, const vec3 *gpos, const quat *grot)
{
    for (int c = j + 1; c < s->njoints; c++)
        if (s->joints[c].parent == j && vec3_len(s->joints[c].offset) > 1e-6)
            return vec3_norm(vec3_sub(gpos[c], gpos[j]));
    if (s->joints[j].has_end_site && vec3_len(s->joints[j].end_site) > 1e-6)
        return vec3_norm(quat_rotate(grot[j], s->joints[j].end_site));
    int p = s->joints[j].parent;
    if (p >= 0 && vec3_dist(gpos[j], gpos[p]) > 1e-6) return vec3_norm(vec3_sub(gpos[j], gpos[p]));
    return up_axis;
}

static int find_pair(const skeleton *s, const char *l, const char *r, int *li, int *ri)
{
    *li = skel_find(s, l);
    *ri = skel_find(s, r);
    return *li >= 0 && *ri >= 0;
}

int ik_rig_init(ik_rig *rig, const skeleton *s, const vec3 *ref_trans, const quat *ref_rot, diag_sink *d)
{
    memset(rig, 0, sizeof *rig);
    if (s->njoints < 1 || s->njoints > SKEL_MAX_JOINTS) return diag_error(d, NULL, 0, 0, "ik: bad skeleton");
    vec3 gpos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    fk_pose(s, ref_trans, ref_rot, gpos, grot);
    int li, ri;
    if (!find_pair(s, "UpperLeg_L", "UpperLeg_R", &li, &ri) && !find_pair(s, "UpperArm_L", "UpperArm_R", &li, &ri))
        return diag_error(d, NULL, 0, 0, "ik: skeleton has no UpperLeg_L/_R or UpperArm_L/_R to find its left");
    vec3 left = vec3_sub(gpos[li], gpos[ri]);
    left.y = 0;
    if (vec3_len(left) < 1e-6) return diag_error(d, NULL, 0, 0, "ik: reference pose has no horizontal left-right axis");
    left = vec3_norm(left);
    vec3 forward = vec3_cross(left, up_axis);
    vec3 centre = vec3_scale(vec3_add(gpos[li], gpos[ri]), 0.5);

    rig->joints = calloc((size_t)s->njoints, sizeof *rig->joints);
    if (!rig->joints) return diag_error(d, NULL, 0, 0, "ik: out of memory");
    rig->skel = s;
    rig->forward = forward;
    rig->left = left;
    for (int j = 0; j < s->njoints; j++) {
        ik_joint *jt = &rig->joints[j];
        jt->ref = quat_normalize(ref_rot[j]);
        vec3 a = bone_direction(s, j, gpos, grot);
        /* Joints right of the midline mirror twist and side swing. */
        double side = vec3_dot(vec3_sub(gpos[j], centre), left) < -1.0 ? -1.0 : 1.0;
        const ik_limit *lim = ik_limit_for(s->joints[j].name);
        int p = s->joints[j].parent;
        double bend = 0; /* hinges: the reference bend, signed as the table's flex */
        vec3 b1;
        if (lim->hinge && p >= 0 && vec3_dist(gpos[j], gpos[p]) > 1e-6) {
            /* The flex axis is the hinge: from the bend plane when the
             * reference limb is bent, else the one swinging the straight limb
             * the way it bends (elbows forward, knees back, as the table's
             * flex range says). */
            double bend_dir = lim->flex_hi > 0 ? 1.0 : -1.0;
            vec3 parent_dir = vec3_norm(vec3_sub(gpos[j], gpos[p]));
            vec3 hinge = vec3_cross(parent_dir, a); /* positive rotation bends further */
            double angle = atan2(vec3_len(hinge), vec3_dot(parent_dir, a));
            if (angle < 10 * GEOM_DEG) {
                hinge = vec3_cross(a, vec3_scale(forward, bend_dir));
                if (vec3_len(hinge) < 0.2) hinge = vec3_cross(a, vec3_scale(up_axis, bend_dir));
            }
            b1 = vec3_scale(vec3_norm(hinge), bend_dir);
            bend = bend_dir * angle;
        } else {
            b1 = vec3_cross(a, forward);
            if (vec3_len(b1) < 0.2) b1 = vec3_cross(a, up_axis); /* bone along forward: flex lifts it */
            b1 = vec3_norm(b1);
        }
        vec3 b2 = vec3_cross(a, b1);
        vec3 swing = vec3_cross(b2, a); /* where positive side swing moves the bone */
        double outward = vec3_dot(swing, vec3_scale(left, side));
        if (fabs(outward) >= 0.3 ? outward < 0 : vec3_dot(swing, up_axis) < 0) b2 = vec3_scale(b2, -1);
        vec3 world[3] = {vec3_scale(a, side), b1, b2};
        quat to_local = quat_conj(grot[j]);
        for (int k = 0; k < 3; k++) jt->axis[k] = vec3_norm(quat_rotate(to_local, world[k]));

        jt->lo[0] = lim->twist_lo * GEOM_DEG;
        jt->hi[0] = lim->twist_hi * GEOM_DEG;
        jt->lo[1] = lim->flex_lo * GEOM_DEG - bend;
        jt->hi[1] = lim->flex_hi * GEOM_DEG - bend;
        jt->lo[2] = lim->side_lo * GEOM_DEG;
        jt->hi[2] = lim->side_hi * GEOM_DEG;
        jt->stiffness = lim->stiffness;
        jt->swing_twist = fmax(fmax(-lim->flex_lo, lim->flex_hi), fmax(-lim->side_lo, lim->side_hi)) <= IK_SWING_TWIST_MAX_DEG;
        jt->limited = strcmp(lim->name, "*") != 0;
        jt->spill_to = -1;
        /* no coordinate exceeds the rotation's angle from the reference (a
         * twist or swing is at most the whole turn, a rotation vector's
         * component at most its length) */
        double inner = GEOM_PI;
        for (int k = 0; k < 3; k++) inner = fmin(inner, fmax(0, fmin(-jt->lo[k], jt->hi[k])));
        jt->inside_cos = cos(0.5 * inner);
    }
    body_roles roles;
    body_find_roles(s, &roles);
    for (int j = roles.hips; j >= 0; j = s->joints[j].parent) rig->joints[j].limited = 0;
    static const char *const trunk[] = {"Spine", "Chest", "Neck", "Head"};
    for (size_t i = 0; i + 1 < sizeof trunk / sizeof trunk[0]; i++) {
        int j = skel_find(s, trunk[i]), up = skel_find(s, trunk[i + 1]);
        if (j >= 0 && up >= 0 && s->joints[up].parent == j) rig->joints[j].spill_to = up;
    }
    return 0;
}

void ik_clamp_pose(const ik_rig *rig, quat *rot)
{
    for (int j = 0; j < rig->skel->njoints; j++) {
        const ik_joint *jt = &rig->joints[j];
        if (!jt->limited || fabs(quat_dot(jt->ref, quat_normalize(rot[j]))) >= jt->inside_cos) continue;
        vec3 c = ik_joint_coords(rig, j, rot[j]);
        double v[3] = {c.x, c.y, c.z};
        int moved = 0;
        for (int k = 0; k < 3; k++) {
            double to = fmin(fmax(v[k], jt->lo[k]), jt->hi[k]);
            if (to == v[k]) continue;
            v[k] = to;
            moved = 1;
        }
        if (!moved) continue;
        quat q = quat_hemisphere(ik_joint_rotation(rig, j, vec3_make(v[0], v[1], v[2])), rot[j]);
        if (jt->spill_to >= 0) /* the joint above keeps its global rotation */
            rot[jt->spill_to] = quat_normalize(quat_mul(quat_mul(quat_conj(q), rot[j]), rot[jt->spill_to]));
        rot[j] = q;
    }
}

void ik_rig_free(ik_rig *rig)
{
    free(rig->joints);
    memset(rig, 0, sizeof *rig);
}

/* How far coordinates lie outside a joint's range (summed over the axes). */
static double box_excess(const ik_joint *jt, vec3 c)
{
    double e = 0;
    for (int k = 0; k < 3; k++) e += fmax(0, fmax(jt->lo[k] - vec3_get(c, k), vec3_get(c, k) - jt->hi[k]));
    return e;
}

/* Swing-twist: q_ref^-1 q = swing * twist, the twist about the bone (axis 0)
 * and the swing a rotation vector across it (axes 1 and 2); or the rotation
 * vector of q_ref^-1 q on the three axes. */
vec3 ik_joint_coords(const ik_rig *rig, int j, quat local)
{
    const ik_joint *jt = &rig->joints[j];
    quat d = quat_mul(quat_conj(jt->ref), quat_normalize(local));
    if (!jt->swing_twist) {
        vec3 v = vec3_scale(quat_log(d), 2.0);
        vec3 c = vec3_make(vec3_dot(v, jt->axis[0]), vec3_dot(v, jt->axis[1]), vec3_dot(v, jt->axis[2]));
        /* past a half turn the same rotation is also the vector the long way
         * round; the range's corners lie there (a raised arm twisted), so the
         * one nearer the range is read */
        double len = vec3_len(c);
        if (len < 1e-9) return c;
        vec3 other = vec3_scale(c, 1.0 - 2.0 * GEOM_PI / len);
        return box_excess(jt, other) < box_excess(jt, c) ? other : c;
    }
    double turn = quat_twist_angle(d, jt->axis[0]);
    vec3 swing = vec3_scale(quat_log(quat_mul(d, quat_from_axis_angle(jt->axis[0], -turn))), 2.0);
    return vec3_make(turn, vec3_dot(swing, jt->axis[1]), vec3_dot(swing, jt->axis[2]));
}

/* The rotation vector of the swing (swing-twist) or of the whole rotation. */
static vec3 rotation_vector(const ik_joint *jt, vec3 c)
{
    vec3 v = vec3_add(vec3_scale(jt->axis[1], c.y), vec3_scale(jt->axis[2], c.z));
    return jt->swing_twist ? v : vec3_add(v, vec3_scale(jt->axis[0], c.x));
}

quat ik_joint_rotation(const ik_rig *rig, int j, vec3 coords)
{
    const ik_joint *jt = &rig->joints[j];
    quat q = quat_exp(vec3_scale(rotation_vector(jt, coords), 0.5));
    if (jt->swing_twist) q = quat_mul(q, quat_from_axis_angle(jt->axis[0], coords.x));
    return quat_mul(jt->ref, q);
}

/* Right Jacobian of the rotation-vector exponential applied to x:
 * exp(v + dv) = exp(v) exp(Jr(v) dv). */
static vec3 right_jacobian_apply(vec3 v, vec3 x)
{
    double th2 = vec3_dot(v, v), th = sqrt(th2);
    double c1, c2;
    if (th < 1e-4) {
        c1 = 0.5 - th2 / 24.0;
        c2 = 1.0 / 6.0 - th2 / 120.0;
    } else {
        c1 = (1 - cos(th)) / th2;
        c2 = (th - sin(th)) / (th2 * th);
    }
    vec3 vx = vec3_cross(v, x);
    return vec3_add(vec3_sub(x, vec3_scale(vx, c1)), vec3_scale(vec3_cross(v, vx), c2));
}

/* ---------------------------------------------------------------- chains */

static int chain_add(ik_chain *c, int j, diag_sink *d)
{
    for (int i = 0; i < c->njoints; i++)
        if (c->joints[i] == j) return 0;
    if (c->njoints >= IK_MAX_CHAIN) return diag_error(d, NULL, 0, 0, "ik: more than %d free joints", IK_MAX_CHAIN);
    c->joints[c->njoints++] = j;
    return 0;
}

int ik_chain_named(const ik_rig *rig, const char *const *names, int n, ik_chain *out, diag_sink *d)
{
    out->njoints = 0;
    for (int i = 0; i < n; i++) {
        int j = skel_find(rig->skel, names[i]);
        if (j < 0) return diag_error(d, NULL, 0, 0, "ik: skeleton has no joint '%s'", names[i]);
        if (chain_add(out, j, d) != 0) return -1;
    }
    return 0;
}

int ik_chain_arm(const ik_rig *rig, ik_side side, int with_spine, ik_chain *out, diag_sink *d)
{
    static const char *const left[] = {"Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L", "Spine", "Chest"};
    static const char *const right[] = {"Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R", "Spine", "Chest"};
    return ik_chain_named(rig, side == IK_SIDE_LEFT ? left : right, with_spine ? 6 : 4, out, d);
}

int ik_chain_head(const ik_rig *rig, ik_chain *out, diag_sink *d)
{
    static const char *const names[] = {"Neck", "Head"};
    return ik_chain_named(rig, names, 2, out, d);
}

int ik_chain_leg(const ik_rig *rig, ik_side side, ik_chain *out, diag_sink *d)
{
    static const char *const left[] = {"UpperLeg_L", "LowerLeg_L"}, *const right[] = {"UpperLeg_R", "LowerLeg_R"};
    return ik_chain_named(rig, side == IK_SIDE_LEFT ? left : right, 2, out, d);
}

int ik_chain_merge(ik_chain *a, const ik_chain *b, diag_sink *d)
{
    for (int i = 0; i < b->njoints; i++)
        if (chain_add(a, b->joints[i], d) != 0) return -1;
    return 0;
}

/* ------------------------------------------------------------- one pose */

typedef struct {
    const ik_rig *rig;
    const ik_chain *chain;
    const ik_target *targets;
    int ntargets;
    const vec3 *trans;
    quat *rot; /* working pose: chain joints rewritten per evaluation */
    vec3 gpos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    vec3 c_in[IK_MAX_CHAIN];
    unsigned char moves[IK_MAX_TARGETS][IK_MAX_CHAIN]; /* chain joint k is target t's joint or an ancestor */
} ik_problem;

static double weight_or(double w, double fallback) { return w > 0 ? w : fallback; }

/* The share of a target's weights in force: its blend window's weight (ik_target.fade), 1 outside one. */
static double target_pull(const ik_target *t) { return t->fade > 0 ? t->fade : 1.0; }

/* A target's weights in force, cm per cm or per radian (ik_target: 0 selects 1, 20, 20). */
static double position_weight(const ik_target *t) { return weight_or(t->position_weight, 1.0) * target_pull(t); }
static double orientation_weight(const ik_target *t) { return weight_or(t->orientation_weight, 20.0) * target_pull(t); }
static double aim_weight(const ik_target *t) { return weight_or(t->aim_weight, 20.0) * target_pull(t); }

static int target_residual_count(const ik_target *t)
{
    return 3 * ((t->has_position != 0) + (t->has_orientation != 0) + (t->has_aim != 0));
}

static void pose_from_coords(ik_problem *pr, const double *c)
{
    for (int k = 0; k < pr->chain->njoints; k++) {
        int j = pr->chain->joints[k];
        pr->rot[j] = ik_joint_rotation(pr->rig, j, vec3_make(c[3 * k], c[3 * k + 1], c[3 * k + 2]));
    }
    fk_pose(pr->rig->skel, pr->trans, pr->rot, pr->gpos, pr->grot);
}

static quat orientation_error(const ik_problem *pr, const ik_target *t)
{
    quat e = quat_mul(pr->grot[t->joint], quat_conj(quat_normalize(t->orientation)));
    return e.w < 0 ? quat_neg(e) : e;
}

static void put3(double *row0, int stride, int col, vec3 v)
{
    row0[col] = v.x;
    row0[stride + col] = v.y;
    row0[2 * stride + col] = v.z;
}

static int ik_residuals(void *user, const double *const *params, double *r, double **jac)
{
    ik_problem *pr = user;
    const double *c = params[0];
    int n = pr->chain->njoints, ncols = 3 * n;
    pose_from_coords(pr, c);
    double *J = jac ? jac[0] : NULL;
    int row = 0;
    /* global rotation axes of every coordinate, for the Jacobian: through the
     * exponential's right Jacobian, and for swing-twist the twist turns about
     * the bone as posed and the swing acts in the frame before the twist */
    vec3 omega[IK_MAX_CHAIN][3];
    if (J) {
        for (int k = 0; k < n; k++) {
            int j = pr->chain->joints[k];
            const ik_joint *jt = &pr->rig->joints[j];
            vec3 w = rotation_vector(jt, vec3_make(c[3 * k], c[3 * k + 1], c[3 * k + 2]));
            quat frame = jt->swing_twist ? quat_mul(pr->grot[j], quat_from_axis_angle(jt->axis[0], -c[3 * k])) : pr->grot[j];
            for (int i = 0; i < 3; i++) omega[k][i] = quat_rotate(frame, right_jacobian_apply(w, jt->axis[i]));
            if (jt->swing_twist) omega[k][0] = quat_rotate(pr->grot[j], jt->axis[0]);
        }
    }
    for (int ti = 0; ti < pr->ntargets; ti++) {
        const ik_target *t = &pr->targets[ti];
        vec3 pe = pr->gpos[t->joint];
        if (t->has_position) {
            double w = position_weight(t);
            vec3 e = vec3_scale(vec3_sub(pe, t->position), w);
            r[row] = e.x, r[row + 1] = e.y, r[row + 2] = e.z;
            if (J)
                for (int k = 0; k < n; k++) {
                    vec3 lever = vec3_sub(pe, pr->gpos[pr->chain->joints[k]]);
                    for (int i = 0; i < 3; i++)
                        put3(J + (size_t)row * ncols, ncols, 3 * k + i,
                             pr->moves[ti][k] ? vec3_scale(vec3_cross(omega[k][i], lever), w) : vec3_zero());
                }
            row += 3;
        }
        if (t->has_orientation) {
            double w = orientation_weight(t);
            quat q = orientation_error(pr, t);
            vec3 qv = vec3_make(q.x, q.y, q.z);
            r[row] = 2 * w * q.x, r[row + 1] = 2 * w * q.y, r[row + 2] = 2 * w * q.z;
            /* d(2 vec(exp(w/2) q))/dw = q.w I - [vec q]x */
            if (J)
                for (int k = 0; k < n; k++)
                    for (int i = 0; i < 3; i++) {
                        vec3 o = omega[k][i];
                        vec3 col = vec3_scale(vec3_sub(vec3_scale(o, q.w), vec3_cross(qv, o)), w);
                        put3(J + (size_t)row * ncols, ncols, 3 * k + i, pr->moves[ti][k] ? col : vec3_zero());
                    }
            row += 3;
        }
        if (t->has_aim) {
            double w = aim_weight(t);
            vec3 axis = quat_rotate(pr->grot[t->joint], vec3_norm(t->aim_axis));
            vec3 to = vec3_sub(t->aim_point, pe);
            double len = vec3_len(to);
            vec3 u = len > 1e-9 ? vec3_scale(to, 1.0 / len) : axis;
            vec3 e = vec3_scale(vec3_sub(axis, u), w);
            r[row] = e.x, r[row + 1] = e.y, r[row + 2] = e.z;
            if (J)
                for (int k = 0; k < n; k++) {
                    vec3 lever = vec3_sub(pe, pr->gpos[pr->chain->joints[k]]);
                    for (int i = 0; i < 3; i++) {
                        vec3 col = vec3_zero();
                        if (pr->moves[ti][k]) {
                            vec3 o = omega[k][i];
                            col = vec3_cross(o, axis);
                            if (len > 1e-9) { /* the aim point's direction turns as the joint moves */
                                vec3 dp = vec3_cross(o, lever);
                                vec3 du = vec3_sub(dp, vec3_scale(u, vec3_dot(u, dp)));
                                col = vec3_add(col, vec3_scale(du, 1.0 / len));
                            }
                            col = vec3_scale(col, w);
                        }
                        put3(J + (size_t)row * ncols, ncols, 3 * k + i, col);
                    }
                }
            row += 3;
        }
    }
    for (int k = 0; k < n; k++) {
        double s = pr->rig->joints[pr->chain->joints[k]].stiffness;
        vec3 cin = pr->c_in[k];
        r[row] = s * (c[3 * k] - cin.x);
        r[row + 1] = s * (c[3 * k + 1] - cin.y);
        r[row + 2] = s * (c[3 * k + 2] - cin.z);
        if (J) {
            for (int i = 0; i < 3; i++) {
                double *jr = J + (size_t)(row + i) * ncols;
                memset(jr, 0, sizeof(double) * (size_t)ncols);
                jr[3 * k + i] = s;
            }
        }
        row += 3;
    }
    return 0;
}

void ik_options_default(ik_options *o)
{
    o->max_iterations = 50;
    o->refine_passes = 3;
    o->tolerance_cm = 0.05;
}

/* Fills the report's errors of targets for a pose's global positions and
 * rotations; returns the largest weighted target residual (cm). */
static double targets_error(const ik_target *targets, int ntargets, const vec3 *gpos, const quat *grot,
                            ik_report *rep)
{
    double worst = 0;
    rep->position_error = rep->orientation_error = rep->aim_error = 0;
    for (int t = 0; t < ntargets; t++) {
        const ik_target *tg = &targets[t];
        vec3 pe = gpos[tg->joint];
        if (tg->has_position) {
            double e = vec3_dist(pe, tg->position);
            rep->position_error = fmax(rep->position_error, e);
            worst = fmax(worst, e * position_weight(tg));
        }
        if (tg->has_orientation) {
            quat q = quat_mul(grot[tg->joint], quat_conj(quat_normalize(tg->orientation)));
            double e = 2 * atan2(sqrt(q.x * q.x + q.y * q.y + q.z * q.z), fabs(q.w));
            rep->orientation_error = fmax(rep->orientation_error, e);
            worst = fmax(worst, e * orientation_weight(tg));
        }
        if (tg->has_aim) {
            vec3 axis = quat_rotate(grot[tg->joint], vec3_norm(tg->aim_axis));
            vec3 u = vec3_norm(vec3_sub(tg->aim_point, pe));
            double e = atan2(vec3_len(vec3_cross(axis, u)), vec3_dot(axis, u));
            rep->aim_error = fmax(rep->aim_error, e);
            worst = fmax(worst, e * aim_weight(tg));
        }
    }
    return worst;
}

static double measure(ik_problem *pr, ik_report *rep)
{
    return targets_error(pr->targets, pr->ntargets, pr->gpos, pr->grot, rep);
}

static int is_ancestor_or_self(const skeleton *s, int a, int j)
{
    for (; j >= 0; j = s->joints[j].parent)
        if (j == a) return 1;
    return 0;
}

/* Does turning joint j move the target (j on its effector's chain, at or below its top)? */
static int moves_target(const skeleton *s, int j, const ik_target *t)
{
    return is_ancestor_or_self(s, j, t->joint) && is_ancestor_or_self(s, t->top, j);
}

static int validate(const ik_rig *rig, const ik_chain *chain, const ik_target *targets, int ntargets, diag_sink *d)
{
    const skeleton *s = rig->skel;
    if (chain->njoints < 1 || chain->njoints > IK_MAX_CHAIN)
        return diag_error(d, NULL, 0, 0, "ik: a chain needs 1..%d free joints", IK_MAX_CHAIN);
    for (int k = 0; k < chain->njoints; k++) {
        if (chain->joints[k] < 0 || chain->joints[k] >= s->njoints)
            return diag_error(d, NULL, 0, 0, "ik: free joint %d is not in the skeleton", chain->joints[k]);
        for (int i = 0; i < k; i++)
            if (chain->joints[i] == chain->joints[k])
                return diag_error(d, NULL, 0, 0, "ik: free joint '%s' listed twice", s->joints[chain->joints[k]].name);
    }
    if (ntargets < 1 || ntargets > IK_MAX_TARGETS)
        return diag_error(d, NULL, 0, 0, "ik: needs 1..%d targets", IK_MAX_TARGETS);
    for (int t = 0; t < ntargets; t++) {
        const ik_target *tg = &targets[t];
        if (tg->joint < 0 || tg->joint >= s->njoints)
            return diag_error(d, NULL, 0, 0, "ik: target joint %d is not in the skeleton", tg->joint);
        if (tg->top < 0 || tg->top >= s->njoints)
            return diag_error(d, NULL, 0, 0, "ik: target top joint %d is not in the skeleton", tg->top);
        if (target_residual_count(tg) == 0)
            return diag_error(d, NULL, 0, 0, "ik: target on '%s' has no position, orientation or aim",
                              s->joints[tg->joint].name);
        int finite = (!tg->has_position || vec3_isfinite(tg->position)) &&
                     (!tg->has_aim || (vec3_isfinite(tg->aim_point) && vec3_len(tg->aim_axis) > 1e-9 &&
                                       vec3_isfinite(tg->aim_axis))) &&
                     (!tg->has_orientation ||
                      (isfinite(tg->orientation.w) && isfinite(tg->orientation.x) && isfinite(tg->orientation.y) &&
                       isfinite(tg->orientation.z) && quat_dot(tg->orientation, tg->orientation) > 1e-12));
        if (!finite) return diag_error(d, NULL, 0, 0, "ik: target on '%s' is not finite", s->joints[tg->joint].name);
    }
    return 0;
}

int ik_solve_pose(const ik_rig *rig, const ik_chain *chain, const ik_target *targets, int ntargets,
                  const ik_options *opt, const vec3 *trans, quat *rot, ik_report *report, diag_sink *d)
{
    if (validate(rig, chain, targets, ntargets, d) != 0) return -1;
    const skeleton *s = rig->skel;
    ik_problem *pr = malloc(sizeof *pr);
    quat *work = malloc(sizeof(quat) * (size_t)s->njoints);
    if (!pr || !work) {
        free(pr);
        free(work);
        return diag_error(d, NULL, 0, 0, "ik: out of memory");
    }
    pr->rig = rig;
    pr->chain = chain;
    pr->targets = targets;
    pr->ntargets = ntargets;
    pr->trans = trans;
    pr->rot = work;
    memcpy(work, rot, sizeof(quat) * (size_t)s->njoints);
    int n = chain->njoints;
    double c[3 * IK_MAX_CHAIN], lo[3 * IK_MAX_CHAIN], hi[3 * IK_MAX_CHAIN];
    for (int k = 0; k < n; k++) {
        int j = chain->joints[k];
        const ik_joint *jt = &rig->joints[j];
        pr->c_in[k] = ik_joint_coords(rig, j, rot[j]);
        for (int i = 0; i < 3; i++) {
            double ci = vec3_get(pr->c_in[k], i);
            c[3 * k + i] = ci;
            lo[3 * k + i] = fmin(jt->lo[i], ci);
            hi[3 * k + i] = fmax(jt->hi[i], ci);
        }
        for (int t = 0; t < ntargets; t++)
            pr->moves[t][k] = (unsigned char)moves_target(s, j, &targets[t]);
    }
    int nres = 3 * n;
    for (int t = 0; t < ntargets; t++) nres += target_residual_count(&targets[t]);

    ik_options o;
    ik_options_default(&o);
    if (opt) o = *opt;
    int rc = -1;
    solver_options so;
    solver_options_default(&so);
    so.max_iterations = o.max_iterations;
    /* a relative cost change of 1e-6 or a step of 1e-4 rad: the pose no longer changes visibly (the
     * iterations after that creep along the directions only the weak regulariser sees) */
    so.function_tolerance = 1e-6;
    so.parameter_tolerance = 1e-4;
    /* damped first steps (Ceres' default radius is 1e4): a target out of reach leaves the joints on
     * their bounds, and an undamped Gauss-Newton step from there can land on the opposite bounds (the
     * neck flipping from frame to frame) where the next frame's start stays */
    so.initial_trust_region_radius = 1000;
    ik_report rep = {0};
    double worst = HUGE_VAL, kept[3 * IK_MAX_CHAIN];
    for (int pass = 0; pass <= o.refine_passes; pass++) {
        solver_result sr;
        if (solver_solve_small(c, 3 * n, lo, hi, nres, ik_residuals, pr, &so, &sr, d) != 0) {
            if (rc == 0) memcpy(c, kept, sizeof(double) * 3 * (size_t)n); /* the last good pass */
            break;
        }
        memcpy(kept, c, sizeof(double) * 3 * (size_t)n);
        rc = 0;
        rep.iterations += sr.iterations;
        rep.termination = sr.termination;
        pose_from_coords(pr, c);
        double was = worst;
        worst = measure(pr, &rep);
        /* done when reached, or when re-centring no longer helps (out of reach) */
        if (worst <= o.tolerance_cm || worst > was * 0.9) break;
        for (int k = 0; k < n; k++) pr->c_in[k] = vec3_make(c[3 * k], c[3 * k + 1], c[3 * k + 2]);
    }
    if (rc == 0) {
        pose_from_coords(pr, c);
        for (int i = 0; i < 3 * n; i++)
            if (c[i] <= lo[i] + 1e-9 || c[i] >= hi[i] - 1e-9) rep.joints_at_limit++;
        for (int k = 0; k < n; k++) {
            int j = chain->joints[k];
            rot[j] = quat_hemisphere(work[j], rot[j]);
        }
        if (report) *report = rep;
    }
    free(work);
    free(pr);
    return rc;
}

/* -------------------------------------------------------------- editing */

static void report_worst(ik_report *acc, const ik_report *r)
{
    acc->position_error = fmax(acc->position_error, r->position_error);
    acc->orientation_error = fmax(acc->orientation_error, r->orientation_error);
    acc->aim_error = fmax(acc->aim_error, r->aim_error);
    acc->iterations += r->iterations;
    acc->joints_at_limit += r->joints_at_limit;
    if (r->termination > acc->termination) acc->termination = r->termination;
}

/* Weight of a constraint on frame f: 1 on its frames, a smootherstep ramp
 * over blend frames on either side, 0 elsewhere. */
static double constraint_weight(const ik_constraint *c, int f, int blend)
{
    if (f >= c->first && f <= c->last) return 1;
    int dist = f < c->first ? c->first - f : f - c->last;
    return blend > 0 ? ik_blend_weight(1.0 - (double)dist / blend) : 0;
}

ik_target ik_blend_target(const ik_target *target, double w, const vec3 *gpos, const quat *grot)
{
    ik_target t = *target;
    if (w >= 1) return t;
    /* the pull fades with the weight too (target_pull): a target on its way
     * out no longer holds the effector against what the rest of the edit does
     * to the body (a hand let go rides with a chest the other arm's reach
     * bends), so the frame after the window has nothing to jump from */
    t.fade = w;
    vec3 p = gpos[t.joint];
    if (t.has_position) t.position = vec3_lerp(p, t.position, w);
    if (t.has_orientation) t.orientation = quat_slerp(grot[t.joint], quat_normalize(t.orientation), w);
    if (t.has_aim) {
        /* the gaze turns from where the unedited pose looks by the fraction w
         * of the angle (a straight line between the two points could pass
         * next to the eye, where its direction swings round at once) */
        vec3 gaze = quat_rotate(grot[t.joint], vec3_norm(t.aim_axis)), to = vec3_sub(t.aim_point, p);
        quat turn = quat_slerp(quat_identity(), quat_between(gaze, vec3_norm(to)), w);
        t.aim_point = vec3_add(p, vec3_scale(quat_rotate(turn, gaze), vec3_len(to)));
    }
    return t;
}

#define IK_EDIT_CARRY 0.8
#define IK_EDIT_RETRY_CM 0.5
#define IK_EDIT_RETRY_SHARE 0.25

/* Solves the pose again with the chain starting from start (joint-indexed)
 * and keeps that solution when it comes nearer the targets than *r by more
 * than margin_cm (*r then becomes its report); otherwise rot stays as it was. */
static int solve_from(const ik_rig *rig, const ik_chain *chain, const ik_target *targets, int nt,
                      const ik_options *opt, const vec3 *trans, quat *rot, const quat *start, double margin_cm,
                      ik_report *r, diag_sink *d)
{
    quat kept[IK_MAX_CHAIN];
    for (int k = 0; k < chain->njoints; k++) {
        int j = chain->joints[k];
        kept[k] = rot[j];
        rot[j] = start[j];
    }
    ik_report again;
    if (ik_solve_pose(rig, chain, targets, nt, opt, trans, rot, &again, d) != 0) return -1;
    if (again.position_error < r->position_error - margin_cm) *r = again;
    else
        for (int k = 0; k < chain->njoints; k++) rot[chain->joints[k]] = kept[k];
    return 0;
}

static int vec3_same(vec3 a, vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

static int same_targets(const ik_target *a, const ik_target *b, int na, int nb)
{
    if (na != nb) return 0;
    for (int i = 0; i < na; i++) {
        const ik_target *x = &a[i], *y = &b[i];
        if (x->joint != y->joint || x->has_position != y->has_position || x->has_orientation != y->has_orientation ||
            x->has_aim != y->has_aim || x->position_weight != y->position_weight ||
            x->orientation_weight != y->orientation_weight || x->aim_weight != y->aim_weight || x->fade != y->fade)
            return 0;
        if (x->has_position && !vec3_same(x->position, y->position)) return 0;
        if (x->has_orientation && memcmp(&x->orientation, &y->orientation, sizeof x->orientation)) return 0;
        if (x->has_aim && (!vec3_same(x->aim_axis, y->aim_axis) || !vec3_same(x->aim_point, y->aim_point))) return 0;
    }
    return 1;
}

int ik_edit_frames(const ik_rig *rig, motion *m, int first, int last, ik_frame_targets_fn targets_at, void *user,
                   const ik_options *opt, ik_report *report, diag_sink *d)
{
    if (m->njoints != rig->skel->njoints) return diag_error(d, NULL, 0, 0, "ik: motion and skeleton differ in joints");
    if (first < 0) first = 0;
    if (last > m->nframes - 1) last = m->nframes - 1;
    vec3 gpos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    ik_report acc = {0};
    ik_chain prev_chain = {0};
    int prev = -1, prev_nt = 0; /* the frame solved last, its targets and unedited pose */
    ik_target prev_targets[IK_MAX_TARGETS];
    quat *prev_in = malloc(sizeof(quat) * (size_t)m->njoints);
    if (!prev_in) return diag_error(d, NULL, 0, 0, "ik: out of memory");
    for (int f = first; f <= last; f++) {
        ik_chain chain = {0};
        ik_target targets[IK_MAX_TARGETS];
        int full = 0;
        fk_frame(rig->skel, m, f, gpos, grot);
        int nt = targets_at(user, f, gpos, grot, &chain, targets, &full, d);
        if (nt < 0) {
            free(prev_in);
            return -1;
        }
        if (nt == 0) continue;
        quat *rot = motion_rot(m, f);
        ik_report r;
        int same_chain = prev == f - 1 && prev_chain.njoints == chain.njoints &&
                         memcmp(prev_chain.joints, chain.joints, sizeof(int) * (size_t)chain.njoints) == 0;
        /* a held pose with the same targets (holds, waits) has the previous frame's solution */
        if (same_chain && same_targets(targets, prev_targets, nt, prev_nt) &&
            memcmp(rot, prev_in, sizeof(quat) * (size_t)m->njoints) == 0) {
            for (int k = 0; k < chain.njoints; k++) rot[chain.joints[k]] = motion_rot(m, f - 1)[chain.joints[k]];
            prev = f;
            continue;
        }
        /* nothing to do where the unedited pose already meets the targets (the ends of blend windows) */
        ik_report here = {0};
        if (targets_error(targets, nt, gpos, grot, &here) <= (opt ? opt->tolerance_cm : 0.05)) {
            if (full) report_worst(&acc, &here);
            prev = -1;
            continue;
        }
        /* the previous frame's edit carries over (IK_EDIT_CARRY of it): the regulariser then pulls towards
         * this frame's pose edited as the last one was, so neighbouring frames find the same solution
         * branch (an elbow does not swivel from one frame to the next), while the rest of the edit fades
         * back towards the unedited motion.  A joint carries less as the targets it moves fade out of
         * their blend window, so its edit is gone when the window ends, whatever the other targets of
         * the chain do (a hand let go while the other reaches does not jump on the frame after) */
        int carrying = prev == f - 1;
        quat delta[IK_MAX_CHAIN];
        double carry[IK_MAX_CHAIN];
        for (int k = 0; carrying && k < chain.njoints; k++) {
            int j = chain.joints[k];
            delta[k] = quat_mul(quat_conj(prev_in[j]), motion_rot(m, f - 1)[j]);
            carry[k] = 0;
            for (int t = 0; t < nt; t++)
                if (moves_target(rig->skel, j, &targets[t])) carry[k] = fmax(carry[k], target_pull(&targets[t]));
            carry[k] *= IK_EDIT_CARRY;
        }
        memcpy(prev_in, rot, sizeof(quat) * (size_t)m->njoints);
        memcpy(prev_targets, targets, sizeof(ik_target) * (size_t)nt);
        prev_nt = nt;
        /* the carried start stays within the limits (or the unedited pose where that is beyond them): the
         * solve lets a joint stay where its start is, so a start carried past a limit would walk the edit
         * past it frame by frame */
        for (int k = 0; carrying && k < chain.njoints; k++) {
            int j = chain.joints[k];
            const ik_joint *jt = &rig->joints[j];
            quat carried = quat_normalize(quat_mul(rot[j], quat_slerp(quat_identity(), delta[k], carry[k])));
            vec3 own = ik_joint_coords(rig, j, rot[j]), cc = ik_joint_coords(rig, j, carried);
            double v[3];
            for (int i = 0; i < 3; i++) {
                double lo = fmin(jt->lo[i], vec3_get(own, i)), hi = fmax(jt->hi[i], vec3_get(own, i));
                v[i] = fmin(fmax(vec3_get(cc, i), lo), hi);
            }
            rot[j] = quat_hemisphere(ik_joint_rotation(rig, j, vec3_make(v[0], v[1], v[2])), carried);
        }
        if (ik_solve_pose(rig, &chain, targets, nt, opt, motion_trans(m, f), rot, &r, d) != 0) {
            free(prev_in);
            return diag_error(d, NULL, 0, 0, "ik: solving frame %d failed", f);
        }
        /* retries where a target has its full weight (blends need not land exactly) while it is missed:
         * the carried edit can hold the solver short of a target the unedited pose leads to (a different
         * branch), and the unedited pose itself can lead into a dead end (an arm captured in an odd pose),
         * so the frame is solved afresh from it, then from the reference stance's chain; a fresh solution
         * is another branch, so it is kept only when it comes nearer by IK_EDIT_RETRY_SHARE of the miss
         * (a target still out of reach on the way in: a few centimetres were not worth the trunk
         * swinging round between two frames) */
        double tol = opt ? opt->tolerance_cm : 0.05;
        quat ref[SKEL_MAX_JOINTS];
        for (int k = 0; k < chain.njoints; k++) ref[chain.joints[k]] = rig->joints[chain.joints[k]].ref;
        const quat *starts[2] = {same_chain ? prev_in : NULL, ref};
        for (int t = 0; t < 2; t++) {
            if (!full || !starts[t] || r.position_error <= fmax(IK_EDIT_RETRY_CM, tol)) continue;
            double margin = fmax(IK_EDIT_RETRY_CM, IK_EDIT_RETRY_SHARE * r.position_error);
            if (solve_from(rig, &chain, targets, nt, opt, motion_trans(m, f), rot, starts[t], margin, &r, d)) {
                free(prev_in);
                return diag_error(d, NULL, 0, 0, "ik: solving frame %d failed", f);
            }
        }
        prev = f;
        prev_chain = chain;
        if (full) report_worst(&acc, &r);
        if (f > 0)
            for (int k = 0; k < chain.njoints; k++) {
                int j = chain.joints[k];
                rot[j] = quat_hemisphere(rot[j], motion_rot(m, f - 1)[j]);
            }
    }
    free(prev_in);
    if (report) *report = acc;
    return 0;
}

typedef struct {
    const ik_constraint *cons;
    int ncons, blend;
} clip_edit;

static int clip_targets(void *user, int f, const vec3 *gpos, const quat *grot, ik_chain *chain, ik_target *targets,
                        int *full, diag_sink *d)
{
    const clip_edit *e = user;
    int nt = 0;
    for (int i = 0; i < e->ncons; i++) {
        double w = constraint_weight(&e->cons[i], f, e->blend);
        if (w <= 0) continue;
        if (nt == IK_MAX_TARGETS)
            return diag_error(d, NULL, 0, 0, "ik: more than %d constraints on frame %d", IK_MAX_TARGETS, f);
        if (ik_chain_merge(chain, &e->cons[i].chain, d) != 0) return -1;
        targets[nt++] = ik_blend_target(&e->cons[i].target, w, gpos, grot);
        *full |= w >= 1;
    }
    return nt;
}

int ik_edit_clip(const ik_rig *rig, motion *m, const ik_constraint *cons, int ncons, int blend_frames,
                 const ik_options *opt, ik_report *report, diag_sink *d)
{
    if (m->njoints != rig->skel->njoints) return diag_error(d, NULL, 0, 0, "ik: motion and skeleton differ in joints");
    if (blend_frames < 0) return diag_error(d, NULL, 0, 0, "ik: blend window must be >= 0 frames");
    int first = m->nframes, last = -1;
    for (int i = 0; i < ncons; i++) {
        if (cons[i].first < 0 || cons[i].last < cons[i].first || cons[i].last >= m->nframes)
            return diag_error(d, NULL, 0, 0, "ik: constraint %d frames [%d, %d] outside the clip's [0, %d]", i,
                              cons[i].first, cons[i].last, m->nframes - 1);
        if (cons[i].first - blend_frames < first) first = cons[i].first - blend_frames;
        if (cons[i].last + blend_frames > last) last = cons[i].last + blend_frames;
    }
    clip_edit e = {cons, ncons, blend_frames};
    if (last < 0) {
        if (report) memset(report, 0, sizeof *report);
        return 0;
    }
    return ik_edit_frames(rig, m, first, last, clip_targets, &e, opt, report, d);
}
