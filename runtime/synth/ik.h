/* ik.h — inverse kinematics with joint limits, and IK motion editing of clips.
 *
 * Each free joint's local rotation is parameterised relative to a reference
 * standing pose (arms hanging, looking ahead — e.g. a Bandai-Namco clip's
 * first frame) by swing and twist,
 *     q = q_ref * exp(c1 * b1 + c2 * b2) * rot(a, c0)
 * (a twist c0 about the bone, then a swing across it: a rotation vector c1, c2
 * at right angles to the bone), or, for joints whose swing range comes near a
 * half turn (the shoulder's UpperArm: up to 170 degrees from hanging, where a
 * twist is no longer defined — Codman's paradox), by one rotation vector
 *     q = q_ref * exp(c0 * a + c1 * b1 + c2 * b2),
 * in an anatomical frame of the joint built from that pose:
 *     a  (twist) — the bone the joint moves (its child's direction), signed so
 *                  twists mirror between the left and right side;
 *     b1 (flex)  — positive c1 swings the bone towards the body's front;
 *     b2 (side)  — positive c2 swings it away from the midline (abduction), or
 *                  up for bones that point sideways (collar bones).
 * Joint limits are boxes on (c0, c1, c2) — ranges of twist, flexion and side
 * swing from the relaxed standing pose.  Swing and twist stay apart where a
 * rotation vector's components would not: a forearm turned and bent reads as
 * a turn and a bend, not partly as a sideways swing.  The ranges are
 * meaningful whatever the skeleton's rest pose (Bandai-Namco's is Maya-style,
 * bones along local X).
 * Hinge joints (elbow, knee) give their flexion range as the absolute bend
 * between the parent and the child bone (0 = straight; positive towards the
 * front, so elbows 0..150 and knees -150..0); their flex axis is the hinge of
 * the reference bend plane (or, for a nearly straight reference limb, the axis
 * swinging it the way it bends), and the rig shifts the range by the
 * reference bend.  Joints without a table entry get a generic default range.
 * The reference should be a relaxed stance: the first frame of a "normal"
 * Bandai-Namco clip is one (the "active" styles start crouched).
 *
 * IK minimises, with Ceres' TinySolver Levenberg-Marquardt under those bounds
 * (solver_solve_small in solver.h, analytic Jacobians: a frame's problem is
 * too small for the general solver's set-up), the target errors in
 * centimetres plus a regulariser
 *     stiffness_j * |c_j - c_j(input)|    (cm per radian)
 * that keeps the pose close to the input (naturalness: a joint that need not
 * move does not), re-centred when that leaves the target missed (see
 * ik_options).  Unreachable targets end at the closest feasible pose. */
#ifndef MC_IK_H
#define MC_IK_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/solver.h"

#define IK_MAX_CHAIN 16
#define IK_MAX_TARGETS 8

/* Smooth 0..1 ramp with zero first and second derivative at both ends
 * (Perlin's smootherstep); t is clamped to [0, 1]. */
static inline double ik_blend_weight(double t)
{
    if (t <= 0) return 0;
    if (t >= 1) return 1;
    return t * t * t * (t * (t * 6 - 15) + 10);
}

/* Limits of one joint, degrees, relative to the reference standing pose. */
typedef struct {
    const char *name;            /* joint name, exact */
    double twist_lo, twist_hi;   /* about the bone */
    double flex_lo, flex_hi;     /* towards the front; absolute bend for hinges */
    double side_lo, side_hi;     /* away from the midline */
    double stiffness;            /* regulariser weight, cm per radian */
    int hinge;                   /* flex range is the absolute bend angle */
} ik_limit;

/* The table entry for a joint name, or the generic default (its name is "*"). */
const ik_limit *ik_limit_for(const char *joint_name);

