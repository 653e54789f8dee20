/* synth_int.h — internals of the synthesis runtime shared by synth.c (graph
 * walk, latent optimisation, assembly) and compose.c (actions composed from
 * captured primitives, IK tracks and procedural layers).  Not a public API. */
#ifndef MC_SYNTH_INT_H
#define MC_SYNTH_INT_H

#include <stdint.h>

#include "runtime/synth/ik.h"
#include "runtime/synth/mirror.h"
#include "runtime/synth/synth.h"
#include "runtime/synth/track.h"

#define MAX_ACTION_PRIMS 8   /* a keyframe action's walk (reach, retrieve, ...) */
#define MAX_KEYS 4           /* keyframe constraints on one primitive */
#define MAX_PRIM_SET 64

enum { SYNTH_TRACK_LEFT, SYNTH_TRACK_RIGHT, SYNTH_TRACK_HEAD, SYNTH_NTRACKS };

/* The output under construction. */
typedef struct {
    vec3 *trans;
    quat *rot;
    int n, cap, nj;
} mbuf;

typedef struct synth_ctx {
    const motion_model *m;
    const synth_options *o;
    diag_sink *d;
    model_decoder *dec;
    struct prim_aux *aux;
    int nj, nd, root;
    double *bone_cm;   /* [nj] 2 x bone length: cm per unit of quaternion difference */
    double *basis;     /* scratch [max ncoefs] */
    double *gmm_scratch;
    motion tmp;        /* one decoded primitive */
    mbuf out;
    /* the state where the output ends */
    vec3 pos;          /* hips floor point (y = floor height) */
    double heading;    /* radians */
    uint64_t problems; /* rng stream per optimisation problem */
    int facing_joints[4]; /* left/right hip, left/right shoulder (-1: use the hips' heading) */
    int nfacing_params, facing_params[64]; /* frame parameters the body facing depends on */
    int nfacing_chain, facing_chain[SKEL_MAX_JOINTS]; /* those joints and the facing joints, parents first */
    unsigned char facing_rot[SKEL_MAX_JOINTS]; /* per chain entry: its global rotation is used */
    synth_stats st;
    /* the model's standing pose (model_standing_pose): the reference of the rig and the mirror */
    vec3 stand_trans[SKEL_MAX_JOINTS];
    quat stand_rot[SKEL_MAX_JOINTS];
    int has_stand;
    ik_rig rig;
    int has_rig;
    /* what was placed, for the foot locking and IK editing after the last action */
    struct placed_prim *placed;
    int nplaced, placed_cap;
    /* composition: effector tracks and layers applied after the foot locking */
    track tracks[SYNTH_NTRACKS];  /* SYNTH_TRACK_LEFT, _RIGHT, _HEAD; joint -1 when the skeleton lacks it */
    struct synth_twist *twists;   /* forearm turns (screwing) */
    int ntwists, twists_cap;
    mirror_map mirror;
    int has_mirror;
    const char *held[2];          /* object id each hand holds (the IR's string), NULL when empty */
    double hold_width;            /* the grasp points' distance when both hands hold one object */
} synth_ctx;

/* A primitive in the output: its first frame, length and label frames. */
typedef struct placed_prim {
    int prim, first, n;
    int mirrored; /* left and right swapped (its foot labels too) */
    int labels[MODEL_MAX_LABELS];
} placed_prim;

static inline vec3 *out_trans(synth_ctx *c, int f) { return c->out.trans + (size_t)f * c->nj; }
static inline quat *out_rot(synth_ctx *c, int f) { return c->out.rot + (size_t)f * c->nj; }

/* A set of model primitives (an action's). */
typedef struct {
    int n;
    int idx[MAX_PRIM_SET];
} prim_set;

/* How a primitive set is turned into the action's motion. */
typedef enum {
    VARIANT_AS_CAPTURED,
    VARIANT_MIRRORED,  /* the other hand's primitives seen in a mirror */
    VARIANT_SYMMETRIC  /* a one-hand primitive with the other arm made its mirror image (both hands) */
} prim_variant;

/* Per action being synthesised: its sidecar entry and where it started. */
typedef struct {
    const ir_action *a;
    const ir_action *next; /* the plan's next action, NULL after the last */
    sidecar_action *sa;
    int first_frame;
} action_run;

