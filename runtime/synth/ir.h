/* ir.h — the elementary-action constraint IR.
 *
 * The contract between the compiler (which lowers instructions to it and prints
 * it with --emit=ir) and the synthesis runtime (`motionc synth IR.json`).  A plan
 * is a start pose plus a list of elementary actions; each action carries its
 * parameters, constraints on joints and events at keyframe labels.  jansson is
 * used only inside ir.c.
 *
 * Space: BVH/model space, centimetres, Y up.  The floor is the x,z plane.
 * Facing angles are degrees about +Y, measured from +Z toward +X: facing a
 * means looking along (sin a, 0, cos a).  Positive turn angles turn left
 * (counter-clockwise seen from above), i.e. they increase the facing angle.
 *
 * ---------------------------------------------------------------- JSON format
 * {
 *   "format": "motionc-ir",            required, exactly this
 *   "version": 1,                      required; other versions are refused
 *   "units": "cm", "up": "y",          required, exactly these
 *   "start": {                         optional; default origin facing 0
 *     "position": [x, y, z],           floor point under the hips (y: floor height)
 *     "facing_deg": 0
 *   },
 *   "actions": [                       required (may be empty)
 *     {
 *       "action": "pick",              walk carry pick place insert screw transfer
 *                                      look_at sidestep turn wait
 *       "hand": "right",               none left right both; omitted = none.
 *                                      Required for pick place insert screw carry;
 *                                      for transfer: the receiving hand.
 *       "source": {"file": "cell.wi", "line": 3, "column": 1,
 *                  "text": "pick the bolt M6 with the right hand."},   optional
 *       "object": {"id": "7", "name": "bolt M6"},   optional: what is handled / looked at
 *       "target": {"id": "3", "name": "bin 3"},     optional: where it goes (surface, hole)
 *       "tool":   {"id": "9", "name": "screwdriver"},   optional (screw … using TOOL)
 *       "params": {                    optional; every member optional
 *         "duration_s": 2.5,           wait; screw (instead of turns); hold times
 *         "turns": 3,                  screw
 *         "angle_deg": 90,             turn (positive = left)
 *         "distance_cm": 40,           sidestep
 *         "direction": "left",         sidestep: left | right
 *         "look_at": [x, y, z]         look_at: the point looked at
 *       },
 *       "constraints": [
 *         {"type": "trajectory", "joint": "Hips",
 *          "points": [[x, y, z], ...],   >= 1 point; null components are
 *                                        unconstrained: the hips' floor path is
 *                                        [x, null, z]
 *          "end_facing_deg": 90},        optional facing at the path's end
 *         {"type": "keyframe", "joint": "Hand_R", "label": "contact",
 *          "position": [x, y, z],        required (null components unconstrained)
 *          "orientation": [w, x, y, z],  optional unit quaternion, global
 *          "direction": [x, y, z],       optional, instead of orientation: where
 *                                        the joint's bone points (hand: wrist to
 *                                        fingers; head: gaze)
 *          "time_s": 1.2,                optional, seconds from the action's start
 *          "approach": [0, -1, 0]}       optional unit vector the joint moves
 *                                        along into the target (insert)
 *       ],
 *       "events": [
 *         {"event": "attach", "label": "contact", "joint": "Hand_R", "object": "7"}
 *       ]                              attach | detach an object (id) to/from a joint
 *     }
 *   ]
 * }
 * Labels: "start_contact" < "contact" < "end_contact" (time order checked), any
 * other label is free text.  Joints are model-skeleton names (Bandai-Namco by
 * default: Hips Spine Chest Neck Head Shoulder_L UpperArm_L LowerArm_L Hand_L
 * … _R, UpperLeg_L LowerLeg_L Foot_L Toes_L … _R); generic names (RightHand,
 * LeftHand, Head, RightFoot, …) and CMU/ASF names are accepted through an alias
 * table by ir_resolve_joints.
 *
 * ir_write prints members in the order shown above, omits absent ones, 2-space
 * indentation, one point per line, numbers rounded to 1e-6 with trailing zeros
 * dropped (so reading and re-writing a written file gives the same bytes).
 *
 * ---------------------------------------------------------------- morphablegraphs
 * ir_parse also reads DFKI morphablegraphs input ({"elementaryActions": [...],
 * "startPose": {...}}), detected by its "elementaryActions" member.  Its
 * positions are CAD Z-up cm and are converted (x, y, z) -> (x, z, -y); null
 * components stay unconstrained.  Actions: walk, carry{Both,Left,Right},
 * pick{Both,Left,Right}, place{Both,Left,Right}, insert/screw/transfer/lookAround
 * (optionally suffixed Left/Right/Both), sidestep{Left,Right}, turn{Left,Right},
 * wait.  keyframeConstraints' semanticAnnotation.keyframeLabel gives the label;
 * keyframeAnnotations' attach/detach events become IR events (a list of
 * joints gives one event per joint; other events are ignored with a warning).
 * Orientations: 4 numbers = quaternion [w, x, y, z], 3 = Euler degrees
 * (R = Rz·Ry·Rx), all null = none; the last trajectory point's and startPose's
 * rz give the facing.  turnLeft/turnRight without an end facing turn 90°.
 * Semantic errors found after the conversion name the IR path (actions[i]…)
 * at the position of the morphablegraphs value it came from.
 */