typedef struct {
    quat ref;            /* reference local rotation */
    vec3 axis[3];        /* a, b1, b2 in the joint's local frame (orthonormal) */
    double lo[3], hi[3]; /* bounds of (c0, c1, c2), radians */
    double stiffness;
    int swing_twist;     /* coordinates by swing and twist; else one rotation vector (see above) */
    int limited;         /* has a table entry and is not the hips or above them (they carry the body) */
    int spill_to;        /* trunk joint next up the spine, which takes what is beyond this one's range; -1 */
    double inside_cos;   /* |q_ref . q| at least this: turned less than the range's nearest bound, inside */
} ik_joint;

typedef struct {
    const skeleton *skel; /* borrowed; must outlive the rig */
    ik_joint *joints;     /* [skel->njoints] */
    vec3 forward, left;   /* body axes of the reference pose (unit, horizontal) */
} ik_rig;

/* Builds the anatomical frames and limits from a reference pose (local
 * translations and rotations of one frame).  The body's left comes from the
 * joints UpperLeg_L/UpperLeg_R (or UpperArm_L/UpperArm_R); Y is up. */
int ik_rig_init(ik_rig *rig, const skeleton *s, const vec3 *ref_trans, const quat *ref_rot, diag_sink *d);
void ik_rig_free(ik_rig *rig);

/* Coordinates (c0, c1, c2) of a local rotation of joint j, and back. */
vec3 ik_joint_coords(const ik_rig *rig, int j, quat local);
quat ik_joint_rotation(const ik_rig *rig, int j, vec3 coords);

/* Moves every limited joint of a pose (local rotations, in place) into its
 * range: each coordinate beyond a bound is set to the bound.  What a trunk
 * joint (Spine, Chest, Neck) bends beyond its range passes on to the joint
 * above it, so the trunk's upper end keeps its orientation where the next
 * joint's range allows (a bend to the floor spreads over the spine). */
void ik_clamp_pose(const ik_rig *rig, quat *rot);

/* The free joints of an IK problem, in any order. */
typedef struct {
    int njoints;
    int joints[IK_MAX_CHAIN];
} ik_chain;

typedef enum { IK_SIDE_LEFT, IK_SIDE_RIGHT } ik_side;
/* Shoulder, UpperArm, LowerArm, Hand of a side; with_spine adds Spine and
 * Chest (stiff helpers).  -1 when a joint is missing. */
int ik_chain_arm(const ik_rig *rig, ik_side side, int with_spine, ik_chain *out, diag_sink *d);
/* Neck and Head (look-at). */
int ik_chain_head(const ik_rig *rig, ik_chain *out, diag_sink *d);
/* UpperLeg and LowerLeg of a side (e.g. to keep the feet while the hips move). */
int ik_chain_leg(const ik_rig *rig, ik_side side, ik_chain *out, diag_sink *d);
/* The joints of the given names; -1 naming the first missing one. */
int ik_chain_named(const ik_rig *rig, const char *const *names, int n, ik_chain *out, diag_sink *d);
/* Adds the joints of b missing from a (union, for several targets at once). */
int ik_chain_merge(ik_chain *a, const ik_chain *b, diag_sink *d);

/* What one end effector should reach; any of the three parts may be used.
 * Weights scale the residuals: position in cm, orientation and aim in cm per
 * radian (a weight of 0 selects the default: 1, 20 and 20).  Only free joints
 * at or below `top` move it (0, the skeleton root, leaves every ancestor):
 * with several targets on one merged chain, a gaze kept to the neck is not
 * met by turning the spine the arm's target brought in. */
typedef struct {
    int joint;
    int has_position;
    vec3 position;        /* global, model units (cm) */
    int has_orientation;
    quat orientation;     /* global rotation of the joint */
    int has_aim;
    vec3 aim_axis;        /* unit direction in the joint's local frame ... */
    vec3 aim_point;       /* ... that should point at this global point */
    double position_weight, orientation_weight, aim_weight;
    double fade;          /* a blend window's weight (ik_blend_target): the share of the weights in force; 0: all */
    int top;
} ik_target;

