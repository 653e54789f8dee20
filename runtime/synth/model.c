/* model.c — motion model storage in memory, validation and decoding. */
#include "runtime/synth/model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bspline.h"

const char *model_prim_type_name(model_prim_type t)
{
    switch (t) {
    case MODEL_PRIM_START: return "start";
    case MODEL_PRIM_STANDARD: return "standard";
    case MODEL_PRIM_END: return "end";
    }
    return "?";
}

void model_init(motion_model *m)
{
    memset(m, 0, sizeof *m);
    m->fps = MODEL_FPS;
}

int model_prim_alloc(model_primitive *p, diag_sink *d)
{
    size_t spatial = (size_t)p->ncoefs * p->ndims;
    if (p->ncoefs < 4 || p->ndims < 7 || p->nspatial < 1 || p->ntcoefs < 4 || p->ntemporal < 0)
        return diag_error(d, NULL, 0, 0, "primitive %s: bad sizes", p->name);
    p->spatial_mean = calloc(spatial, sizeof(double));
    p->spatial_comp = calloc(spatial * p->nspatial, sizeof(double));
    p->temporal_mean = calloc((size_t)p->ntcoefs, sizeof(double));
    p->temporal_comp = calloc((size_t)p->ntcoefs * (p->ntemporal ? p->ntemporal : 1), sizeof(double));
    memset(&p->density, 0, sizeof p->density);
    memset(&p->tree, 0, sizeof p->tree);
    if (!p->spatial_mean || !p->spatial_comp || !p->temporal_mean || !p->temporal_comp) {
        model_prim_free(p);
        return diag_error(d, NULL, 0, 0, "out of memory for primitive %s", p->name);
    }
    return 0;
}

void model_prim_free(model_primitive *p)
{
    free(p->spatial_mean);
    free(p->spatial_comp);
    free(p->temporal_mean);
    free(p->temporal_comp);
    p->spatial_mean = p->spatial_comp = p->temporal_mean = p->temporal_comp = NULL;
    gmm_free(&p->density);
    cluster_tree_free(&p->tree);
}

void model_free(motion_model *m)
{
    for (int i = 0; i < m->nprims; i++) model_prim_free(&m->prims[i]);
    free(m->prims);
    free(m->edges);
    skel_free(&m->skel);
    model_init(m);
}

int model_find(const motion_model *m, const char *name)
{
    for (int i = 0; i < m->nprims; i++)
        if (strcmp(m->prims[i].name, name) == 0) return i;
    return -1;
}

/* ------------------------------------------------------------ validation */

static int all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int name_ok(const char *s)
{
    size_t n = strnlen(s, MODEL_NAME_MAX);
    return n > 0 && n < MODEL_NAME_MAX;
}

/* Re-reports the first error of a checker that knows nothing of the file. */
static int forward_error(diag_sink *d, const char *file, const char *prim, const diag_sink *inner)
{
    for (size_t i = 0; i < inner->count; i++)
        if (inner->items[i].level == DIAG_ERROR)
            return diag_error(d, file, 0, 0, "primitive %s: %s", prim, inner->items[i].message);
    return diag_error(d, file, 0, 0, "primitive %s: invalid", prim);
}

