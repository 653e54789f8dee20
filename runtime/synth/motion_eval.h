/* motion_eval.h — quality figures of a motion (`motionc eval`, the runtime's benchmark).
 *
 * Everything is measured on the BVH itself by forward kinematics, in cm and
 * seconds, so synthesised motion and the training capture are judged alike:
 *   - planted-foot slide: per foot joint, the mean horizontal speed over the
 *     frame pairs where the joint stays within MEVAL_PLANT_BAND_CM of its own
 *     lowest height in the clip (cm/s);
 *   - ground contact: per frame the lowest foot point (foot and toe joints and
 *     their End Sites) against the floor y = 0: the deepest penetration and the
 *     median float (height above the floor, 0 when touching or below);
 *   - accelerations: per joint the magnitude of the second difference of its
 *     global position (cm/s^2), max and 99th percentile; a frame's acceleration
 *     is the largest over its joints, and a spike is a frame above
 *     median + MEVAL_SPIKE_MADS robust deviations (1.4826 MAD, at least
 *     MEVAL_SPIKE_SIGMA_FLOOR so a uniform motion's rounding noise is no
 *     spike) of the clip's own frame accelerations — the seams of badly
 *     joined primitives (captured walks stay below 6 deviations);
 *   - joint limits (meval_limits): per joint the frames beyond ik.h's ranges;
 *   - with a sidecar: per action its frames and duration, per constraint
 *     the error recomputed from the motion (the sidecar's own figure beside
 *     it), and per seam (the first frame of every primitive but the first)
 *     the largest frame acceleration within one frame of it, in robust
 *     deviations from the clip's median — and, given the model, against the
 *     model's own accelerations of the two primitives (meval_model_seams).
 * Feet and hands are found by joint names (runtime/core/body.h). */
#ifndef MC_MOTION_EVAL_H
#define MC_MOTION_EVAL_H

#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/motion_diff.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/model.h"
#include "runtime/synth/sidecar.h"

#define MEVAL_PLANT_BAND_CM 1.0
#define MEVAL_SPIKE_MADS 10.0
#define MEVAL_SPIKE_SIGMA_FLOOR 10.0 /* cm/s^2 */
#define MEVAL_MAX_FEET 4 /* foot and toes, per side */
#define MEVAL_MAX_SPIKES_LISTED 32
#define MEVAL_LIMIT_TOL_DEG 1.0

typedef struct {
    int joint;
    char name[SKEL_NAME_MAX];
    int is_toe;
    double lowest_cm;      /* lowest height over the clip */
    int planted_pairs;     /* frame pairs (f, f+1) both within the band */
    double slide_cm_s;     /* mean horizontal speed over those pairs; 0 when none */
} meval_foot;

typedef struct {
    char name[SKEL_NAME_MAX];
    double max_cm_s2, p99_cm_s2;
    int max_frame;
} meval_joint_acc;

typedef struct {
    const sidecar_constraint *src; /* in the sidecar given to meval_run */
    int joint;                     /* in the skeleton */
    vec3 achieved;                 /* recomputed, cm */
    double error_cm;               /* recomputed, over the constrained components */
} meval_constraint;

typedef struct {
    int frame;             /* first frame of the primitive after the join */
    double acc_cm_s2;      /* largest frame acceleration over frame-1 .. frame+1 */
    double deviations;     /* (acc - median) / sigma of the clip's frame accelerations */
    double model_cm_s2;    /* meval_model_seams: the model's own for the two primitives, NAN when unknown */
    double vs_model;       /* acc / model_cm_s2, NAN when unknown */
} meval_seam;

typedef struct {
    const sidecar_action *src;
    double duration_s;
    meval_constraint *constraints; /* [src->nconstraints] */
} meval_action;

typedef struct {
    char name[SKEL_NAME_MAX];
    int frames;          /* frames with a coordinate beyond its range by more than MEVAL_LIMIT_TOL_DEG */
    double worst_deg;    /* largest excess over the range */
    int worst_frame;
    int worst_axis;      /* 0 twist, 1 flex, 2 side swing (ik.h) */
} meval_limit;

