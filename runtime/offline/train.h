/* train.h — building a motion model from motion capture (D2.2.3 section 2.1),
 * fully automatically, from a training manifest.
 *
 * Manifest format (text; '#' starts a comment; one directive per line, words
 * separated by blanks; paths without a leading '/' are relative to the data
 * root for data and to the manifest's directory for maps and the data root):
 *
 *   data_root DIR            the capture folder (overridden by --mocap)
 *   target FILE.bvh          the target skeleton (its frame 0 is the reference pose
 *                            for retargeting); every clip is retargeted onto it
 *   fps 30                   model frame rate (clips are resampled to it)
 *   max_samples N            at most N clips per primitive (evenly thinned, in
 *                            file order), keeping training time bounded
 *   min_samples N            primitives with fewer clips are left out (reported)
 *   spatial_tolerance_cm E   B-spline basis count: the smallest whose RMS fit error
 *                            is <= E: displacement of the joints and end sites
 *                            (cm, weighted parameters, see below; default 0.3)
 *   temporal_tolerance E     ... and timing error of the warp the fitted log
 *                            increments add up to, as a fraction of the clip's
 *                            duration (default 0.03)
 *   variance F               FPCA kept variance fraction (0.95): at least F, and
 *   recon_tolerance_cm E     more spatial components while the training clips'
 *                            reconstruction has a mean joint-position error > E
 *                            (default 1.5; a subset of 64 clips is measured)
 *   recon_tolerance_time E   more temporal components while their decoded warps'
 *                            RMS timing error is > E of the duration (default 0.05)
 *   gmm_kmax K               GMM sizes tried, 1 .. K (chosen by AIC; BIC reported)
 *   seed S                   seed of every random choice (EM, tree samples)
 *   action NAME RULE [PARAM=VALUE ...]
 *                            an elementary action and its segmentation rule:
 *                            "walk" (steps → NAME_leftStance, ...) or "reach"
 *                            (hand events → NAME+Hand_reach / _retrieve with Hand
 *                            Right, Left or Both, e.g. pickRight_reach); PARAMs
 *                            override segment.h parameters: turn_deg,
 *                            lateral_min_deg, reach_enter_cm, reach_leave_cm,
 *                            contact_height_on_cm, contact_height_off_cm
 *   source NAME              starts a source; the lines below belong to it:
 *     format bvh|amc
 *     files GLOB             data files (repeatable; matches sorted by name)
 *     asf PATTERN            amc only: the ASF per file; {N} is the N-th '_'
 *                            separated field of the file's base name, e.g.
 *                            hdm05/asf/HDM_{2}.asf for HDM_bd_grabHighR_001_120.amc
 *     unit_cm U              centimetres per file unit (0: the file's own; BVH: 1)
 *     fps F                  amc only: capture rate (AMC does not store it)
 *     drop_first N           frames dropped at the start (CMU frame 0 is a T-pose)
 *     map FILE               joint map onto the target (unless the clip already
 *                            has the target's skeleton)
 *     action NAME            the elementary action the source's clips perform
 *
 * Pipeline per clip: load → retarget onto the target → resample → segment.
 * Per primitive: root normalisation (first frame's hips floor point at the
 * origin, facing +Z) → banded DTW on the positions of the segmentation body
 * joints to the reference clip (the one with the least mean DTW cost per path
 * step to the others, chosen among at most TRAIN_REFERENCE_CANDIDATES evenly
 * spread clips), on a canonical timeline of 2 frames per reference frame (DTW
 * of the clips at the same resolution) → warp made strictly increasing and
 * stretched onto the whole clip → frame parameters (model.h) interpolated at
 * the warp, each joint's quaternion track continuous in time and on the
 * reference's hemisphere, weighted so that squared differences approximate the
 * mean squared displacement (cm^2) of the joints and end sites (hips
 * translation x 100; a joint's quaternion x 2 x the RMS lever arm of the
 * points it moves) → B-spline fit per dimension (basis count from the error
 * curve, reported) → the coefficient variations that would move a planted foot
 * (ankle or ball, in the canonical frames where most clips have it within 1 cm
 * of its lowest height; linearised at the mean) projected out, so that no
 * latent makes planted feet slide → spatial FPCA in the weighted space (the
 * model stores unweighted bases); temporal FPCA of the Z-transformed warps, whose coefficients
 * are shifted so that decoded clips keep their durations (the spline and the
 * PCA smooth the log increments, which by Jensen's inequality shortens them)
 * → GMM by EM with K by AIC → cluster tree on 1000 GMM samples → labels (mean
 * canonical time of each label most clips have) and statistics.
 * Graph: walk steps chain when the planted foot carries over (begin → steps →
 * end, side steps with themselves, back steps with back steps); a reach goes
 * to its retrieve; any end primitive (standing) goes to any start primitive.
 * Deterministic: primitives are trained independently (on `threads` threads)
 * and stored in a fixed order (action, hand, primitive). */
#ifndef MC_TRAIN_H
#define MC_TRAIN_H

#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/synth/model.h"

#define TRAIN_REFERENCE_CANDIDATES 24
#define TRAIN_MAX_CURVE 48 /* basis counts tried for the error curve */

typedef struct train_manifest train_manifest;

/* mocap_root (may be NULL) overrides the manifest's data_root. */
int train_manifest_read(const char *path, const char *mocap_root, train_manifest **out, diag_sink *d);
void train_manifest_free(train_manifest *mf);

typedef struct {
    FILE *progress; /* one-line progress (e.g. stderr on a terminal), or NULL */
    FILE *report;   /* the training report (clips per primitive, curves, Table 1), or NULL */
    int threads;    /* 1 or 2 worker threads for the per-primitive work */
} train_options;

/* What training measured per primitive (also printed to options.report). */
typedef struct {
    char name[MODEL_NAME_MAX];
    int nclips;          /* segments found */
    int nsamples;        /* used (after max_samples) */
    int ncoefs, ntcoefs; /* chosen basis counts */
    int ncurve;
    int curve_coefs[TRAIN_MAX_CURVE];
    double curve_rms[TRAIN_MAX_CURVE]; /* spatial fit RMS displacement (cm) per basis count */
    int nspatial, ntemporal;
    int gmm_k;
    double aic, bic, mean_loglik;
    double recon_error_cm; /* mean joint-position error (FK) of all the training clips
                              reconstructed from their spatial FPCA coordinates, canonical time */
    int trained;           /* 0: left out (too few clips) */
} train_prim_report;

typedef struct {
    int nfiles, nframes;
    int nprims;
    train_prim_report *prims;
} train_report;

void train_report_free(train_report *r);

/* Runs the pipeline; out receives the model (model_free it), rep (may be NULL) the
 * measurements.  Fails with a diagnostic naming the file for bad data. */
int train_run(const train_manifest *mf, const train_options *o, motion_model *out, train_report *rep, diag_sink *d);

/* read manifest → train → model_save(out_path): no model file unless all succeeded. */
int train_model_file(const char *manifest_path, const char *mocap_root, const char *out_path, const train_options *o,
                     train_report *rep, diag_sink *d);

#endif
