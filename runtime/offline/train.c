/* train.c — the training pipeline (train.h): clips → primitives → model. */
#include "runtime/offline/train_internal.h"

#include <glob.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/asf.h"
#include "runtime/core/bspline.h"
#include "runtime/core/bvh.h"
#include "runtime/core/retarget.h"
#include "runtime/core/rng.h"
#include "runtime/offline/cluster_tree_build.h"
#include "runtime/offline/dtw.h"
#include "runtime/offline/gmm_fit.h"
#include "runtime/offline/linalg.h"
#include "runtime/offline/pca.h"
#include "runtime/synth/model_store.h"

#define NFEAT (3 * SEG_ROLE_COUNT) /* DTW features: body role joint positions, cm */
/* The slowest a warp may run: this share of its clip's mean rate
 * (dtw_warp_floor_rate).  Over the example plans and the IR benchmark, 0.05
 * left 3 of 292 seams above the model's own accelerations (worst 1.28 x),
 * 0.3 none (0.97 x); 0.4 and 0.5 made the joins of walks with reaches worse
 * again, or the planted feet of a small model slide. */
#define WARP_MIN_RATE_SHARE 0.3
/* Canonical frames per reference frame.  Sampling a clip at the reference's
 * frames drops the detail between them where the clip is slower (the instants a
 * foot lands and stops), and decoding interpolates the canonical curve again:
 * on the default walks, reconstructed training steps slid 9.5 % more than the
 * capture with 1, 5.5 % with 2 (typical decoded warp rates 0.5 .. 1 clip frames
 * per canonical frame stay above MODEL_WARP_MIN_RATE). */
#define CANONICAL_SUBSTEPS 2
#define CURVE_SUBSET 64 /* clips the error curves and the spatial component search use */
/* Planted contact points (held_contacts): a point is planted where it is within
 * PLANT_HEIGHT_CM of its lowest height in the clip, and held in the canonical
 * frames where at least PLANT_FRACTION of the clips have it planted (on the
 * default walks, 0.75 .. 0.85 all bring the reconstructed steps' slide under the
 * capture's; 0.5 leaves frames where the mean foot still moves, 0.95 too few). */
#define PLANT_HEIGHT_CM 1.0
#define PLANT_FRACTION 0.8
#define NCONTACT 4

/* One segment of one clip, root-normalised. */
typedef struct {
    int group;
    int nframes;
    double *params; /* [nframes * ndims] */
    double *feat;   /* [nframes * NFEAT] */
    int nlabels;
    seg_label labels[SEG_MAX_LABELS]; /* frames relative to the segment's first */
    double step_cm, heading_deg;
    int has_contact;
    vec3 contact_cm;
} train_clip;

/* A primitive to train: (action, segmentation primitive, hand). */
typedef struct {
    int action;
    seg_primitive prim;
    seg_hand hand;
    char name[MODEL_NAME_MAX];
    char action_name[TRAIN_ACTION_MAX + 8], primitive[24]; /* name = action_name "_" primitive */
    int nclips;
    int *clips; /* indices into trainer.clips */
} train_group;

typedef struct {
    const train_manifest *mf;
    const train_options *o;
    skeleton target;
    motion target_ref;
    seg_body body;
    int ndims;
    double *weights; /* [ndims] param_weights */
    int nclips, cap;
    train_clip *clips;
    int ngroups;
    train_group *groups;
    int nfiles, nframes;
} trainer;

static void progress(const trainer *t, const char *fmt, const char *a, int i, int n)
{
    FILE *f = t->o ? t->o->progress : NULL;
    if (!f) return;
    fprintf(f, "\r\033[Ktrain: ");
    fprintf(f, fmt, a, i, n);
    fflush(f);
}

/* ------------------------------------------------------------ clips */

static int same_skeleton(const skeleton *a, const skeleton *b)
{
    if (a->njoints != b->njoints) return 0;
    for (int j = 0; j < a->njoints; j++)
        if (strcmp(a->joints[j].name, b->joints[j].name) != 0 || a->joints[j].parent != b->joints[j].parent) return 0;
    return 1;
}

/* The ASF of an AMC file from the source's pattern ({N} = N-th '_' field of the base name). */
static char *asf_for(const trainer *t, const train_source *src, const char *amc_path, diag_sink *d)
{
    const char *base = strrchr(amc_path, '/');
    base = base ? base + 1 : amc_path;
    char out[4096];
    size_t o = 0;
    for (const char *p = src->asf_pattern; *p && o + 1 < sizeof out; p++) {
        if (*p != '{') {
            out[o++] = *p;
            continue;
        }
        char *end;
        long k = strtol(p + 1, &end, 10);
        if (*end != '}' || k < 1) {
            diag_error(d, t->mf->path, src->line, 0, "source %s: bad field reference in asf pattern", src->name);
            return NULL;
        }
        const char *f = base;
        for (long i = 1; i < k && f; i++) {
            f = strchr(f, '_');
            if (f) f++;
        }
        if (!f) {
            diag_error(d, amc_path, 0, 0, "file name has no field %ld for the asf pattern", k);
            return NULL;
        }
        size_t len = strcspn(f, "_.");
        if (o + len >= sizeof out) break;
        memcpy(out + o, f, len);
        o += len;
        p = end;
    }
    out[o] = 0;
    return train_data_path(t->mf, out);
}

static int drop_frames(motion *m, int drop, const char *file, diag_sink *d)
{
    if (drop == 0) return 0;
    if (drop >= m->nframes - 1) return diag_error(d, file, 0, 0, "clip has %d frames, drop_first %d", m->nframes, drop);
    motion out;
    if (motion_init(&out, m->nframes - drop, m->njoints, m->fps)) return diag_error(d, file, 0, 0, "out of memory");
    size_t n = (size_t)out.nframes * m->njoints;
    memcpy(out.trans, m->trans + (size_t)drop * m->njoints, n * sizeof(vec3));
    memcpy(out.rot, m->rot + (size_t)drop * m->njoints, n * sizeof(quat));
    motion_free(m);
    *m = out;
    return 0;
}

/* Loads one file and brings it onto the target skeleton at the model rate. */
static int load_clip(trainer *t, const train_source *src, const joint_map *map, const char *path, motion *out,
                     diag_sink *d)
{
    skeleton s = {0};
    motion m = {0};
    int rc;
    if (src->format == TRAIN_FORMAT_BVH) {
        rc = bvh_read_file(path, &s, &m, d);
        if (!rc && src->unit_cm > 0) s.unit_cm = src->unit_cm;
    } else {
        char *asf = asf_for(t, src, path, d);
        asf_skeleton a;
        memset(&a, 0, sizeof a);
        rc = asf ? asf_read_file(asf, src->unit_cm, &a, d) : -1;
        if (!rc) rc = amc_read_file(path, &a, src->fps > 0 ? src->fps : 120.0, &m, d);
        if (!rc && skel_copy(&s, &a.skel)) rc = diag_error(d, path, 0, 0, "out of memory");
        asf_free(&a);
        free(asf);
    }
    if (!rc) rc = drop_frames(&m, src->drop_first, path, d);
    if (!rc && !same_skeleton(&s, &t->target)) {
        motion r;
        if (!map) rc = diag_error(d, path, 0, 0, "clip is not on the target skeleton and source %s has no map",
                                  src->name);
        else rc = retarget_motion_ref(&s, &m, &t->target, &t->target_ref, map, &r, d);
        if (!rc) {
            motion_free(&m);
            m = r;
        }
    }
    if (!rc && fabs(m.fps - t->mf->fps) > 1e-3 * t->mf->fps) {
        motion r;
        if (motion_resample(&m, t->mf->fps, &r)) rc = diag_error(d, path, 0, 0, "cannot resample to %g fps", t->mf->fps);
        else {
            motion_free(&m);
            m = r;
        }
    }
    m.fps = t->mf->fps;
    skel_free(&s);
    if (rc) {
        motion_free(&m);
        return -1;
    }
    *out = m;
    return 0;
}

static double facing_yaw(const trainer *t, const vec3 *gpos)
{
    const int *j = t->body.joint;
    vec3 lr = vec3_add(vec3_sub(gpos[j[SEG_ROLE_LEFT_HIP]], gpos[j[SEG_ROLE_RIGHT_HIP]]),
                       vec3_sub(gpos[j[SEG_ROLE_LEFT_SHOULDER]], gpos[j[SEG_ROLE_RIGHT_SHOULDER]]));
    vec3 fwd = vec3_cross(lr, vec3_make(0, 1, 0));
    return atan2(fwd.x, fwd.z);
}

/* Writes frame parameters of one pose; quaternions on the hemisphere of prev (NULL: w >= 0). */
static void pose_to_params(const trainer *t, const vec3 *trans, const quat *rot, const double *prev, double *p)
{
    int root = t->body.joint[SEG_ROLE_HIPS];
    p[0] = trans[root].x / 100.0;
    p[1] = trans[root].y / 100.0;
    p[2] = trans[root].z / 100.0;
    for (int j = 0; j < t->target.njoints; j++) {
        quat q = quat_normalize(rot[j]);
        quat ref = prev ? quat_make(prev[3 + 4 * j], prev[4 + 4 * j], prev[5 + 4 * j], prev[6 + 4 * j])
                        : quat_identity();
        q = quat_hemisphere(q, ref);
        double *o = p + 3 + 4 * j;
        o[0] = q.w;
        o[1] = q.x;
        o[2] = q.y;
        o[3] = q.z;
    }
}

static void params_features(const trainer *t, const motion_model *shape, const double *params, vec3 *trans, quat *rot,
                            vec3 *gpos, double *feat)
{
    model_params_to_pose(shape, params, trans, rot);
    fk_pose(&t->target, trans, rot, gpos, NULL);
    for (int r = 0; r < SEG_ROLE_COUNT; r++) {
        vec3 g = gpos[t->body.joint[r]];
        feat[3 * r] = g.x;
        feat[3 * r + 1] = g.y;
        feat[3 * r + 2] = g.z;
    }
}

