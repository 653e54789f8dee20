/* model.h — the runtime view of a statistical motion model (D2.2.3 section 2.1).
 *
 * A model holds the target skeleton, the frame rate (30 fps) and one motion
 * primitive per graph node ("walk_leftStance", "pickRight_reach", ...).  A
 * primitive maps a latent vector x to a motion clip:
 *
 *   frame parameters   p(u) = [hips translation (m, x y z); one unit quaternion
 *                      (w x y z) per skeleton joint, in joint order]: ndims =
 *                      3 + 4 * njoints values per canonical frame u.
 *   spatial part       x[0 .. nspatial): PCA coordinates of the ncoefs × ndims
 *                      cubic B-spline coefficients (row per basis function) of
 *                      p over the canonical timeline u in [0, nframes - 1]:
 *                          C = spatial_mean + spatial_comp^T x[0 .. nspatial).
 *                      The PCA ran on coefficients weighted per dimension (cm of
 *                      joint displacement, train.h), so the rows of spatial_comp
 *                      are orthonormal in that metric, not in parameter units.
 *   temporal part      x[nspatial .. dim): PCA coordinates of the ntcoefs
 *                      B-spline coefficients of the Z-transformed warp, SCALED
 *                      by temporal_scale (latent = temporal_scale * PCA
 *                      coordinate, so that both parts have the same mean
 *                      variance per dimension and the GMM's covariance is not
 *                      dominated by either).  The warp t(u) maps canonical frame
 *                      u to the clip's own frame; z(u) = log(t(u) - t(u - 1))
 *                      for u = 1 .. nframes - 1 is what the spline fits, so any
 *                      coefficients give a strictly increasing warp, and
 *                      t(nframes - 1) is the clip's duration in frames.
 *   labels             semantic labels (contact, left_contact, ...) at
 *                      canonical times; decoding maps them through the warp.
 *
 * The GMM is the density of x over the training clips (dim = nspatial +
 * ntemporal); its cluster tree (nested k-means over samples of the GMM, the
 * seed's Algorithm 1) accelerates searches in latent space.
 *
 * Decoding uses a model_decoder (the B-spline workspaces and scratch; one per
 * thread) and writes into caller-owned motions. */
#ifndef MC_MODEL_H
#define MC_MODEL_H

#include <stddef.h>

#include "runtime/core/cluster_tree.h"
#include "runtime/core/diag.h"
#include "runtime/core/gmm.h"
#include "runtime/core/skeleton.h"

#define MODEL_NAME_MAX 64
#define MODEL_MAX_LABELS 8
#define MODEL_FPS 30.0
/* Bounds on the warp increments at decode (clip frames per canonical frame;
 * training puts 2 canonical frames on a reference frame, so typical rates
 * are 0.5 .. 1): latent vectors far outside the training data could otherwise
 * explode or freeze time. */
#define MODEL_WARP_MIN_RATE 0.2
#define MODEL_WARP_MAX_RATE 5.0

typedef enum { MODEL_PRIM_START, MODEL_PRIM_STANDARD, MODEL_PRIM_END } model_prim_type;
const char *model_prim_type_name(model_prim_type t); /* "start", "standard", "end" */

typedef struct {
    char name[MODEL_NAME_MAX]; /* "contact", "left_contact", ... */
    double time;               /* canonical frame, in [0, nframes - 1] */
} model_label;

/* What training measured; the runtime uses the medians and the envelope, the
 * rest is reported by `motionc model-info` (the seed's Table 1). */
typedef struct {
    int nsamples;             /* training clips */
    int gmm_k;                /* Gaussians kept (chosen by AIC) */
    double aic, bic;          /* of the chosen GMM on the training latents */
    double mean_loglik;       /* average log-likelihood of the training latents */
    double loglik_p5;         /* their 5th percentile: the floor of an optimised step's (synth) */
    double median_step_cm;    /* hips displacement on the floor, first → last frame */
    double median_heading_deg;/* signed facing change (+ = to the left) */
    double median_frames;     /* median clip length in frames at the model fps */
    /* Hand contact envelope (reaches): box of the contact positions relative to
     * the hips' floor point at the first frame, in its facing (x left, y up, z
     * forward), cm; ncontacts = 0 when the primitive has no contact. */
    int ncontacts;
    vec3 contact_min_cm, contact_max_cm;
} model_stats;