#ifndef MC_IR_H
#define MC_IR_H

#include <stddef.h>
#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/geom.h"
#include "runtime/core/skeleton.h"

#define IR_FORMAT_NAME "motionc-ir"
#define IR_VERSION 1

/* Largest input ir_read_file accepts. */
#define IR_MAX_FILE_BYTES (64u << 20)

#define IR_LABEL_START_CONTACT "start_contact"
#define IR_LABEL_CONTACT "contact"
#define IR_LABEL_END_CONTACT "end_contact"

typedef enum {
    IR_WALK,
    IR_CARRY,
    IR_PICK,
    IR_PLACE,
    IR_INSERT,
    IR_SCREW,
    IR_TRANSFER,
    IR_LOOK_AT,
    IR_SIDESTEP,
    IR_TURN,
    IR_WAIT,
    IR_ACTION_KIND_COUNT
} ir_action_kind;

typedef enum { IR_HAND_NONE, IR_HAND_LEFT, IR_HAND_RIGHT, IR_HAND_BOTH } ir_hand;
typedef enum { IR_SIDE_NONE, IR_SIDE_LEFT, IR_SIDE_RIGHT } ir_side;
typedef enum { IR_TRAJECTORY, IR_KEYFRAME } ir_constraint_kind;
typedef enum { IR_EVENT_ATTACH, IR_EVENT_DETACH } ir_event_kind;

/* Where a value was in the JSON text; line 0 = unknown (plans built in code). */
typedef struct {
    int line, col;
} ir_loc;

/* Per-axis constraint mask of a point. */
#define IR_AXIS_X 1u
#define IR_AXIS_Y 2u
#define IR_AXIS_Z 4u
#define IR_AXIS_ALL 7u

typedef struct {
    vec3 p;            /* components outside mask are 0 and meaningless */
    unsigned mask;     /* IR_AXIS_* bits of the constrained components */
    ir_loc loc;
} ir_point;

static inline ir_point ir_point_xyz(vec3 p)
{
    ir_point q = {p, IR_AXIS_ALL, {0, 0}};
    return q;
}
/* A point on the floor path: x and z constrained, height free. */
static inline ir_point ir_point_floor(double x, double z)
{
    ir_point q = {{x, 0, z}, IR_AXIS_X | IR_AXIS_Z, {0, 0}};
    return q;
}

typedef struct {
    ir_point *points;
    size_t npoints;
    int has_end_facing;
    double end_facing_deg;
    ir_loc points_loc, end_facing_loc;
} ir_trajectory;

typedef struct {
    char *label;           /* "contact", "start_contact", "end_contact", … */
    ir_point position;     /* mask 0 = no position (an error in validation) */
    int has_orientation;
    quat orientation;      /* global, unit */
    int has_direction;
    vec3 direction;        /* global, unit */
    int has_time;
    double time_s;         /* from the action's start */
    int has_approach;
    vec3 approach;         /* unit */
    ir_loc label_loc, orientation_loc, direction_loc, time_loc, approach_loc;
} ir_keyframe;

typedef struct {
    ir_constraint_kind kind;
    char *joint;           /* as written */
    int joint_index;       /* -1 until ir_resolve_joints */
    ir_trajectory traj;    /* kind == IR_TRAJECTORY */
    ir_keyframe key;       /* kind == IR_KEYFRAME */
    ir_loc loc, joint_loc;
} ir_constraint;

typedef struct {
    ir_event_kind kind;
    char *label;
    char *joint;
    int joint_index;       /* -1 until ir_resolve_joints */
    char *object;          /* object id; may be NULL */
    ir_loc loc, joint_loc;
} ir_event;

typedef struct {
    char *id;              /* NULL when absent */
    char *name;            /* NULL when absent */
} ir_object_ref;

typedef struct {
    char *file;            /* NULL when absent */
    int line, col;         /* 0 = unknown */
    char *text;            /* the instruction, NULL when absent */
} ir_source;