static int validate_prim(const motion_model *m, const model_primitive *p, const char *file, diag_sink *d)
{
    if (!name_ok(p->name) || !name_ok(p->action) || !name_ok(p->primitive))
        return diag_error(d, file, 0, 0, "primitive with an empty or overlong name");
    if (p->type < MODEL_PRIM_START || p->type > MODEL_PRIM_END)
        return diag_error(d, file, 0, 0, "primitive %s: bad type %d", p->name, (int)p->type);
    if (p->nframes < 5 || p->ndims != 3 + 4 * m->skel.njoints || p->ncoefs < 4 || p->ncoefs > p->nframes ||
        p->nspatial < 1 || p->nspatial > p->ncoefs * p->ndims || p->ntcoefs < 4 || p->ntcoefs > p->nframes - 1 ||
        p->ntemporal < 0 || p->ntemporal > p->ntcoefs)
        return diag_error(d, file, 0, 0,
                          "primitive %s: inconsistent sizes (frames %d, dims %d, coefs %d, spatial %d, temporal "
                          "coefs %d, temporal %d)",
                          p->name, p->nframes, p->ndims, p->ncoefs, p->nspatial, p->ntcoefs, p->ntemporal);
    size_t spatial = (size_t)p->ncoefs * p->ndims;
    if (!all_finite(p->spatial_mean, spatial) || !all_finite(p->spatial_comp, spatial * p->nspatial) ||
        !all_finite(p->temporal_mean, (size_t)p->ntcoefs) ||
        !all_finite(p->temporal_comp, (size_t)p->ntcoefs * p->ntemporal) || !isfinite(p->temporal_scale) ||
        p->temporal_scale <= 0)
        return diag_error(d, file, 0, 0, "primitive %s: non-finite basis or mean", p->name);
    if (p->nlabels < 0 || p->nlabels > MODEL_MAX_LABELS)
        return diag_error(d, file, 0, 0, "primitive %s: %d labels", p->name, p->nlabels);
    for (int i = 0; i < p->nlabels; i++)
        if (!name_ok(p->labels[i].name) || !(p->labels[i].time >= 0 && p->labels[i].time <= p->nframes - 1))
            return diag_error(d, file, 0, 0, "primitive %s: label %d is off the canonical timeline", p->name, i);
    if (p->density.d != model_latent_dim(p) || p->density.k < 1)
        return diag_error(d, file, 0, 0, "primitive %s: GMM of dimension %d for a latent space of %d", p->name,
                          p->density.d, model_latent_dim(p));
    diag_sink inner;
    diag_sink_init(&inner);
    gmm g = p->density; /* gmm_prepare only rewrites log_coef, which it owns */
    int rc = gmm_prepare(&g, &inner);
    if (rc) forward_error(d, file, p->name, &inner);
    diag_sink_free(&inner);
    if (rc) return -1;
    if (p->tree.dim != model_latent_dim(p))
        return diag_error(d, file, 0, 0, "primitive %s: cluster tree of dimension %d for a latent space of %d",
                          p->name, p->tree.dim, model_latent_dim(p));
    cluster_tree t = p->tree; /* validate only sets max_children, derived from the nodes */
    diag_sink tinner;
    diag_sink_init(&tinner);
    rc = cluster_tree_validate(&t, &tinner);
    if (rc) forward_error(d, file, p->name, &tinner);
    diag_sink_free(&tinner);
    if (rc) return -1;
    const model_stats *s = &p->stats;
    const double reals[] = {s->aic,           s->bic,          s->mean_loglik, s->loglik_p5, s->median_step_cm,
                            s->median_heading_deg, s->median_frames};
    if (s->nsamples < 1 || s->gmm_k != p->density.k || s->ncontacts < 0 || !all_finite(reals, 7) ||
        !vec3_isfinite(s->contact_min_cm) || !vec3_isfinite(s->contact_max_cm))
        return diag_error(d, file, 0, 0, "primitive %s: bad statistics", p->name);
    return 0;
}

int model_validate(const motion_model *m, const char *file, diag_sink *d)
{
    if (m->skel.njoints < 1 || !m->skel.joints) return diag_error(d, file, 0, 0, "model has no skeleton");
    for (int j = 0; j < m->skel.njoints; j++) {
        const skel_joint *jt = &m->skel.joints[j];
        if (jt->parent >= j || (j > 0 && jt->parent < 0) || (j == 0 && jt->parent != -1) ||
            !vec3_isfinite(jt->offset))
            return diag_error(d, file, 0, 0, "model skeleton: joint %d (%s) is not parents-first", j, jt->name);
    }
    if (m->root_joint < 0 || m->root_joint >= m->skel.njoints)
        return diag_error(d, file, 0, 0, "model root joint %d out of range", m->root_joint);
    if (!(m->fps > 0) || m->nprims < 1 || !m->prims)
        return diag_error(d, file, 0, 0, "model has no primitives or a bad frame rate");
    for (int i = 0; i < m->nprims; i++) {
        if (validate_prim(m, &m->prims[i], file, d)) return -1;
        for (int k = 0; k < i; k++)
            if (strcmp(m->prims[k].name, m->prims[i].name) == 0)
                return diag_error(d, file, 0, 0, "primitive %s appears twice", m->prims[i].name);
    }
    for (int e = 0; e < m->nedges; e++) {
        const model_edge *ed = &m->edges[e];
        if (ed->from < 0 || ed->from >= m->nprims || ed->to < 0 || ed->to >= m->nprims)
            return diag_error(d, file, 0, 0, "graph edge %d names a missing primitive", e);
        if (e > 0 && (ed->from < ed[-1].from || (ed->from == ed[-1].from && ed->to <= ed[-1].to)))
            return diag_error(d, file, 0, 0, "graph edges are not sorted and unique at %d", e);
    }
    return 0;
}

/* ------------------------------------------------------------ decoding */

typedef struct {
    bspline *spatial;  /* ncoefs over [0, nframes - 1] */
    bspline *temporal; /* ntcoefs over [1, nframes - 1] */
} prim_bases;

struct model_decoder {
    const motion_model *m;
    prim_bases *bases;
    double *coefs;  /* [max ncoefs * ndims] */
    double *tcoefs; /* [max ntcoefs] */
    double *warp;   /* [max nframes] t(u) */
    double *basis;  /* [max(ncoefs, ntcoefs)] */
    double *params; /* [ndims] */
    int cached_prim; /* prim whose coefs/warp are current for cached_x */
    double *cached_x;
    int cached_dim;
};