/* A latent keyframe term: the joint should be at target on the primitive's label. */
typedef struct {
    int joint;
    ir_point target;
    const char *label;
    int has_time;
    double time_s; /* from the action's start */
} synth_key;

/* Where a primitive should leave the body: hips floor point and facing (radians). */
typedef struct {
    vec3 pos;
    double facing;
    int has_pos;  /* 0: only the facing */
    double sigma; /* of both residuals, cm (facing: SYNTH_FACING_CM_PER_RAD); 0: SYNTH_SIGMA_STEP_CM */
} synth_end;

/* A forearm twist layer: turns about the bone, on top of the IK (screwing). */
typedef struct synth_twist {
    int joint;           /* the joint twisted (a forearm) */
    int first, last;     /* frames */
    double turns;        /* strokes over the frames */
    double amplitude;    /* radians, clamped to the joint's twist range */
} synth_twist;

double synth_now(void);
double synth_wrap_angle(double a);
int synth_reserve(synth_ctx *c, int nframes);
/* One more zeroed element of a growing array, or NULL. */
void *synth_grow(void **items, int *n, int *cap, size_t size);
/* The body facing (radians) of a pose's global positions and rotations. */
double synth_body_facing(const synth_ctx *c, const vec3 *gpos, const quat *grot);
/* Appends n copies of the last frame (a standing start pose first when empty). */
int synth_hold(synth_ctx *c, int n);
int synth_ensure_pose(synth_ctx *c);
/* The IK rig: anatomical frames and joint limits relative to the model's standing pose (model_standing_pose). */
ik_rig *synth_rig(synth_ctx *c);
/* The model's primitives of one action name ("pickRight"). */
void synth_prims_named(const motion_model *m, const char *action, prim_set *s);
/* Records a primitive in the action's sidecar entry. */
int synth_record(synth_ctx *c, action_run *ar, const char *name, int first, sidecar_origin origin, double ll,
                 const char *variant);
/* One step of a graph walk through set from primitive *cur (-1: the start):
 * every successor is optimised against the keys whose label it has (and the
 * end state, SYNTH_SIGMA_STEP_CM, when end is not NULL) and the best is
 * appended as variant; *cur becomes it, labels[] its label frames, *first
 * its first frame.  0, 1 when the set has no successor, -1 on error. */
int synth_step(synth_ctx *c, action_run *ar, const prim_set *set, prim_variant variant, int *cur,
               const synth_key *keys, int nkeys, const synth_end *end, int *first, int *labels);

/* synth_step in two parts: the successors of *cur optimised (the best's
 * index *prim, latent *x malloc'd, its keys' largest miss in cm), and the
 * appending of a solved primitive.  Return values as synth_step's. */
int synth_step_solve(synth_ctx *c, const action_run *ar, const prim_set *set, prim_variant variant, int cur,
                     const synth_key *keys, int nkeys, const synth_end *end, int *prim, double **x, double *miss);
int synth_step_append(synth_ctx *c, action_run *ar, int prim, const double *x, prim_variant variant, int *first,
                      int *labels);

/* Composed actions (compose.c), by the dispatch table of synth.c. */
int compose_check_hand(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
int compose_run_hand(synth_ctx *c, action_run *ar);
int compose_check_transfer(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
int compose_run_transfer(synth_ctx *c, action_run *ar);
int compose_check_look(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
int compose_run_look(synth_ctx *c, action_run *ar);
int compose_check_turn(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
int compose_run_turn(synth_ctx *c, action_run *ar);
/* Steps on the spot to a hips floor point and facing (radians): walks shorter than a captured step. */
int compose_reposition(synth_ctx *c, action_run *ar, vec3 to, double facing);
/* After a trajectory action: the held objects' hands follow the body (carry). */
int compose_hold_layer(synth_ctx *c, action_run *ar);
/* After all actions and the foot locking: tracks by IK, then twist layers. */
int compose_apply(synth_ctx *c);
/* The action's trajectory constraint on the hips, or NULL. */
const ir_constraint *synth_find_trajectory(const synth_ctx *c, const ir_action *a);
/* Checks that an action has no constraint but one hips trajectory, and no events. */
int synth_check_hips_path_only(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
/* Error on an action at the best position known (JSON, else its instruction). */
int synth_action_error(const ir_plan *plan, const ir_action *a, ir_loc loc, diag_sink *d, const char *msg);

#endif