typedef struct {
    int nframes;
    double fps;
    /* feet */
    int nfeet;
    meval_foot feet[MEVAL_MAX_FEET];
    double slide_cm_s;        /* mean over the ankle joints (not toes); NAN without feet */
    /* ground */
    double lowest_cm;         /* lowest foot point over the clip */
    double max_penetration_cm;
    double median_float_cm;
    /* accelerations (need >= 3 frames, otherwise njoints_acc = 0) */
    int njoints_acc;
    meval_joint_acc *acc;
    double *frame_acc;        /* [nframes]: largest joint acceleration per frame, 0 at both ends; NULL below 3 frames */
    double frame_acc_median, frame_acc_sigma, frame_acc_max, spike_threshold;
    int max_acc_frame;
    int nspikes;
    int spikes[MEVAL_MAX_SPIKES_LISTED]; /* the first spike frames */
    /* sidecar (nactions = 0 without one) */
    size_t nactions;
    meval_action *actions;
    double max_constraint_error_cm;
    int nseams;
    meval_seam *seams;
    double max_seam_deviations; /* NAN without seams */
    int has_model;            /* meval_model_seams ran */
    int seams_above_model;    /* seams whose acceleration exceeds the model's own */
    double max_vs_model;      /* NAN when no seam has a model reference */
    /* joint limits (meval_limits; has_limits = 0 without) */
    int has_limits;
    int nlimits;
    meval_limit *limits;      /* the joints with a limit-table entry, skeleton order */
    int limit_frames;         /* frames with any violation */
} meval_report;

/* Evaluates a motion; sc may be NULL.  Errors (-1, one diagnostic naming
 * file): no frames, a sidecar whose frames or joints do not fit the motion,
 * out of memory.  The report refers into sc, which must outlive it. */
int meval_run(const char *file, const skeleton *s, const motion *m, const sidecar *sc, meval_report *r,
              diag_sink *d);
void meval_free(meval_report *r);

/* Joint-limit violations against ik.h's limit table, for the joints it names
 * (the hips and joints above them excepted: their rotation is the body's
 * heading).  The limits are relative to a standing reference pose: frame 0
 * of ref_m (skeleton ref_s, joints matched by name) — the motion itself when
 * it starts standing.  Call after meval_run.  -1 with a diagnostic naming ref_file: a joint missing
 * from the reference, a skeleton the limits cannot be set up on, or out of
 * memory. */
int meval_limits(meval_report *r, const skeleton *s, const motion *m, const char *ref_file, const skeleton *ref_s,
                 const motion *ref_m, diag_sink *d);

/* meval_limits against the model's standing pose (model_standing_pose), the
 * reference synthesis limits its IK by.  -1 with a diagnostic naming
 * model_file for a model without a start primitive. */
int meval_model_limits(meval_report *r, const motion_model *model, const char *model_file, const skeleton *s,
                       const motion *m, diag_sink *d);

/* Seams judged against the model's own accelerations: for each join, the
 * largest frame acceleration the two adjoining captured primitives show when
 * decoded from the model (each GMM component's mean and MEVAL_MODEL_SAMPLES
 * seeded typical samples; composed primitives have none, so the other side
 * decides, and a join of two composed ones keeps only the clip's measure).
 * A seam above that is a spike the data itself does not have.  Call after
 * meval_run with the sidecar; the model must be the one the motion was made
 * with (same skeleton).  -1 with a diagnostic naming model_file otherwise. */
#define MEVAL_MODEL_SAMPLES 8
int meval_model_seams(meval_report *r, const motion_model *m, const char *model_file, const skeleton *s,
                      const sidecar *sc, diag_sink *d);

/* The sidecar's timing as spans for mdiff_compare_timing: per action in order
 * "#INDEX KIND[ HAND]" over its frames, then its labels ("#INDEX KIND: LABEL")
 * and events ("#INDEX KIND: attach JOINT") at their frames.  *spans is
 * malloc'd (free it); -1 when out of memory. */
int meval_timing_spans(const sidecar *sc, mdiff_span **spans, int *n);

void meval_print_text(FILE *out, const meval_report *r);
void meval_print_json(FILE *out, const meval_report *r);

#endif