void model_decoder_destroy(model_decoder *dec)
{
    if (!dec) return;
    if (dec->bases)
        for (int i = 0; i < dec->m->nprims; i++) {
            bspline_destroy(dec->bases[i].spatial);
            bspline_destroy(dec->bases[i].temporal);
        }
    free(dec->bases);
    free(dec->coefs);
    free(dec->tcoefs);
    free(dec->warp);
    free(dec->basis);
    free(dec->params);
    free(dec->cached_x);
    free(dec);
}

model_decoder *model_decoder_create(const motion_model *m, diag_sink *d)
{
    model_decoder *dec = calloc(1, sizeof *dec);
    if (!dec) {
        diag_error(d, NULL, 0, 0, "out of memory for a model decoder");
        return NULL;
    }
    dec->m = m;
    dec->cached_prim = -1;
    size_t max_c = 0, max_t = 0, max_f = 0, max_b = 0, max_x = 0;
    dec->bases = calloc((size_t)m->nprims, sizeof *dec->bases);
    int ok = dec->bases != NULL;
    for (int i = 0; ok && i < m->nprims; i++) {
        const model_primitive *p = &m->prims[i];
        dec->bases[i].spatial = bspline_create(p->ncoefs, 0, p->nframes - 1, d);
        dec->bases[i].temporal = bspline_create(p->ntcoefs, 1, p->nframes - 1, d);
        ok = dec->bases[i].spatial && dec->bases[i].temporal;
        size_t c = (size_t)p->ncoefs * p->ndims;
        if (c > max_c) max_c = c;
        if ((size_t)p->ntcoefs > max_t) max_t = (size_t)p->ntcoefs;
        if ((size_t)p->nframes > max_f) max_f = (size_t)p->nframes;
        size_t b = (size_t)(p->ncoefs > p->ntcoefs ? p->ncoefs : p->ntcoefs);
        if (b > max_b) max_b = b;
        if ((size_t)model_latent_dim(p) > max_x) max_x = (size_t)model_latent_dim(p);
    }
    if (ok) {
        dec->coefs = malloc(max_c * sizeof(double));
        dec->tcoefs = malloc(max_t * sizeof(double));
        dec->warp = malloc(max_f * sizeof(double));
        dec->basis = malloc(max_b * sizeof(double));
        dec->params = malloc((size_t)(3 + 4 * m->skel.njoints) * sizeof(double));
        dec->cached_x = malloc(max_x * sizeof(double));
        ok = dec->coefs && dec->tcoefs && dec->warp && dec->basis && dec->params && dec->cached_x;
        if (!ok) diag_error(d, NULL, 0, 0, "out of memory for a model decoder");
    }
    if (!ok) {
        model_decoder_destroy(dec);
        return NULL;
    }
    return dec;
}

/* Spatial coefficients and warp of x, computed once per (prim, x). */
static void prepare(model_decoder *dec, int prim, const double *x)
{
    const model_primitive *p = &dec->m->prims[prim];
    int dim = model_latent_dim(p);
    if (dec->cached_prim == prim && memcmp(dec->cached_x, x, (size_t)dim * sizeof *x) == 0) return;
    size_t nc = (size_t)p->ncoefs * p->ndims;
    memcpy(dec->coefs, p->spatial_mean, nc * sizeof(double));
    for (int k = 0; k < p->nspatial; k++) {
        const double *row = p->spatial_comp + (size_t)k * nc;
        double xk = x[k];
        for (size_t i = 0; i < nc; i++) dec->coefs[i] += xk * row[i];
    }
    memcpy(dec->tcoefs, p->temporal_mean, (size_t)p->ntcoefs * sizeof(double));
    for (int k = 0; k < p->ntemporal; k++) {
        const double *row = p->temporal_comp + (size_t)k * p->ntcoefs;
        double xk = x[p->nspatial + k] / p->temporal_scale;
        for (int i = 0; i < p->ntcoefs; i++) dec->tcoefs[i] += xk * row[i];
    }
    bspline *tb = dec->bases[prim].temporal;
    dec->warp[0] = 0;
    for (int u = 1; u < p->nframes; u++) {
        double z;
        bspline_eval(tb, dec->tcoefs, 1, u, &z);
        double rate = exp(z);
        if (!(rate >= MODEL_WARP_MIN_RATE)) rate = MODEL_WARP_MIN_RATE; /* also catches NaN */
        if (rate > MODEL_WARP_MAX_RATE) rate = MODEL_WARP_MAX_RATE;
        dec->warp[u] = dec->warp[u - 1] + rate;
    }
    memcpy(dec->cached_x, x, (size_t)dim * sizeof *x);
    dec->cached_prim = prim;
}