/* Which params are present. */
#define IR_PARAM_DURATION 1u
#define IR_PARAM_TURNS 2u
#define IR_PARAM_ANGLE 4u
#define IR_PARAM_DISTANCE 8u
#define IR_PARAM_DIRECTION 16u
#define IR_PARAM_LOOK_AT 32u

typedef struct {
    unsigned present;      /* IR_PARAM_* bits */
    double duration_s;
    double turns;
    double angle_deg;
    double distance_cm;
    ir_side direction;
    vec3 look_at;
    ir_loc duration_loc, turns_loc, angle_loc, distance_loc, direction_loc, look_at_loc;
} ir_params;

typedef struct {
    ir_action_kind kind;
    ir_hand hand;
    ir_source source;
    ir_object_ref object, target, tool;
    ir_params params;
    ir_constraint *constraints;
    size_t nconstraints, constraints_cap;
    ir_event *events;
    size_t nevents, events_cap;
    ir_loc loc, hand_loc;
} ir_action;

typedef enum { IR_FROM_CODE, IR_FROM_MOTIONC, IR_FROM_MORPHABLEGRAPHS } ir_origin;

typedef struct {
    char *name;            /* file name for diagnostics; may be NULL */
    ir_origin origin;
    vec3 start_position;   /* floor point under the hips */
    double start_facing_deg;
    ir_loc start_loc;
    ir_action *actions;
    size_t nactions, actions_cap;
} ir_plan;

/* ---- names */
const char *ir_action_name(ir_action_kind k);          /* "walk", …; "?" when out of range */
int ir_action_from_name(const char *name);              /* kind or -1 */
const char *ir_hand_name(ir_hand h);                    /* "none" "left" "right" "both" */
const char *ir_side_name(ir_side s);                    /* "none" "left" "right" */
const char *ir_event_name(ir_event_kind k);             /* "attach" "detach" */
/* The default model's hand joint ("Hand_L" / "Hand_R"); NULL for none/both. */
const char *ir_hand_joint(ir_hand h);

/* ---- building plans in code (the compiler's lowering).  Returned element
 * pointers stay valid until the next add to the same array.  Strings are
 * copied.  Every function returns NULL / -1 only on allocation failure. */
void ir_plan_init(ir_plan *p, const char *name);
void ir_free(ir_plan *p);
ir_action *ir_add_action(ir_plan *p, ir_action_kind kind);
int ir_set_source(ir_action *a, const char *file, int line, int col, const char *text);
int ir_set_object_ref(ir_object_ref *r, const char *id, const char *name);
ir_constraint *ir_add_trajectory(ir_action *a, const char *joint, const ir_point *points, size_t npoints);
ir_constraint *ir_add_keyframe(ir_action *a, const char *joint, const char *label, ir_point position);
ir_event *ir_add_event(ir_action *a, ir_event_kind kind, const char *label, const char *joint,
                       const char *object);

/* ---- reading.  Both formats (motionc-ir, morphablegraphs) are detected from
 * the text.  Structural errors ("expected an array of 3 numbers") and all of
 * ir_validate's errors are reported as
 *     plan.json:14:9: error: actions[2].constraints[0].position: expected an array of 3 numbers
 * On success *out owns a valid plan (0); on failure *out is empty (-1). */
int ir_parse(const char *name, const char *text, size_t len, ir_plan *out, diag_sink *d);
int ir_read_file(const char *path, ir_plan *out, diag_sink *d);

/* Semantic checks of a plan (also for plans built in code): NaN/Inf or absurd
 * values, empty trajectories, keyframes without a position, a hand missing
 * where the action needs one, contradictory constraints (same joint and label
 * with different positions or times, orientation and direction together, two
 * trajectories on one joint), negative durations/distances, keyframe times out
 * of label order, events at unknown labels.  Reports every error; 0 or -1.
 * Positions come from the locs; for plans built in code (loc line 0) from the
 * action's source instruction. */
int ir_validate(const ir_plan *p, diag_sink *d);

/* Resolves every constraint's and event's joint name in the skeleton (directly,
 * or through the alias table), setting joint_index.  Reports every unknown
 * joint; 0 or -1. */
int ir_resolve_joints(ir_plan *p, const skeleton *s, diag_sink *d);
/* One name: the skeleton's index for it (direct or through the aliases), or -1. */
int ir_joint_lookup(const skeleton *s, const char *name);

/* ---- writing (deterministic, see the format above).  ir_write returns -1 on
 * a stream error; ir_write_file writes atomically ("-" = stdout). */
int ir_write(const ir_plan *p, FILE *out);
int ir_write_file(const ir_plan *p, const char *path, diag_sink *d);

#endif