typedef struct {
    int max_iterations;   /* per solve, default 50 */
    /* The regulariser pulls towards the input pose, which leaves a residual
     * error when a target needs the stiff joints; while the weighted target
     * error exceeds tolerance_cm the solve is repeated with the regulariser
     * re-centred on the last solution (a continuation that stays near the
     * input), at most refine_passes times (defaults 3 and 0.05 cm). */
    int refine_passes;
    double tolerance_cm;
} ik_options;
void ik_options_default(ik_options *o);

typedef struct {
    double position_error;    /* largest over the targets, cm */
    double orientation_error; /* largest, radians */
    double aim_error;         /* largest angle between aim axis and point, radians */
    int iterations;
    int joints_at_limit;      /* chain coordinates ending on a bound */
    solver_termination termination;
} ik_report;

/* Solves one pose in place: rot[chain joints] change, nothing else.  trans and
 * rot hold the pose's local values (njoints each).  A coordinate already
 * outside its range in the input may stay where it is but not go further. */
int ik_solve_pose(const ik_rig *rig, const ik_chain *chain, const ik_target *targets, int ntargets,
                  const ik_options *opt, const vec3 *trans, quat *rot, ik_report *report, diag_sink *d);

/* A target to reach on the frames [first, last] of a clip (a hold when
 * last > first), moving the joints of chain. */
typedef struct {
    int first, last;
    ik_chain chain;
    ik_target target;
} ik_constraint;

/* Motion editing (seed 2.2.4).  Each constraint has weight 1 on its frames
 * and a sliding smootherstep weight w over blend_frames on either side.  On
 * every frame with some weight the IK is solved (constraints sharing a frame
 * together) for a synthetic transition target: the effector's unedited
 * position lerped towards the constraint by w (orientation slerped, the gaze
 * turned from where the unedited pose looks by w of the angle).  The blend happens in the space
 * of the target rather than of local rotations, so a hand that must come to
 * rest at a point while the body walks slows down in the world, with velocity
 * and acceleration continuous at the window ends (smootherstep has zero first
 * and second derivative there), and each frame's pose stays the regularised
 * IK pose nearest the unedited one.  Only chain joints change; quaternions
 * keep the hemisphere of the previous frame.  report (may be NULL) receives
 * the worst errors over the constrained frames (weight 1) and the summed
 * iterations. */
int ik_edit_clip(const ik_rig *rig, motion *m, const ik_constraint *cons, int ncons, int blend_frames,
                 const ik_options *opt, ik_report *report, diag_sink *d);

/* The target on a frame where it has weight w in [0, 1]: the way from where
 * the unedited pose has the effector (gpos, grot: global, of that frame) to
 * target — position lerped, orientation slerped, the aim's direction turned
 * by w of the angle from where the unedited pose looks. */
ik_target ik_blend_target(const ik_target *target, double w, const vec3 *gpos, const quat *grot);

/* What to reach on frame f of an edit: fills chain (starts empty) and up to
 * IK_MAX_TARGETS targets from the unedited pose's global positions and
 * rotations; sets *full when a target has its full weight there (the report
 * covers those frames).  Returns the number of targets (0: the frame stays as
 * it is) or -1 after reporting an error. */
typedef int (*ik_frame_targets_fn)(void *user, int f, const vec3 *gpos, const quat *grot, ik_chain *chain,
                                   ik_target *targets, int *full, diag_sink *d);

/* Motion editing with targets computed per frame (moving targets, targets
 * relative to the body, several effectors): frames [first, last] (clamped to
 * the clip) are solved one by one, each from its unedited pose; ik_edit_clip
 * is this with its constraints' blended targets.  Quaternions keep the
 * hemisphere of the previous frame. */
int ik_edit_frames(const ik_rig *rig, motion *m, int first, int last, ik_frame_targets_fn targets_at, void *user,
                   const ik_options *opt, ik_report *report, diag_sink *d);

#endif