typedef struct {
    char name[MODEL_NAME_MAX];      /* action "_" primitive, e.g. "walk_leftStance" */
    char action[MODEL_NAME_MAX];    /* "walk", "pickRight", ... */
    char primitive[MODEL_NAME_MAX]; /* "leftStance", "reach", ... */
    model_prim_type type;
    int nframes;   /* canonical frame count (the reference clip's, or finer), >= 2 */
    int ndims;     /* 3 + 4 * njoints */
    int ncoefs;    /* spatial B-spline basis functions, 4 .. nframes */
    int nspatial;  /* spatial PCA components */
    double *spatial_mean; /* [ncoefs * ndims] */
    double *spatial_comp; /* [nspatial * ncoefs * ndims] rows (see the file comment) */
    int ntcoefs;   /* temporal B-spline basis functions over u in [1, nframes - 1] */
    int ntemporal; /* temporal PCA components (may be 0: all clips had the same warp) */
    double *temporal_mean; /* [ntcoefs] */
    double *temporal_comp; /* [ntemporal * ntcoefs] */
    double temporal_scale; /* > 0, see the file comment */
    int nlabels;
    model_label labels[MODEL_MAX_LABELS];
    gmm density;   /* d = nspatial + ntemporal */
    cluster_tree tree; /* over samples of the GMM (cluster_tree.h) */
    model_stats stats;
} model_primitive;

typedef struct {
    int from, to; /* primitive indices */
} model_edge;

typedef struct {
    skeleton skel;   /* the target skeleton, centimetres */
    double fps;      /* MODEL_FPS */
    int root_joint;  /* the joint whose translation is the decoded hips translation */
    int nprims;
    model_primitive *prims;
    int nedges;
    model_edge *edges; /* sorted by (from, to) */
} motion_model;

static inline int model_latent_dim(const model_primitive *p) { return p->nspatial + p->ntemporal; }

void model_init(motion_model *m);
void model_free(motion_model *m);
/* Allocates the basis and mean arrays of a primitive from its counts (ncoefs,
 * ndims, nspatial, ntcoefs, ntemporal, set by the caller); density and tree
 * are zeroed (gmm_alloc / cluster_tree_alloc fill them). */
int model_prim_alloc(model_primitive *p, diag_sink *d);
void model_prim_free(model_primitive *p);

/* Index of a primitive by full name ("walk_leftStance"), or -1. */
int model_find(const motion_model *m, const char *name);
/* Consistency of a loaded or trained model (counts, finite values, GMM
 * factors, tree structure, edges); errors name file. */
int model_validate(const motion_model *m, const char *file, diag_sink *d);

/* ---- decoding */
typedef struct model_decoder model_decoder;

model_decoder *model_decoder_create(const motion_model *m, diag_sink *d);
void model_decoder_destroy(model_decoder *dec);

/* Frames the clip of latent x (model_latent_dim values) has at the model fps. */
int model_decode_nframes(model_decoder *dec, int prim, const double *x);
/* Writes the clip of x into frames [first, first + n) of out (n from
 * model_decode_nframes; out has the skeleton's joints and at least first + n
 * frames): joints other than root_joint get their rest offsets, quaternions are
 * normalised and kept on the hemisphere of the previous frame.  label_frames
 * (may be NULL) receives, per primitive label, its frame relative to first.
 * Returns n, or -1 when out is too small. */
int model_decode(model_decoder *dec, int prim, const double *x, motion *out, int first, int *label_frames);

/* The canonical frame parameters (nframes × ndims) of x's spatial part, before
 * time warping: what training fitted (tests measure reconstruction with it). */
void model_decode_canonical(model_decoder *dec, int prim, const double *x, double *params);
/* Converts canonical frame parameters (one frame, ndims values) to a pose. */
void model_params_to_pose(const motion_model *m, const double *params, vec3 *trans, quat *rot);

/* The model's standing pose (local translations and rotations): the first
 * frame, at its GMM's first mean, of the start primitive with the most
 * training clips — reaches and walks start from a relaxed stance.  The reference of the joint limits (ik.h) and of the
 * mirror (mirror.h).  -1 when the model has no start primitive or on
 * allocation failure. */
int model_standing_pose(const motion_model *m, model_decoder *dec, vec3 *trans, quat *rot);

#endif