/* A model shell with just the skeleton, for model_params_to_pose during training. */
static motion_model shape_of(const trainer *t)
{
    motion_model m;
    model_init(&m);
    m.skel = t->target;
    m.root_joint = t->body.joint[SEG_ROLE_HIPS];
    return m;
}

/* Per-dimension weights of the frame parameters under which squared parameter
 * differences approximate the mean squared displacement (cm^2) of the
 * skeleton's points (joints and end sites), so that spline fit errors and PCA
 * variance are in the units of the joint-position error the model is judged
 * by: the hips translation (m) moves every point (x 100); a joint's rotation by
 * a small angle a (its quaternion moves by about a / 2) moves each point below
 * it by a times the point's distance (from the rest pose).  Joints that move no
 * point get the smallest weight of the others (their rotations still decode). */
static int param_weights(const skeleton *s, double *w, diag_sink *d)
{
    int nj = s->njoints;
    vec3 *trans = malloc((size_t)nj * sizeof *trans), *gpos = malloc((size_t)nj * sizeof *gpos);
    quat *rot = malloc((size_t)nj * sizeof *rot);
    double *moved = calloc((size_t)nj, sizeof *moved); /* sum of squared lever arms per joint */
    if (!trans || !gpos || !rot || !moved) {
        free(trans);
        free(gpos);
        free(rot);
        free(moved);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    for (int j = 0; j < nj; j++) {
        trans[j] = s->joints[j].offset;
        rot[j] = quat_identity();
    }
    fk_pose(s, trans, rot, gpos, NULL);
    int npoints = nj;
    for (int k = 0; k < nj; k++) {
        const skel_joint *jk = &s->joints[k];
        for (int a = jk->parent; a >= 0; a = s->joints[a].parent) {
            double r = vec3_dist(gpos[k], gpos[a]);
            moved[a] += r * r;
        }
        if (!jk->has_end_site) continue;
        npoints++;
        vec3 end = vec3_add(gpos[k], jk->end_site);
        for (int a = k; a >= 0; a = s->joints[a].parent) {
            double r = vec3_dist(end, gpos[a]);
            moved[a] += r * r;
        }
    }
    double floor_w = INFINITY;
    for (int j = 0; j < nj; j++) {
        moved[j] = 2 * sqrt(moved[j] / npoints);
        if (moved[j] > 0) floor_w = fmin(floor_w, moved[j]);
    }
    if (!isfinite(floor_w)) floor_w = 1;
    w[0] = w[1] = w[2] = 100.0;
    for (int j = 0; j < nj; j++)
        for (int c = 0; c < 4; c++) w[3 + 4 * j + c] = moved[j] > 0 ? moved[j] : floor_w;
    free(trans);
    free(gpos);
    free(rot);
    free(moved);
    return 0;
}

/* Multiplies (inverse: divides) rows of ndims frame parameters or spline
 * coefficients by the parameter weights. */
static void weigh_rows(const double *w, int ndims, double *rows, size_t nrows, int inverse)
{
    for (size_t r = 0; r < nrows; r++)
        for (int k = 0; k < ndims; k++) {
            double *v = rows + r * ndims + k;
            *v = inverse ? *v / w[k] : *v * w[k];
        }
}

static int find_group(trainer *t, int action, seg_primitive prim, seg_hand hand, diag_sink *d)
{
    for (int g = 0; g < t->ngroups; g++)
        if (t->groups[g].action == action && t->groups[g].prim == prim && t->groups[g].hand == hand) return g;
    train_group *ng = realloc(t->groups, (size_t)(t->ngroups + 1) * sizeof *ng);
    if (!ng) return diag_error(d, NULL, 0, 0, "out of memory");
    t->groups = ng;
    train_group *g = &t->groups[t->ngroups];
    memset(g, 0, sizeof *g);
    g->action = action;
    g->prim = prim;
    g->hand = hand;
    const char *an = t->mf->actions[action].name;
    if (prim == SEG_REACH || prim == SEG_RETRIEVE) {
        static const char *const suffix[SEG_HAND_COUNT] = {"", "Left", "Right", "Both"};
        snprintf(g->action_name, sizeof g->action_name, "%s%s", an, suffix[hand]);
    } else {
        snprintf(g->action_name, sizeof g->action_name, "%s", an);
    }
    snprintf(g->primitive, sizeof g->primitive, "%s", seg_primitive_name(prim));
    snprintf(g->name, sizeof g->name, "%s_%s", g->action_name, g->primitive);
    return t->ngroups++;
}

static int add_segment(trainer *t, const motion *m, const seg_segment *sg, int action, const char *path,
                       diag_sink *d)
{
    int n = sg->last - sg->first + 1;
    if (n < 5) return 0; /* too short to carry a cubic spline per dimension */
    int g = find_group(t, action, sg->primitive, sg->hand, d);
    if (g < 0) return -1;
    if (t->nclips == t->cap) {
        int cap = t->cap ? 2 * t->cap : 256;
        train_clip *nc = realloc(t->clips, (size_t)cap * sizeof *nc);
        if (!nc) return diag_error(d, path, 0, 0, "out of memory");
        t->clips = nc;
        t->cap = cap;
    }
    train_clip *c = &t->clips[t->nclips];
    memset(c, 0, sizeof *c);
    c->group = g;
    c->nframes = n;
    c->params = malloc((size_t)n * t->ndims * sizeof(double));
    c->feat = malloc((size_t)n * NFEAT * sizeof(double));
    int nj = t->target.njoints;
    vec3 *trans = malloc((size_t)nj * sizeof(vec3)), *gpos = malloc((size_t)nj * sizeof(vec3));
    quat *rot = malloc((size_t)nj * sizeof(quat));
    if (!c->params || !c->feat || !trans || !gpos || !rot) {
        free(c->params);
        free(c->feat);
        free(trans);
        free(gpos);
        free(rot);
        return diag_error(d, path, 0, 0, "out of memory");
    }
    /* normalisation: the first frame's hips floor point to the origin, its facing to +Z */
    fk_frame(&t->target, m, sg->first, gpos, NULL);
    int root = t->body.joint[SEG_ROLE_HIPS];
    vec3 origin = vec3_make(gpos[root].x, 0, gpos[root].z);
    quat turn = quat_from_axis_angle(vec3_make(0, 1, 0), -facing_yaw(t, gpos));
    motion_model shape = shape_of(t);
    for (int f = 0; f < n; f++) {
        memcpy(trans, motion_trans(m, sg->first + f), (size_t)nj * sizeof(vec3));
        memcpy(rot, motion_rot(m, sg->first + f), (size_t)nj * sizeof(quat));
        trans[root] = quat_rotate(turn, vec3_sub(trans[root], origin));
        rot[root] = quat_mul(turn, rot[root]);
        double *p = c->params + (size_t)f * t->ndims;
        pose_to_params(t, trans, rot, f ? p - t->ndims : NULL, p);
        params_features(t, &shape, p, trans, rot, gpos, c->feat + (size_t)f * NFEAT);
    }
    free(trans);
    free(gpos);
    free(rot);
    c->nlabels = sg->nlabels;
    for (int i = 0; i < sg->nlabels; i++) {
        c->labels[i] = sg->labels[i];
        c->labels[i].frame -= sg->first;
    }
    c->step_cm = sg->step_length_cm;
    c->heading_deg = sg->heading_change_deg;
    c->has_contact = sg->primitive == SEG_REACH || sg->primitive == SEG_RETRIEVE;
    c->contact_cm = sg->contact_local_cm;
    t->nclips++;
    return 0;
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Every file of a source, sorted by path (duplicates across globs removed). */
static int source_files(const trainer *t, const train_source *src, char ***out, int *count, diag_sink *d)
{
    glob_t gl;
    memset(&gl, 0, sizeof gl);
    int flags = 0;
    for (int k = 0; k < src->nglobs; k++) {
        char *pat = train_data_path(t->mf, src->globs[k]);
        if (!pat) return diag_error(d, NULL, 0, 0, "out of memory");
        int rc = glob(pat, flags, NULL, &gl);
        if (rc == GLOB_NOMATCH) {
            diag_error(d, t->mf->path, src->line, 0, "source %s: no file matches %s", src->name, pat);
            free(pat);
            globfree(&gl);
            return -1;
        }
        free(pat);
        if (rc != 0) {
            globfree(&gl);
            return diag_error(d, t->mf->path, src->line, 0, "source %s: cannot list files", src->name);
        }
        flags = GLOB_APPEND;
    }
    char **files = malloc(gl.gl_pathc * sizeof *files);
    int n = 0;
    for (size_t i = 0; files && i < gl.gl_pathc; i++) files[n++] = strdup(gl.gl_pathv[i]);
    globfree(&gl);
    if (!files) return diag_error(d, NULL, 0, 0, "out of memory");
    qsort(files, (size_t)n, sizeof *files, cmp_str);
    int w = 0;
    for (int i = 0; i < n; i++) {
        if (!files[i]) {
            for (int k = 0; k < n; k++) free(files[k]);
            free(files);
            return diag_error(d, NULL, 0, 0, "out of memory");
        }
        if (w > 0 && strcmp(files[w - 1], files[i]) == 0) free(files[i]);
        else files[w++] = files[i];
    }
    *out = files;
    *count = w;
    return 0;
}

static int load_sources(trainer *t, diag_sink *d)
{
    const train_manifest *mf = t->mf;
    for (int si = 0; si < mf->nsources; si++) {
        const train_source *src = &mf->sources[si];
        const train_action *act = &mf->actions[src->action];
        joint_map map;
        memset(&map, 0, sizeof map);
        if (src->map_path && joint_map_read_file(src->map_path, &map, d)) return -1;
        char **files = NULL;
        int nfiles = 0;
        int rc = source_files(t, src, &files, &nfiles, d);
        for (int i = 0; !rc && i < nfiles; i++) {
            progress(t, "loading %s (%d/%d)", src->name, i + 1, nfiles);
            motion m;
            rc = load_clip(t, src, src->map_path ? &map : NULL, files[i], &m, d);
            if (rc) break;
            seg_result res;
            int what = act->rule == TRAIN_RULE_WALK ? SEG_WALK : SEG_REACHES;
            rc = seg_clip(&t->target, &m, &t->body, &act->params, what, &res, files[i], d);
            if (!rc) {
                for (int k = 0; !rc && k < res.nsegments; k++)
                    rc = add_segment(t, &m, &res.segments[k], src->action, files[i], d);
                seg_result_free(&res);
            }
            t->nfiles++;
            t->nframes += m.nframes;
            motion_free(&m);
        }
        for (int i = 0; i < nfiles; i++) free(files[i]);
        free(files);
        joint_map_free(&map);
        if (rc) return -1;
    }
    return 0;
}

/* ------------------------------------------------------------ one primitive */

typedef struct {
    const trainer *t;
    const train_group *g;
    model_primitive *out;
    train_prim_report *rep;
    diag_sink d;
    int rc;
} group_job;

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Linear interpolation of rows of a (n × dims) at fractional row x. */
static void interp_rows(const double *a, int n, int dims, double x, double *out)
{
    if (x <= 0) x = 0;
    if (x >= n - 1) x = n - 1;
    int i = (int)floor(x);
    if (i >= n - 1) i = n - 2;
    double f = x - i;
    const double *r0 = a + (size_t)i * dims, *r1 = r0 + dims;
    for (int k = 0; k < dims; k++) out[k] = (1 - f) * r0[k] + f * r1[k];
}

/* Mean DTW cost per path step between two clips' features. */
static int dtw_distance(const train_clip *a, const train_clip *b, double *out, diag_sink *d)
{
    dtw_result r;
    if (dtw_align(a->feat, a->nframes, b->feat, b->nframes, NFEAT, NULL, &r, d)) return -1;
    *out = r.cost / r.length;
    dtw_result_free(&r);
    return 0;
}

/* Fit error of a spline basis with c coefficients over `count` data sets: the
 * RMS over samples of the error vector's norm (with weighted frame parameters,
 * the RMS displacement of the skeleton's points in cm).  With `timing` the data
 * are the log increments of warps (dims 1) and the error is that of the warps
 * they add up to, as a fraction of the clip's duration, each warp kept at its
 * duration (keep_durations): DTW leaves the increments noisy, and how finely
 * the canonical timeline is sampled changes that noise but not the timing it
 * encodes; relative timing errors are speed errors, whatever the clip's length. */
static int fit_rms(int c, double t0, double t1, int nsamples, const double *const *data, int count, int dims,
                   int timing, double *rms, diag_sink *d)
{
    bspline *b = bspline_create(c, t0, t1, d);
    if (!b) return -1;
    bspline_grid grid;
    memset(&grid, 0, sizeof grid);
    int rc = bspline_grid_init_uniform(&grid, b, nsamples, d);
    double *coefs = malloc((size_t)c * dims * sizeof(double));
    double *rec = malloc((size_t)nsamples * dims * sizeof(double));
    double sum = 0;
    if (!rc && (!coefs || !rec)) rc = diag_error(d, NULL, 0, 0, "out of memory");
    for (int i = 0; !rc && i < count; i++) {
        rc = bspline_grid_fit(&grid, data[i], dims, coefs, d);
        if (rc) break;
        bspline_grid_eval(&grid, coefs, dims, rec);
        if (!timing) {
            for (size_t k = 0; k < (size_t)nsamples * dims; k++) sum += (rec[k] - data[i][k]) * (rec[k] - data[i][k]);
            continue;
        }
        double duration = 0, fitted = 0, w = 0, wf = 0;
        for (int k = 0; k < nsamples; k++) {
            duration += exp(data[i][k]);
            fitted += exp(rec[k]);
        }
        for (int k = 0; k < nsamples; k++) {
            w += exp(data[i][k]);
            wf += exp(rec[k]) * duration / fitted;
            sum += (wf - w) * (wf - w) / (duration * duration);
        }
    }
    bspline_grid_free(&grid);
    free(coefs);
    free(rec);
    bspline_destroy(b);
    *rms = sqrt(sum / ((double)count * nsamples));
    return rc;
}

/* Smallest basis count in [4, cmax] with RMS <= tol (else cmax); records the curve if asked. */
static int choose_basis(double t0, double t1, int nsamples, const double *const *data, int count, int dims,
                        int timing, double tol, int *chosen, train_prim_report *curve, diag_sink *d)
{
    int cmax = nsamples < 4 + TRAIN_MAX_CURVE - 1 ? nsamples : 4 + TRAIN_MAX_CURVE - 1;
    *chosen = cmax;
    for (int c = 4; c <= cmax; c++) {
        double rms;
        if (fit_rms(c, t0, t1, nsamples, data, count, dims, timing, &rms, d)) return -1;
        if (curve) {
            curve->curve_coefs[curve->ncurve] = c;
            curve->curve_rms[curve->ncurve++] = rms;
        }
        if (rms <= tol) {
            *chosen = c;
            return 0;
        }
    }
    return 0;
}

/* Least-squares spline coefficients of every data set: out is count × (c * dims). */
static int fit_all(int c, double t0, double t1, int nsamples, const double *const *data, int count, int dims,
                   double *out, diag_sink *d)
{
    bspline *b = bspline_create(c, t0, t1, d);
    if (!b) return -1;
    bspline_grid grid;
    memset(&grid, 0, sizeof grid);
    int rc = bspline_grid_init_uniform(&grid, b, nsamples, d);
    for (int i = 0; !rc && i < count; i++) rc = bspline_grid_fit(&grid, data[i], dims, out + (size_t)i * c * dims, d);
    bspline_grid_free(&grid);
    bspline_destroy(b);
    return rc;
}

/* Canonical time at which a warp (canonical → clip frame) reaches clip frame f. */
static double inverse_warp(const double *w, int n, double f)
{
    if (f <= w[0]) return 0;
    for (int u = 1; u < n; u++)
        if (w[u] >= f) return u - 1 + (f - w[u - 1]) / (w[u] - w[u - 1]);
    return n - 1;
}

typedef struct {
    int n, N, ndims, ncoefs, ntcoefs;
    const train_clip **clips;
    double *warp;    /* [n * N] canonical → clip frame */
    double *aligned; /* [n * N * ndims] */
    double *z;       /* [n * (N - 1)] Z-transformed warp increments */
    double *scoef;   /* [n * ncoefs * ndims] */
    double *tcoef;   /* [n * ntcoefs] */
    double *latent;  /* [n * dim] */
    const double **rows;
    pca_model sp, tp;
    gmm density;
    cluster_tree tree;
} group_data;

static void group_data_free(group_data *gd)
{
    free(gd->clips);
    free(gd->warp);
    free(gd->aligned);
    free(gd->z);
    free(gd->scoef);
    free(gd->tcoef);
    free(gd->latent);
    free(gd->rows);
    pca_free(&gd->sp);
    pca_free(&gd->tp);
    gmm_free(&gd->density);
    cluster_tree_free(&gd->tree);
}

/* The spline of a Z-transformed warp smooths the log increments, and by Jensen's
 * inequality the warp it encodes is shorter than the clip; truncating the
 * temporal PCA drops more of that jitter.  Shifting coefficients by a constant
 * (the basis sums to one) scales every increment alike, so: without tp, each
 * clip's coefficients are shifted to give back its duration; with tp, the PCA
 * mean is shifted so that the reconstructed clips keep their mean log duration
 * (the latent coordinates, relative to the mean, stay valid). */
static int keep_durations(group_data *gd, pca_model *tp, diag_sink *d)
{
    int N = gd->N, nt = gd->ntcoefs;
    bspline *b = bspline_create(nt, 1, N - 1, d);
    if (!b) return -1;
    bspline_grid grid;
    memset(&grid, 0, sizeof grid);
    double *z = malloc((size_t)(N - 1 + 2 * nt) * sizeof(double));
    int rc = z ? bspline_grid_init_uniform(&grid, b, N - 1, d) : diag_error(d, NULL, 0, 0, "out of memory");
    double *rec = z ? z + N - 1 : NULL, *coord = rec ? rec + nt : NULL, log_gap = 0;
    for (int i = 0; !rc && i < gd->n; i++) {
        double *c = gd->tcoef + (size_t)i * nt;
        if (tp) {
            pca_project(tp, c, coord);
            pca_back_project(tp, coord, rec);
        }
        bspline_grid_eval(&grid, tp ? rec : c, 1, z);
        double duration = 0;
        for (int u = 0; u < N - 1; u++) duration += exp(z[u]);
        double shift = log((gd->clips[i]->nframes - 1) / duration);
        if (tp) log_gap += shift / gd->n;
        else
            for (int k = 0; k < nt; k++) c[k] += shift;
    }
    if (!rc && tp)
        for (int k = 0; k < nt; k++) tp->mean[k] += log_gap;
    bspline_grid_free(&grid);
    bspline_destroy(b);
    free(z);
    return rc;
}

static int choose_reference(const group_data *gd, int *ref, diag_sink *d)
{
    int nc = gd->n < TRAIN_REFERENCE_CANDIDATES ? gd->n : TRAIN_REFERENCE_CANDIDATES;
    int cand[TRAIN_REFERENCE_CANDIDATES] = {0};
    for (int i = 0; i < nc; i++) cand[i] = (int)((long)i * gd->n / nc);
    double sum[TRAIN_REFERENCE_CANDIDATES] = {0};
    for (int a = 0; a < nc; a++)
        for (int b = a + 1; b < nc; b++) {
            double dist;
            if (dtw_distance(gd->clips[cand[a]], gd->clips[cand[b]], &dist, d)) return -1;
            sum[a] += dist;
            sum[b] += dist;
        }
    int best = 0;
    for (int a = 1; a < nc; a++)
        if (sum[a] < sum[best]) best = a;
    *ref = cand[best];
    return 0;
}

/* DTW of every clip to the reference: warps, Z-transforms and aligned parameters. */
/* Rows of a (n x dims) at `steps` points per interval: (n - 1) steps + 1 rows. */
static void upsample_rows(const double *a, int n, int dims, int steps, double *out)
{
    for (int u = 0; u < (n - 1) * steps + 1; u++) interp_rows(a, n, dims, (double)u / steps, out + (size_t)u * dims);
}

/* DTW of every clip to the reference on the canonical timeline (the reference at
 * CANONICAL_SUBSTEPS frames per frame; clips at the same resolution, so that the
 * path has sub-frame precision): warps, Z-transforms and aligned parameters. */
static int align_clips(group_data *gd, const train_clip *ref, diag_sink *d)
{
    const int steps = CANONICAL_SUBSTEPS;
    int N = gd->N, nd = gd->ndims, longest = 0;
    for (int i = 0; i < gd->n; i++)
        if (gd->clips[i]->nframes > longest) longest = gd->clips[i]->nframes;
    double *rfeat = malloc((size_t)N * NFEAT * sizeof(double));
    double *cfeat = malloc((size_t)((longest - 1) * steps + 1) * NFEAT * sizeof(double));
    if (!rfeat || !cfeat) {
        free(rfeat);
        free(cfeat);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    upsample_rows(ref->feat, ref->nframes, NFEAT, steps, rfeat);
    int rc = 0;
    for (int i = 0; !rc && i < gd->n; i++) {
        const train_clip *c = gd->clips[i];
        double *w = gd->warp + (size_t)i * N;
        if (c == ref) {
            for (int u = 0; u < N; u++) w[u] = (double)u / steps;
        } else {
            int nc = (c->nframes - 1) * steps + 1;
            upsample_rows(c->feat, c->nframes, NFEAT, steps, cfeat);
            dtw_result r;
            if (dtw_align(rfeat, N, cfeat, nc, NFEAT, NULL, &r, d)) {
                rc = -1;
                break;
            }
            dtw_warp_function(&r, N, w);
            dtw_result_free(&r);
            dtw_warp_floor_rate(w, N, WARP_MIN_RATE_SHARE);
            /* stretch onto the whole clip: the warp's ends are the clip's ends */
            double a = w[0], span = w[N - 1] - w[0];
            for (int u = 0; u < N; u++) w[u] = span > 0 ? (w[u] - a) * (c->nframes - 1) / span : u;
        }
        double *z = malloc((size_t)N * sizeof(double));
        rc = z ? dtw_z_transform(w, N, z, d) : diag_error(d, NULL, 0, 0, "out of memory");
        if (!rc) memcpy(gd->z + (size_t)i * (N - 1), z + 1, (size_t)(N - 1) * sizeof(double));
        free(z);
        double *al = gd->aligned + (size_t)i * N * nd;
        for (int u = 0; !rc && u < N; u++) interp_rows(c->params, c->nframes, nd, w[u], al + (size_t)u * nd);
    }
    free(rfeat);
    free(cfeat);
    if (rc) return -1;
    /* quaternions: normalised, and each joint's track (continuous in time since
     * the clip's parameters are) flipped as a whole when it lies mostly on the
     * other hemisphere than the reference's: flipping frame by frame would cut
     * tracks that come near 90 degrees from the reference */
    const double *ra = NULL;
    for (int i = 0; i < gd->n; i++)
        if (gd->clips[i] == ref) ra = gd->aligned + (size_t)i * N * nd;
    for (int i = 0; i < gd->n; i++) {
        double *al = gd->aligned + (size_t)i * N * nd;
        for (int j = 3; j < nd; j += 4) {
            double agree = 0;
            for (int u = 0; u < N; u++) {
                double *q = al + (size_t)u * nd + j;
                quat v = quat_normalize(quat_make(q[0], q[1], q[2], q[3]));
                q[0] = v.w;
                q[1] = v.x;
                q[2] = v.y;
                q[3] = v.z;
                const double *rq = ra + (size_t)u * nd + j;
                agree += q[0] * rq[0] + q[1] * rq[1] + q[2] * rq[2] + q[3] * rq[3];
            }
            if (agree < 0)
                for (int u = 0; u < N; u++)
                    for (int k = 0; k < 4; k++) al[(size_t)u * nd + j + k] = -al[(size_t)u * nd + j + k];
        }
    }
    return 0;
}

/* The FPCA reconstruction of some training clips from their first k spatial
 * components, grown one component at a time, and its mean FK joint-position
 * error (cm) against the aligned clips, in canonical time. */
typedef struct {
    const trainer *t;
    const group_data *gd;
    int count, k;
    int *clip;     /* [count] indices into gd */
    double *coef;  /* [count * ncoefs * ndims] weighted coefficients from k components */
    vec3 *truth;   /* [count * N * njoints] joint positions of the aligned clips */
    double *rec;   /* [N * ndims] scratch */
    vec3 *tr, *gpos;
    quat *rot;
    bspline *basis;
    bspline_grid grid;
} recon;

static void recon_free(recon *r)
{
    free(r->clip);
    free(r->coef);
    free(r->truth);
    free(r->rec);
    free(r->tr);
    free(r->gpos);
    free(r->rot);
    bspline_grid_free(&r->grid);
    bspline_destroy(r->basis);
    memset(r, 0, sizeof *r);
}

/* Joint positions of weighted frame parameters (unweighted in place). */
static void weighted_fk(const trainer *t, double *params, vec3 *tr, quat *rot, vec3 *gpos)
{
    motion_model shape = shape_of(t);
    weigh_rows(t->weights, t->ndims, params, 1, 1);
    model_params_to_pose(&shape, params, tr, rot);
    fk_pose(&t->target, tr, rot, gpos, NULL);
}

static void recon_fk(recon *r, double *params, vec3 *gpos) { weighted_fk(r->t, params, r->tr, r->rot, gpos); }

/* Measures `count` evenly spread clips (all when count >= n), starting from the mean (k = 0). */
static int recon_init(recon *r, const trainer *t, const group_data *gd, int count, diag_sink *d)
{
    memset(r, 0, sizeof *r);
    r->t = t;
    r->gd = gd;
    r->count = count < gd->n ? count : gd->n;
    int N = gd->N, nd = gd->ndims, nj = t->target.njoints;
    size_t nc = (size_t)gd->ncoefs * nd;
    r->clip = malloc((size_t)r->count * sizeof *r->clip);
    r->coef = malloc((size_t)r->count * nc * sizeof *r->coef);
    r->truth = malloc((size_t)r->count * N * nj * sizeof *r->truth);
    r->rec = malloc((size_t)N * nd * sizeof *r->rec);
    r->tr = malloc((size_t)nj * sizeof *r->tr);
    r->gpos = malloc((size_t)nj * sizeof *r->gpos);
    r->rot = malloc((size_t)nj * sizeof *r->rot);
    if (!r->clip || !r->coef || !r->truth || !r->rec || !r->tr || !r->gpos || !r->rot) {
        recon_free(r);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    r->basis = bspline_create(gd->ncoefs, 0, N - 1, d);
    if (!r->basis || bspline_grid_init_uniform(&r->grid, r->basis, N, d)) {
        recon_free(r);
        return -1;
    }
    for (int s = 0; s < r->count; s++) {
        int i = r->clip[s] = (int)((long)s * gd->n / r->count);
        memcpy(r->coef + s * nc, gd->sp.mean, nc * sizeof(double));
        for (int u = 0; u < N; u++) {
            memcpy(r->rec, gd->aligned + ((size_t)i * N + u) * nd, (size_t)nd * sizeof(double));
            recon_fk(r, r->rec, r->truth + ((size_t)s * N + u) * nj);
        }
    }
    return 0;
}

/* Adds spatial component k (k < gd->sp.ncomp) to every reconstruction. */
static void recon_add_component(recon *r)
{
    const pca_model *sp = &r->gd->sp;
    size_t nc = (size_t)sp->dim;
    const double *c = sp->components + (size_t)r->k * nc;
    for (int s = 0; s < r->count; s++) {
        const double *x = r->gd->scoef + (size_t)r->clip[s] * nc;
        double z = 0;
        for (size_t j = 0; j < nc; j++) z += c[j] * (x[j] - sp->mean[j]);
        double *y = r->coef + s * nc;
        for (size_t j = 0; j < nc; j++) y[j] += z * c[j];
    }
    r->k++;
}

static double recon_error(recon *r)
{
    int N = r->gd->N, nd = r->gd->ndims, nj = r->t->target.njoints;
    size_t nc = (size_t)r->gd->ncoefs * nd;
    double sum = 0;
    for (int s = 0; s < r->count; s++) {
        bspline_grid_eval(&r->grid, r->coef + s * nc, nd, r->rec);
        for (int u = 0; u < N; u++) {
            recon_fk(r, r->rec + (size_t)u * nd, r->gpos);
            const vec3 *truth = r->truth + ((size_t)s * N + u) * nj;
            for (int j = 0; j < nj; j++) sum += vec3_dist(truth[j], r->gpos[j]);
        }
    }
    return sum / ((double)r->count * N * nj);
}

/* ------------------------------------------------------------ planted contacts */

static const seg_role contact_roles[NCONTACT] = {SEG_ROLE_LEFT_FOOT, SEG_ROLE_RIGHT_FOOT, SEG_ROLE_LEFT_TOE,
                                                 SEG_ROLE_RIGHT_TOE};

typedef struct {
    double *params; /* [ndims] */
    vec3 *tr, *gpos;
    quat *rot;
} fk_scratch;

static int fk_scratch_init(fk_scratch *s, const trainer *t, diag_sink *d)
{
    int nj = t->target.njoints;
    s->params = malloc((size_t)t->ndims * sizeof *s->params);
    s->tr = malloc((size_t)nj * sizeof *s->tr);
    s->gpos = malloc((size_t)nj * sizeof *s->gpos);
    s->rot = malloc((size_t)nj * sizeof *s->rot);
    if (s->params && s->tr && s->gpos && s->rot) return 0;
    free(s->params);
    free(s->tr);
    free(s->gpos);
    free(s->rot);
    return diag_error(d, NULL, 0, 0, "out of memory");
}

static void fk_scratch_free(fk_scratch *s)
{
    free(s->params);
    free(s->tr);
    free(s->gpos);
    free(s->rot);
}

/* Positions (cm) of the contact points for one frame of weighted parameters. */
static void contact_positions(const trainer *t, fk_scratch *s, const double *weighted, vec3 *out)
{
    memcpy(s->params, weighted, (size_t)t->ndims * sizeof(double));
    weighted_fk(t, s->params, s->tr, s->rot, s->gpos);
    for (int q = 0; q < NCONTACT; q++) out[q] = s->gpos[t->body.joint[contact_roles[q]]];
}

/* held[u * NCONTACT + q]: contact point q is planted at canonical frame u in at
 * least PLANT_FRACTION of the aligned clips. */
static int held_contacts(const trainer *t, const group_data *gd, unsigned char *held, diag_sink *d)
{
    int N = gd->N, nd = gd->ndims;
    int *count = calloc((size_t)N * NCONTACT, sizeof *count);
    vec3 *pos = malloc((size_t)N * NCONTACT * sizeof *pos);
    fk_scratch s;
    if (!count || !pos || fk_scratch_init(&s, t, d)) {
        free(count);
        free(pos);
        return count && pos ? -1 : diag_error(d, NULL, 0, 0, "out of memory");
    }
    for (int i = 0; i < gd->n; i++) {
        double lo[NCONTACT];
        for (int q = 0; q < NCONTACT; q++) lo[q] = INFINITY;
        for (int u = 0; u < N; u++) {
            contact_positions(t, &s, gd->aligned + ((size_t)i * N + u) * nd, pos + (size_t)u * NCONTACT);
            for (int q = 0; q < NCONTACT; q++) lo[q] = fmin(lo[q], pos[u * NCONTACT + q].y);
        }
        for (int u = 0; u < N; u++)
            for (int q = 0; q < NCONTACT; q++) count[u * NCONTACT + q] += pos[u * NCONTACT + q].y <= lo[q] + PLANT_HEIGHT_CM;
    }
    for (int k = 0; k < N * NCONTACT; k++) held[k] = count[k] >= PLANT_FRACTION * gd->n;
    fk_scratch_free(&s);
    free(count);
    free(pos);
    return 0;
}

/* Removes from every clip's (weighted) spline coefficients, relative to their
 * mean, what would move a held contact point (held_contacts) horizontally from
 * one canonical frame to the next, linearised at the mean curve: the rows of G
 * (one per held point, frame pair and horizontal axis) map coefficients to
 * those displacements, and each clip's deviation y becomes y - G^T (G G^T)^+ G y.
 * The spatial FPCA then only finds components that keep the planted feet of the
 * mean, so neither truncating it nor sampling latents makes them slide: the
 * feet stay put only through the exact interplay of the hips and leg
 * parameters, which truncated components lose (on the default walks the decoded
 * training steps slid 4.35 cm/s without this, the capture 4.11, 3.92 with it;
 * what is removed is 0.2 % of the variance). */
static int hold_planted_contacts(const trainer *t, group_data *gd, diag_sink *d)
{
    int N = gd->N, nd = gd->ndims, nco = gd->ncoefs;
    size_t nc = (size_t)nco * nd;
    unsigned char *held = malloc((size_t)N * NCONTACT);
    int rc = held ? held_contacts(t, gd, held, d) : diag_error(d, NULL, 0, 0, "out of memory");
    int nrows = 0;
    for (int u = 0; !rc && u + 1 < N; u++)
        for (int q = 0; q < NCONTACT; q++) nrows += 2 * (held[u * NCONTACT + q] && held[(u + 1) * NCONTACT + q]);
    if (rc || nrows == 0) {
        free(held);
        return rc;
    }
    /* Jacobians of the contact positions at the mean curve, per canonical frame:
     * jac[((u * NCONTACT + q) * 2 + axis) * nd + k], axis 0 = x, 1 = z */
    double *mean = calloc(nc, sizeof *mean), *frame = malloc((size_t)nd * sizeof *frame);
    double *jac = malloc((size_t)N * NCONTACT * 2 * nd * sizeof *jac);
    double *g = calloc((size_t)nrows * nc, sizeof *g), *ggt = malloc((size_t)nrows * nrows * sizeof *ggt);
    double *w = malloc((size_t)nrows * sizeof *w), *z = malloc((size_t)nrows * nrows * sizeof *z);
    double *gy = malloc((size_t)nrows * sizeof *gy), *coord = malloc((size_t)nrows * sizeof *coord),
           *b0 = malloc((size_t)nco * sizeof *b0),
           *b1 = malloc((size_t)nco * sizeof *b1), *y = malloc(nc * sizeof *y);
    bspline *basis = bspline_create(nco, 0, N - 1, d);
    fk_scratch s;
    if (!basis) rc = -1;
    else if (!mean || !frame || !jac || !g || !ggt || !w || !z || !gy || !coord || !b0 || !b1 || !y)
        rc = diag_error(d, NULL, 0, 0, "out of memory");
    else rc = fk_scratch_init(&s, t, d);
    if (!rc) {
        for (int i = 0; i < gd->n; i++)
            for (size_t k = 0; k < nc; k++) mean[k] += gd->scoef[(size_t)i * nc + k] / gd->n;
        for (int u = 0; u < N; u++) {
            bspline_eval(basis, mean, nd, u, frame);
            for (int k = 0; k < nd; k++) {
                /* central differences, steps of 1e-4 parameter units (weighted: x the weight) */
                double h = 1e-4 * t->weights[k], keep = frame[k];
                vec3 plus[NCONTACT], minus[NCONTACT];
                frame[k] = keep + h;
                contact_positions(t, &s, frame, plus);
                frame[k] = keep - h;
                contact_positions(t, &s, frame, minus);
                frame[k] = keep;
                for (int q = 0; q < NCONTACT; q++) {
                    double *j = jac + ((size_t)(u * NCONTACT + q) * 2) * nd + k;
                    j[0] = (plus[q].x - minus[q].x) / (2 * h);
                    j[nd] = (plus[q].z - minus[q].z) / (2 * h);
                }
            }
        }
        fk_scratch_free(&s);
        int r = 0;
        for (int u = 0; u + 1 < N; u++) {
            bspline_basis(basis, u, b0);
            bspline_basis(basis, u + 1, b1);
            for (int q = 0; q < NCONTACT; q++) {
                if (!held[u * NCONTACT + q] || !held[(u + 1) * NCONTACT + q]) continue;
                for (int axis = 0; axis < 2; axis++, r++) {
                    const double *j0 = jac + ((size_t)(u * NCONTACT + q) * 2 + axis) * nd;
                    const double *j1 = jac + ((size_t)((u + 1) * NCONTACT + q) * 2 + axis) * nd;
                    double *row = g + (size_t)r * nc;
                    for (int c = 0; c < nco; c++)
                        for (int k = 0; k < nd; k++) row[(size_t)c * nd + k] = b1[c] * j1[k] - b0[c] * j0[k];
                }
            }
        }
        linalg_mul_abt(nrows, nrows, (int)nc, g, g, ggt);
        rc = linalg_sym_eigen(nrows, ggt, w, z, d);
    }
    for (int i = 0; !rc && i < gd->n; i++) {
        double *c = gd->scoef + (size_t)i * nc;
        for (size_t k = 0; k < nc; k++) y[k] = c[k] - mean[k];
        for (int r = 0; r < nrows; r++) {
            double acc = 0;
            const double *row = g + (size_t)r * nc;
            for (size_t k = 0; k < nc; k++) acc += row[k] * y[k];
            gy[r] = acc;
        }
        /* y -= G^T (G G^T)^+ G y through the eigenbasis of G G^T; eigenvalues below
         * 1e-12 of the largest belong to dependent rows and are dropped */
        for (int a = 0; a < nrows; a++) {
            double acc = 0;
            for (int r = 0; r < nrows; r++) acc += z[(size_t)r * nrows + a] * gy[r];
            coord[a] = w[a] > 1e-12 * w[nrows - 1] ? acc / w[a] : 0;
        }
        for (int r = 0; r < nrows; r++) {
            double acc = 0;
            for (int a = 0; a < nrows; a++) acc += z[(size_t)r * nrows + a] * coord[a];
            const double *row = g + (size_t)r * nc;
            for (size_t k = 0; k < nc; k++) y[k] -= acc * row[k];
        }
        for (size_t k = 0; k < nc; k++) c[k] = mean[k] + y[k];
    }
    free(held);
    free(mean);
    free(frame);
    free(jac);
    free(g);
    free(ggt);
    free(w);
    free(z);
    free(gy);
    free(coord);
    free(b0);
    free(b1);
    free(y);
    bspline_destroy(basis);
    return rc;
}

/* Spatial components kept: at least the variance fraction, and more while the
 * reconstruction of (a subset of) the training clips is off by more than tol_cm
 * on average; then measures every training clip's reconstruction. */
static int choose_spatial_components(const trainer *t, group_data *gd, double fraction, double tol_cm,
                                     double *err, diag_sink *d)
{
    pca_model *sp = &gd->sp;
    int keep = 1;
    double kept = sp->variance[0];
    while (keep < sp->ncomp && kept < fraction * sp->total_variance) kept += sp->variance[keep++];
    recon r;
    if (recon_init(&r, t, gd, CURVE_SUBSET, d)) return -1;
    while (r.k < keep) recon_add_component(&r);
    while (r.k < sp->ncomp && recon_error(&r) > tol_cm) recon_add_component(&r);
    keep = r.k;
    recon_free(&r);
    pca_truncate(sp, keep);
    if (recon_init(&r, t, gd, gd->n, d)) return -1;
    while (r.k < keep) recon_add_component(&r);
    *err = recon_error(&r);
    recon_free(&r);
    return 0;
}

/* RMS timing error (fraction of each clip's duration) of the warps of (a subset
 * of) the training clips decoded from their first k temporal components. */
static int timing_error(const group_data *gd, int k, double *err, diag_sink *d)
{
    const pca_model *tp = &gd->tp;
    int N = gd->N, nt = gd->ntcoefs, count = gd->n < CURVE_SUBSET ? gd->n : CURVE_SUBSET;
    bspline *b = bspline_create(nt, 1, N - 1, d);
    if (!b) return -1;
    bspline_grid grid;
    memset(&grid, 0, sizeof grid);
    double *buf = malloc((size_t)(nt + N - 1) * sizeof(double));
    int rc = buf ? bspline_grid_init_uniform(&grid, b, N - 1, d) : diag_error(d, NULL, 0, 0, "out of memory");
    double sum = 0;
    for (int s = 0; !rc && s < count; s++) {
        int i = (int)((long)s * gd->n / count);
        const double *x = gd->tcoef + (size_t)i * nt;
        double *c = buf, *rec = buf + nt;
        memcpy(c, tp->mean, (size_t)nt * sizeof(double));
        for (int m = 0; m < k; m++) {
            const double *v = tp->components + (size_t)m * nt;
            double coord = 0;
            for (int j = 0; j < nt; j++) coord += v[j] * (x[j] - tp->mean[j]);
            for (int j = 0; j < nt; j++) c[j] += coord * v[j];
        }
        bspline_grid_eval(&grid, c, 1, rec);
        const double *w = gd->warp + (size_t)i * N;
        double t = 0, duration = w[N - 1];
        for (int u = 1; u < N; u++) {
            t += exp(rec[u - 1]);
            sum += (t - w[u]) * (t - w[u]) / (duration * duration);
        }
    }
    bspline_grid_free(&grid);
    bspline_destroy(b);
    free(buf);
    *err = sqrt(sum / ((double)count * (N - 1)));
    return rc;
}

/* Temporal components kept: at least the variance fraction, and more while the
 * decoded warps of the training clips are off by more than tol (RMS, fraction of
 * the duration):
 * the DTW steps dominate the variance of the log increments, and the 95 % they
 * explain can miss the clips' durations (slow steps decoded fast slide more). */
static int choose_temporal_components(group_data *gd, double fraction, double tol, diag_sink *d)
{
    pca_model *tp = &gd->tp;
    int keep = 1;
    double kept = tp->variance[0];
    while (keep < tp->ncomp && kept < fraction * tp->total_variance) kept += tp->variance[keep++];
    for (;; keep++) {
        double err;
        if (timing_error(gd, keep, &err, d)) return -1;
        if (err <= tol || keep == tp->ncomp) break;
    }
    pca_truncate(tp, keep);
    return 0;
}

static void set_labels(const group_data *gd, model_primitive *p)
{
    p->nlabels = 0;
    for (int k = 0; k < SEG_LABEL_KIND_COUNT && p->nlabels < MODEL_MAX_LABELS; k++) {
        double sum = 0;
        int cnt = 0;
        for (int i = 0; i < gd->n; i++) {
            const train_clip *c = gd->clips[i];
            for (int l = 0; l < c->nlabels; l++)
                if ((int)c->labels[l].kind == k) {
                    sum += inverse_warp(gd->warp + (size_t)i * gd->N, gd->N, c->labels[l].frame);
                    cnt++;
                    break;
                }
        }
        if (cnt * 2 < gd->n || cnt == 0) continue; /* a label most clips lack is not the primitive's */
        model_label *l = &p->labels[p->nlabels++];
        snprintf(l->name, sizeof l->name, "%s", seg_label_name((seg_label_kind)k));
        l->time = sum / cnt;
    }
}

static void set_stats(const group_data *gd, model_primitive *p)
{
    model_stats *s = &p->stats;
    double *v = malloc((size_t)gd->n * sizeof(double));
    s->nsamples = gd->n;
    if (v) {
        for (int i = 0; i < gd->n; i++) v[i] = gd->clips[i]->step_cm;
        s->median_step_cm = median(v, gd->n);
        for (int i = 0; i < gd->n; i++) v[i] = gd->clips[i]->heading_deg;
        s->median_heading_deg = median(v, gd->n);
        for (int i = 0; i < gd->n; i++) v[i] = gd->clips[i]->nframes;
        s->median_frames = median(v, gd->n);
        free(v);
    }
    s->ncontacts = 0;
    for (int i = 0; i < gd->n; i++) {
        const train_clip *c = gd->clips[i];
        if (!c->has_contact) continue;
        vec3 x = c->contact_cm;
        if (s->ncontacts++ == 0) s->contact_min_cm = s->contact_max_cm = x;
        s->contact_min_cm = vec3_make(fmin(s->contact_min_cm.x, x.x), fmin(s->contact_min_cm.y, x.y),
                                      fmin(s->contact_min_cm.z, x.z));
        s->contact_max_cm = vec3_make(fmax(s->contact_max_cm.x, x.x), fmax(s->contact_max_cm.y, x.y),
                                      fmax(s->contact_max_cm.z, x.z));
    }
}

static model_prim_type type_of(seg_primitive p)
{
    switch (p) {
    case SEG_BEGIN_LEFT_STANCE:
    case SEG_BEGIN_RIGHT_STANCE:
    case SEG_REACH: return MODEL_PRIM_START;
    case SEG_END_LEFT_STANCE:
    case SEG_END_RIGHT_STANCE:
    case SEG_RETRIEVE: return MODEL_PRIM_END;
    default: return MODEL_PRIM_STANDARD;
    }
}

/* The 5th percentile of the log densities of the n training latents (the
 * lowest when there are fewer than 20). */
static int latent_loglik_p5(const gmm *g, const double *latent, int n, int dim, double *q, diag_sink *d)
{
    double *ll = malloc((size_t)(n > 0 ? n : 1) * sizeof *ll), *scr = malloc(gmm_scratch_size(g) * sizeof *scr);
    int rc = ll && scr && n > 0 ? 0 : diag_error(d, NULL, 0, 0, "out of memory");
    if (!rc) {
        for (int i = 0; i < n; i++) ll[i] = gmm_log_density(g, latent + (size_t)i * dim, scr);
        qsort(ll, (size_t)n, sizeof *ll, cmp_double);
        *q = ll[n / 20];
    }
    free(ll);
    free(scr);
    return rc;
}

static int train_group_run(const trainer *t, const train_group *g, model_primitive *p, train_prim_report *rep,
                           diag_sink *d)
{
    const train_manifest *mf = t->mf;
    group_data gd;
    memset(&gd, 0, sizeof gd);
    gd.n = g->nclips > mf->max_samples ? mf->max_samples : g->nclips;
    gd.ndims = t->ndims;
    gd.clips = calloc((size_t)gd.n, sizeof *gd.clips);
    gd.rows = malloc((size_t)gd.n * sizeof *gd.rows);
    if (!gd.clips || !gd.rows) {
        group_data_free(&gd);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    for (int i = 0; i < gd.n; i++) gd.clips[i] = &t->clips[g->clips[(int)((long)i * g->nclips / gd.n)]];
    int refi, rc = choose_reference(&gd, &refi, d);
    const train_clip *ref = rc ? NULL : gd.clips[refi];
    int N = ref ? (ref->nframes - 1) * CANONICAL_SUBSTEPS + 1 : 0, nd = gd.ndims;
    gd.N = N;
    if (!rc) {
        gd.warp = malloc((size_t)gd.n * N * sizeof(double));
        gd.aligned = malloc((size_t)gd.n * N * nd * sizeof(double));
        gd.z = malloc((size_t)gd.n * (N - 1) * sizeof(double));
        if (!gd.warp || !gd.aligned || !gd.z) rc = diag_error(d, NULL, 0, 0, "out of memory");
    }
    if (!rc) rc = align_clips(&gd, ref, d);
    if (!rc) weigh_rows(t->weights, nd, gd.aligned, (size_t)gd.n * N, 0);
    /* basis counts from the error curves, on an evenly spread subset */
    int sub = gd.n < CURVE_SUBSET ? gd.n : CURVE_SUBSET;
    const double **subrows = malloc((size_t)sub * sizeof *subrows);
    if (!rc && !subrows) rc = diag_error(d, NULL, 0, 0, "out of memory");
    if (!rc) {
        for (int s = 0; s < sub; s++) subrows[s] = gd.aligned + (size_t)((long)s * gd.n / sub) * N * nd;
        rc = choose_basis(0, N - 1, N, subrows, sub, nd, 0, mf->spatial_tolerance_cm, &gd.ncoefs, rep, d);
    }
    if (!rc) {
        for (int s = 0; s < sub; s++) subrows[s] = gd.z + (size_t)((long)s * gd.n / sub) * (N - 1);
        rc = choose_basis(1, N - 1, N - 1, subrows, sub, 1, 1, mf->temporal_tolerance, &gd.ntcoefs, NULL, d);
    }
    free(subrows);
    size_t nc = (size_t)gd.ncoefs * nd;
    if (!rc) {
        gd.scoef = malloc((size_t)gd.n * nc * sizeof(double));
        gd.tcoef = malloc((size_t)gd.n * gd.ntcoefs * sizeof(double));
        if (!gd.scoef || !gd.tcoef) rc = diag_error(d, NULL, 0, 0, "out of memory");
    }
    if (!rc) {
        for (int i = 0; i < gd.n; i++) gd.rows[i] = gd.aligned + (size_t)i * N * nd;
        rc = fit_all(gd.ncoefs, 0, N - 1, N, gd.rows, gd.n, nd, gd.scoef, d);
    }
    if (!rc) {
        for (int i = 0; i < gd.n; i++) gd.rows[i] = gd.z + (size_t)i * (N - 1);
        rc = fit_all(gd.ntcoefs, 1, N - 1, N - 1, gd.rows, gd.n, 1, gd.tcoef, d);
    }
    if (!rc) rc = keep_durations(&gd, NULL, d);
    double recon = 0;
    if (!rc) rc = hold_planted_contacts(t, &gd, d);
    if (!rc) rc = pca_fit(&gd.sp, gd.scoef, gd.n, (int)nc, 1.0, d);
    if (!rc) rc = choose_spatial_components(t, &gd, mf->variance, mf->recon_tolerance_cm, &recon, d);
    if (!rc) rc = pca_fit(&gd.tp, gd.tcoef, gd.n, gd.ntcoefs, 1.0, d);
    if (!rc) rc = choose_temporal_components(&gd, mf->variance, mf->recon_tolerance_time, d);
    if (!rc) rc = keep_durations(&gd, &gd.tp, d);
    int dim = 0;
    double tscale = 1;
    if (!rc) {
        double vs = 0, vt = 0;
        for (int k = 0; k < gd.sp.ncomp; k++) vs += gd.sp.variance[k];
        for (int k = 0; k < gd.tp.ncomp; k++) vt += gd.tp.variance[k];
        vs /= gd.sp.ncomp;
        vt /= gd.tp.ncomp;
        if (vt > 0 && vs > 0) tscale = sqrt(vs / vt);
        dim = gd.sp.ncomp + gd.tp.ncomp;
        gd.latent = malloc((size_t)gd.n * dim * sizeof(double));
        if (!gd.latent) rc = diag_error(d, NULL, 0, 0, "out of memory");
        for (int i = 0; !rc && i < gd.n; i++) {
            double *x = gd.latent + (size_t)i * dim;
            pca_project(&gd.sp, gd.scoef + (size_t)i * nc, x);
            pca_project(&gd.tp, gd.tcoef + (size_t)i * gd.ntcoefs, x + gd.sp.ncomp);
            for (int k = 0; k < gd.tp.ncomp; k++) x[gd.sp.ncomp + k] *= tscale;
        }
    }
    gmm_fit_options go;
    gmm_fit_default_options(&go);
    go.kmax = mf->gmm_kmax;
    go.seed = mf->seed;
    gmm_fit_report greps[64]; /* gmm_kmax <= 64 (train_manifest.c) */
    int chosen = 0;
    if (!rc) rc = gmm_fit_select(gd.latent, gd.n, dim, &go, &gd.density, greps, NULL, &chosen, d);
    if (!rc) {
        cluster_tree_options co;
        cluster_tree_default_options(&co);
        rng r;
        rng_seed_stream(&r, mf->seed, 0x74726565); /* "tree" */
        rc = cluster_tree_build_from_gmm(&gd.tree, &gd.density, &co, &r, d);
    }
    if (!rc) {
        memset(p, 0, sizeof *p);
        snprintf(p->name, sizeof p->name, "%s", g->name);
        snprintf(p->action, sizeof p->action, "%s", g->action_name);
        snprintf(p->primitive, sizeof p->primitive, "%s", g->primitive);
        p->type = type_of(g->prim);
        p->nframes = N;
        p->ndims = nd;
        p->ncoefs = gd.ncoefs;
        p->nspatial = gd.sp.ncomp;
        p->ntcoefs = gd.ntcoefs;
        p->ntemporal = gd.tp.ncomp;
        p->temporal_scale = tscale;
        rc = model_prim_alloc(p, d);
    }
    if (!rc) {
        /* the model's parameters are unweighted (model.h) */
        memcpy(p->spatial_mean, gd.sp.mean, nc * sizeof(double));
        memcpy(p->spatial_comp, gd.sp.components, nc * gd.sp.ncomp * sizeof(double));
        weigh_rows(t->weights, nd, p->spatial_mean, (size_t)gd.ncoefs, 1);
        weigh_rows(t->weights, nd, p->spatial_comp, (size_t)gd.ncoefs * gd.sp.ncomp, 1);
        memcpy(p->temporal_mean, gd.tp.mean, (size_t)gd.ntcoefs * sizeof(double));
        memcpy(p->temporal_comp, gd.tp.components, (size_t)gd.ntcoefs * gd.tp.ncomp * sizeof(double));
        p->density = gd.density;
        memset(&gd.density, 0, sizeof gd.density);
        p->tree = gd.tree;
        memset(&gd.tree, 0, sizeof gd.tree);
        set_labels(&gd, p);
        set_stats(&gd, p);
        const gmm_fit_report *gr = &greps[chosen];
        p->stats.gmm_k = p->density.k;
        p->stats.aic = gr->aic;
        p->stats.bic = gr->bic;
        p->stats.mean_loglik = gr->mean_loglik;
        rc = latent_loglik_p5(&p->density, gd.latent, gd.n, dim, &p->stats.loglik_p5, d);
        rep->trained = !rc;
        rep->nsamples = gd.n;
        rep->ncoefs = gd.ncoefs;
        rep->ntcoefs = gd.ntcoefs;
        rep->nspatial = gd.sp.ncomp;
        rep->ntemporal = gd.tp.ncomp;
        rep->gmm_k = p->density.k;
        rep->aic = gr->aic;
        rep->bic = gr->bic;
        rep->mean_loglik = gr->mean_loglik;
        rep->recon_error_cm = recon;
    }
    group_data_free(&gd);
    return rc;
}

/* ------------------------------------------------------------ graph */

/* Which foot is planted at the start / end of a walk primitive: 0 left, 1 right, -1 standing. */
static void walk_feet(seg_primitive p, int *start, int *end)
{
    switch (p) {
    case SEG_BEGIN_LEFT_STANCE: *start = -1; *end = 0; break;
    case SEG_BEGIN_RIGHT_STANCE: *start = -1; *end = 1; break;
    case SEG_LEFT_STANCE: case SEG_TURN_RIGHT_LEFT_STANCE: case SEG_BACK_LEFT_STANCE: *start = 1; *end = 0; break;
    case SEG_RIGHT_STANCE: case SEG_TURN_LEFT_RIGHT_STANCE: case SEG_BACK_RIGHT_STANCE: *start = 0; *end = 1; break;
    case SEG_END_LEFT_STANCE: *start = 1; *end = -1; break;
    case SEG_END_RIGHT_STANCE: *start = 0; *end = -1; break;
    default: *start = *end = -2; break; /* side steps: only chain with themselves */
    }
}

static int edge_allowed(const train_group *a, const train_group *b)
{
    int a_walk = seg_primitive_is_walk(a->prim), b_walk = seg_primitive_is_walk(b->prim);
    if (a_walk && b_walk && a->action == b->action) {
        int as, ae, bs, be;
        walk_feet(a->prim, &as, &ae);
        walk_feet(b->prim, &bs, &be);
        if (ae == -2 || bs == -2) return a->prim == b->prim;
        int a_back = a->prim == SEG_BACK_LEFT_STANCE || a->prim == SEG_BACK_RIGHT_STANCE;
        int b_back = b->prim == SEG_BACK_LEFT_STANCE || b->prim == SEG_BACK_RIGHT_STANCE;
        return ae == bs && a_back == b_back; /* the planted foot carries over (-1: standing) */
    }
    /* a reach continues with its own retrieve, nothing else */
    if (a->prim == SEG_REACH) return b->prim == SEG_RETRIEVE && a->action == b->action && a->hand == b->hand;
    /* otherwise from an end (standing) to any start, the same action's included */
    return type_of(a->prim) == MODEL_PRIM_END && type_of(b->prim) == MODEL_PRIM_START;
}

static int build_graph(const trainer *t, const int *prim_of_group, motion_model *m, diag_sink *d)
{
    int cap = m->nprims * m->nprims;
    m->edges = malloc((size_t)(cap ? cap : 1) * sizeof *m->edges);
    if (!m->edges) return diag_error(d, NULL, 0, 0, "out of memory");
    m->nedges = 0;
    for (int a = 0; a < t->ngroups; a++)
        for (int b = 0; b < t->ngroups; b++) {
            if (prim_of_group[a] < 0 || prim_of_group[b] < 0 || !edge_allowed(&t->groups[a], &t->groups[b]))
                continue;
            m->edges[m->nedges].from = prim_of_group[a];
            m->edges[m->nedges].to = prim_of_group[b];
            m->nedges++;
        }
    return 0;
}

/* ------------------------------------------------------------ driver */

static int cmp_group(const void *a, const void *b)
{
    const train_group *x = a, *y = b;
    if (x->action != y->action) return x->action - y->action;
    if (x->hand != y->hand) return (int)x->hand - (int)y->hand;
    return (int)x->prim - (int)y->prim;
}

typedef struct {
    const trainer *t;
    group_job *jobs;
    int njobs, next;
    pthread_mutex_t lock;
} job_queue;

static void *worker(void *arg)
{
    job_queue *q = arg;
    for (;;) {
        pthread_mutex_lock(&q->lock);
        int i = q->next < q->njobs ? q->next++ : -1;
        pthread_mutex_unlock(&q->lock);
        if (i < 0) return NULL;
        group_job *j = &q->jobs[i];
        progress(q->t, "modelling %s (%d/%d)", j->g->name, i + 1, q->njobs);
        j->rc = train_group_run(q->t, j->g, j->out, j->rep, &j->d);
    }
}

static int run_jobs(const trainer *t, group_job *jobs, int njobs, int threads, diag_sink *d)
{
    job_queue q = {t, jobs, njobs, 0, PTHREAD_MUTEX_INITIALIZER};
    pthread_t tid[2];
    int started = 0;
    if (threads > 2) threads = 2;
    for (int k = 1; k < threads; k++)
        if (pthread_create(&tid[k], NULL, worker, &q) == 0) started++;
    worker(&q);
    for (int k = 1; k <= started; k++) pthread_join(tid[k], NULL);
    int rc = 0;
    for (int i = 0; i < njobs; i++) {
        /* diagnostics in job order, whatever thread ran them */
        for (size_t k = 0; k < jobs[i].d.count; k++) {
            const diag *g = &jobs[i].d.items[k];
            diag_add(d, g->level, g->file, g->line, g->col, "%s: %s", jobs[i].g->name, g->message);
        }
        if (jobs[i].rc) rc = -1;
    }
    return rc;
}

void train_report_free(train_report *r)
{
    free(r->prims);
    memset(r, 0, sizeof *r);
}

static void print_report(const trainer *t, const train_report *rep, FILE *out)
{
    fprintf(out, "training: %d files, %d frames at %g fps, %d segments\n", rep->nfiles, rep->nframes, t->mf->fps,
            t->nclips);
    fprintf(out, "%-30s %6s %6s %6s %6s %5s %3s %12s %12s %9s %8s\n", "primitive", "clips", "used", "coefs", "tcoefs",
            "dim", "K", "AIC", "BIC", "loglik", "recon_cm");
    for (int i = 0; i < rep->nprims; i++) {
        const train_prim_report *p = &rep->prims[i];
        if (!p->trained) {
            fprintf(out, "%-30s %6d   (left out: fewer than %d clips)\n", p->name, p->nclips, t->mf->min_samples);
            continue;
        }
        fprintf(out, "%-30s %6d %6d %6d %6d %5d %3d %12.2f %12.2f %9.3f %8.3f\n", p->name, p->nclips, p->nsamples,
                p->ncoefs, p->ntcoefs, p->nspatial + p->ntemporal, p->gmm_k, p->aic, p->bic, p->mean_loglik,
                p->recon_error_cm);
    }
    fprintf(out, "spatial B-spline error curves (basis count: RMS displacement of joints and end sites, cm):\n");
    for (int i = 0; i < rep->nprims; i++) {
        const train_prim_report *p = &rep->prims[i];
        if (!p->trained) continue;
        fprintf(out, "  %-28s", p->name);
        for (int k = 0; k < p->ncurve; k++) fprintf(out, " %d:%.4f", p->curve_coefs[k], p->curve_rms[k]);
        fprintf(out, "\n");
    }
    /* the graph vocabulary each action's rule could fill, and what got nothing */
    fprintf(out, "primitives without data:");
    int none = 1;
    for (int a = 0; a < t->mf->nactions; a++) {
        const train_action *act = &t->mf->actions[a];
        for (int h = 0; h < SEG_HAND_COUNT; h++)
            for (int p = 0; p < SEG_PRIMITIVE_COUNT; p++) {
                int walk = seg_primitive_is_walk((seg_primitive)p);
                if ((act->rule == TRAIN_RULE_WALK) != walk || (walk != (h == SEG_HAND_NONE))) continue;
                int found = 0;
                for (int g = 0; g < t->ngroups; g++)
                    found |= t->groups[g].action == a && (int)t->groups[g].prim == p && (int)t->groups[g].hand == h;
                if (found) continue;
                static const char *const suffix[SEG_HAND_COUNT] = {"", "Left", "Right", "Both"};
                fprintf(out, " %s%s_%s", act->name, suffix[h], seg_primitive_name((seg_primitive)p));
                none = 0;
            }
    }
    fprintf(out, "%s\n", none ? " none" : "");
}

static void trainer_free(trainer *t)
{
    for (int i = 0; i < t->nclips; i++) {
        free(t->clips[i].params);
        free(t->clips[i].feat);
    }
    free(t->clips);
    for (int g = 0; g < t->ngroups; g++) free(t->groups[g].clips);
    free(t->groups);
    free(t->weights);
    skel_free(&t->target);
    motion_free(&t->target_ref);
}

int train_run(const train_manifest *mf, const train_options *o, motion_model *out, train_report *rep, diag_sink *d)
{
    model_init(out);
    train_report local;
    if (!rep) rep = &local;
    memset(rep, 0, sizeof *rep);
    trainer t;
    memset(&t, 0, sizeof t);
    t.mf = mf;
    t.o = o;
    char *target = train_data_path(mf, mf->target);
    int rc = target ? bvh_read_file(target, &t.target, &t.target_ref, d) : diag_error(d, NULL, 0, 0, "out of memory");
    if (!rc) rc = seg_body_guess(&t.body, &t.target, target, d);
    free(target);
    t.ndims = 3 + 4 * t.target.njoints;
    if (!rc) {
        t.weights = malloc((size_t)t.ndims * sizeof *t.weights);
        rc = t.weights ? param_weights(&t.target, t.weights, d) : diag_error(d, NULL, 0, 0, "out of memory");
    }
    if (!rc) rc = load_sources(&t, d);
    if (!rc && t.ngroups == 0) rc = diag_error(d, mf->path, 0, 0, "segmentation found no motion primitive in the data");
    int *prim_of_group = NULL;
    group_job *jobs = NULL;
    int njobs = 0;
    if (!rc) {
        /* fixed primitive order, whatever the file order found them in */
        int *order = malloc((size_t)t.ngroups * sizeof *order);
        train_group *sorted = malloc((size_t)t.ngroups * sizeof *sorted);
        prim_of_group = malloc((size_t)t.ngroups * sizeof *prim_of_group);
        jobs = calloc((size_t)t.ngroups, sizeof *jobs);
        rep->prims = calloc((size_t)t.ngroups, sizeof *rep->prims);
        out->prims = calloc((size_t)t.ngroups, sizeof *out->prims);
        if (!order || !sorted || !prim_of_group || !jobs || !rep->prims || !out->prims)
            rc = diag_error(d, NULL, 0, 0, "out of memory");
        if (!rc) {
            memcpy(sorted, t.groups, (size_t)t.ngroups * sizeof *sorted);
            qsort(sorted, (size_t)t.ngroups, sizeof *sorted, cmp_group);
            for (int g = 0; g < t.ngroups; g++)
                for (int k = 0; k < t.ngroups; k++)
                    if (sorted[k].action == t.groups[g].action && sorted[k].prim == t.groups[g].prim &&
                        sorted[k].hand == t.groups[g].hand)
                        order[g] = k;
            for (int i = 0; i < t.nclips; i++) t.clips[i].group = order[t.clips[i].group];
            memcpy(t.groups, sorted, (size_t)t.ngroups * sizeof *sorted);
            for (int g = 0; g < t.ngroups; g++) t.groups[g].clips = NULL;
            for (int i = 0; !rc && i < t.nclips; i++) {
                train_group *g = &t.groups[t.clips[i].group];
                int *nc = realloc(g->clips, (size_t)(g->nclips + 1) * sizeof *nc);
                if (!nc) rc = diag_error(d, NULL, 0, 0, "out of memory");
                else {
                    g->clips = nc;
                    g->clips[g->nclips++] = i;
                }
            }
        }
        free(order);
        free(sorted);
    }
    if (!rc) {
        rep->nfiles = t.nfiles;
        rep->nframes = t.nframes;
        rep->nprims = t.ngroups;
        for (int g = 0; g < t.ngroups; g++) {
            snprintf(rep->prims[g].name, sizeof rep->prims[g].name, "%s", t.groups[g].name);
            rep->prims[g].nclips = t.groups[g].nclips;
            prim_of_group[g] = -1;
            if (t.groups[g].nclips < mf->min_samples) continue;
            prim_of_group[g] = njobs;
            group_job *j = &jobs[njobs++];
            j->t = &t;
            j->g = &t.groups[g];
            j->out = &out->prims[prim_of_group[g]];
            j->rep = &rep->prims[g];
            diag_sink_init(&j->d);
        }
        if (njobs == 0) rc = diag_error(d, mf->path, 0, 0, "no primitive has %d clips or more", mf->min_samples);
    }
    if (!rc) {
        rc = run_jobs(&t, jobs, njobs, o && o->threads > 1 ? o->threads : 1, d);
        out->nprims = njobs;
    }
    for (int i = 0; i < njobs; i++) diag_sink_free(&jobs[i].d);
    free(jobs);
    if (o && o->progress) {
        fprintf(o->progress, "\r\033[K");
        fflush(o->progress);
    }
    if (!rc) {
        out->fps = mf->fps;
        out->root_joint = t.body.joint[SEG_ROLE_HIPS];
        if (skel_copy(&out->skel, &t.target)) rc = diag_error(d, NULL, 0, 0, "out of memory");
    }
    if (!rc) rc = build_graph(&t, prim_of_group, out, d);
    if (!rc) rc = model_validate(out, mf->path, d);
    if (!rc && o && o->report) print_report(&t, rep, o->report);
    free(prim_of_group);
    trainer_free(&t);
    if (rep == &local) train_report_free(&local);
    if (rc) model_free(out);
    return rc;
}

int train_model_file(const char *manifest_path, const char *mocap_root, const char *out_path, const train_options *o,
                     train_report *rep, diag_sink *d)
{
    train_manifest *mf;
    if (train_manifest_read(manifest_path, mocap_root, &mf, d)) return -1;
    motion_model m;
    int rc = train_run(mf, o, &m, rep, d);
    train_manifest_free(mf);
    if (!rc) {
        rc = model_save(out_path, &m, d);
        model_free(&m);
    }
    return rc;
}