static int nframes_of_warp(const model_decoder *dec, const model_primitive *p)
{
    return (int)lround(dec->warp[p->nframes - 1]) + 1;
}

int model_decode_nframes(model_decoder *dec, int prim, const double *x)
{
    prepare(dec, prim, x);
    return nframes_of_warp(dec, &dec->m->prims[prim]);
}

void model_params_to_pose(const motion_model *m, const double *params, vec3 *trans, quat *rot)
{
    for (int j = 0; j < m->skel.njoints; j++) {
        trans[j] = m->skel.joints[j].offset;
        const double *q = params + 3 + 4 * j;
        rot[j] = quat_normalize(quat_make(q[0], q[1], q[2], q[3]));
    }
    trans[m->root_joint] = vec3_make(params[0] * 100.0, params[1] * 100.0, params[2] * 100.0);
}

static void eval_params(model_decoder *dec, int prim, double u)
{
    const model_primitive *p = &dec->m->prims[prim];
    bspline *sb = dec->bases[prim].spatial;
    bspline_basis(sb, u, dec->basis);
    int nd = p->ndims;
    memset(dec->params, 0, (size_t)nd * sizeof(double));
    for (int i = 0; i < p->ncoefs; i++) {
        double b = dec->basis[i];
        if (b == 0) continue;
        const double *row = dec->coefs + (size_t)i * nd;
        for (int k = 0; k < nd; k++) dec->params[k] += b * row[k];
    }
}

void model_decode_canonical(model_decoder *dec, int prim, const double *x, double *params)
{
    const model_primitive *p = &dec->m->prims[prim];
    prepare(dec, prim, x);
    for (int u = 0; u < p->nframes; u++) {
        eval_params(dec, prim, u);
        memcpy(params + (size_t)u * p->ndims, dec->params, (size_t)p->ndims * sizeof(double));
    }
}

/* Canonical time at clip time k of a warp scaled to end at n - 1. */
static double canonical_time(const double *warp, int nframes, double scale, double k, int *seg)
{
    while (*seg < nframes - 2 && warp[*seg + 1] * scale < k) (*seg)++;
    double a = warp[*seg] * scale, b = warp[*seg + 1] * scale;
    double f = b > a ? (k - a) / (b - a) : 0;
    if (f < 0) f = 0;
    if (f > 1) f = 1;
    return *seg + f;
}

int model_decode(model_decoder *dec, int prim, const double *x, motion *out, int first, int *label_frames)
{
    const motion_model *m = dec->m;
    const model_primitive *p = &m->prims[prim];
    prepare(dec, prim, x);
    int n = nframes_of_warp(dec, p);
    if (first < 0 || out->njoints != m->skel.njoints || out->nframes < first + n) return -1;
    double scale = (n - 1) / dec->warp[p->nframes - 1];
    int seg = 0;
    for (int k = 0; k < n; k++) {
        double u = canonical_time(dec->warp, p->nframes, scale, k, &seg);
        eval_params(dec, prim, u);
        vec3 *tr = motion_trans(out, first + k);
        quat *rot = motion_rot(out, first + k);
        model_params_to_pose(m, dec->params, tr, rot);
        if (k > 0) {
            const quat *prev = motion_rot(out, first + k - 1);
            for (int j = 0; j < m->skel.njoints; j++) rot[j] = quat_hemisphere(rot[j], prev[j]);
        }
    }
    if (label_frames)
        for (int i = 0; i < p->nlabels; i++) {
            double t = p->labels[i].time;
            int u0 = (int)floor(t);
            if (u0 >= p->nframes - 1) u0 = p->nframes - 2;
            double w = dec->warp[u0] + (t - u0) * (dec->warp[u0 + 1] - dec->warp[u0]);
            int f = (int)lround(w * scale);
            label_frames[i] = f < 0 ? 0 : f >= n ? n - 1 : f;
        }
    return n;
}

int model_standing_pose(const motion_model *m, model_decoder *dec, vec3 *trans, quat *rot)
{
    int prim = -1;
    for (int i = 0; i < m->nprims; i++)
        if (m->prims[i].type == MODEL_PRIM_START &&
            (prim < 0 || m->prims[i].stats.nsamples > m->prims[prim].stats.nsamples))
            prim = i;
    if (prim < 0) return -1;
    const model_primitive *p = &m->prims[prim];
    double *params = malloc((size_t)p->nframes * p->ndims * sizeof *params);
    if (!params) return -1;
    model_decode_canonical(dec, prim, p->density.means, params);
    model_params_to_pose(m, params, trans, rot);
    free(params);
    return 0;
}
