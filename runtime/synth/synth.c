/* synth.c — graph walk, latent optimisation, seams and assembly (see synth.h). */
#include "runtime/synth/synth_int.h"

#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "runtime/core/bspline.h"
#include "runtime/core/rng.h"
#include "runtime/synth/footlock.h"
#include "runtime/synth/solver.h"

#define MAX_OPTIONS 16       /* graph successors tried per step */
#define MAX_WINDOW 8
#define MAX_LATENT 256       /* scratch bound on a primitive's latent dimension (<= SOLVER_SMALL_MAX) */
#define SYNTH_SIGMA_GROUND_CM 1.0 /* an ankle's height at a reach's contact, from the mean motion's */
#define SYNTH_SHORT_STEP_SHARE 0.75 /* a sidestep shorter than this share of the captured one is stepped on the spot */
#define SYNTH_SETTLE_FRAMES 6  /* a composed hold's first frames: the motion decelerating to rest */
/* ... travelling no further than this: a primitive's last frame can jump (a decoded
 * clip's end), and coming to rest must not carry that jump on */
#define SYNTH_SETTLE_MAX_DEG 4.0
#define SYNTH_SETTLE_MAX_CM 3.0
#define SYNTH_PATH_END_CM 3.0   /* a path's end missed by more (or its facing by SYNTH_PATH_END_DEG) ... */
#define SYNTH_PATH_END_DEG 5.0  /* ... is reached by stepping on the spot */
#define SYNTH_SHORT_PATH_CM 45.0
/* A path leaving more than this off the facing is faced on the spot first: the
 * captured steps turn some 35 degrees each, and the naturalness floor keeps
 * them from turning much more (a sharp first step would drag the walk off the
 * path).  The direction is that to the first path point this far away. */
#define SYNTH_FACE_PATH_DEG 45.0
#define SYNTH_FACE_PATH_AHEAD_CM 40.0
#define SYNTH_PATH_FIX_MAX_CM 80.0 /* farther misses are left to the warning (a few steps on the spot at most) */ /* walks shorter than this are stepped on the spot (the shortest captured step is ~30 cm) */
#define SCREEN_MARGIN 8.0    /* step options refined: initial cost (-log-likelihood units) within this of the best */

void synth_options_default(synth_options *o)
{
    o->seed = SYNTH_DEFAULT_SEED;
    o->beam = 3;
    o->samples = 4;
    o->window = 3;
    o->max_iterations = 50;
    o->ik = 1;
    o->footlock = 1;
}

double synth_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The angle in [-pi, pi]. */
double synth_wrap_angle(double a) { return remainder(a, 2 * GEOM_PI); }

/* Facing of a rotation: where it turns +Z, as an angle about +Y from +Z toward +X. */
static double heading_of(quat q)
{
    vec3 f = quat_rotate(q, vec3_make(0, 0, 1));
    return atan2(f.x, f.z);
}

/* Floor-plane rotation by a about +Y: +Z goes to (sin a, 0, cos a). */
static vec3 rot_y(double a, vec3 v)
{
    double c = cos(a), s = sin(a);
    return vec3_make(c * v.x + s * v.z, v.y, -s * v.x + c * v.z);
}

/* ================================================================ context */

/* Per primitive: spline bases for linear maps and the latent box. */
typedef struct prim_aux {
    bspline *spatial, *temporal;
    double *lo, *hi; /* [dim] latent bounds */
    double *node_ll, *sample_ll; /* GMM log density of the tree's points, NAN until needed */
    double *node_turn, *sample_turn; /* their facing change (prim_turn), NAN until needed */
    double *mean0, *M0, *mean1, *M1; /* lin_at the first and last frame, NULL until needed */
} prim_aux;

static int mbuf_reserve(mbuf *b, int n)
{
    if (n <= b->cap) return 0;
    int cap = b->cap ? b->cap : 256;
    while (cap < n) cap *= 2;
    vec3 *t = realloc(b->trans, (size_t)cap * b->nj * sizeof *t);
    if (!t) return -1;
    b->trans = t;
    quat *r = realloc(b->rot, (size_t)cap * b->nj * sizeof *r);
    if (!r) return -1;
    b->rot = r;
    b->cap = cap;
    return 0;
}

int synth_reserve(synth_ctx *c, int nframes) { return mbuf_reserve(&c->out, nframes); }

void *synth_grow(void **items, int *n, int *cap, size_t size)
{
    if (*n == *cap) {
        int nc = *cap ? 2 * *cap : 16;
        void *ni = realloc(*items, (size_t)nc * size);
        if (!ni) return NULL;
        *items = ni;
        *cap = nc;
    }
    void *e = (char *)*items + (size_t)*n * size;
    memset(e, 0, size);
    (*n)++;
    return e;
}


/* Affine map of a primitive's frame parameters at canonical time u:
 * params = mean[nd] + M[nd x nspatial] s. */
static void lin_at(synth_ctx *c, int prim, double u, double *mean, double *M)
{
    const model_primitive *p = &c->m->prims[prim];
    int nd = p->ndims, nsp = p->nspatial;
    size_t nc = (size_t)p->ncoefs * nd;
    bspline_basis(c->aux[prim].spatial, u, c->basis);
    memset(mean, 0, (size_t)nd * sizeof *mean);
    if (M) memset(M, 0, (size_t)nd * nsp * sizeof *M);
    for (int i = 0; i < p->ncoefs; i++) {
        double b = c->basis[i];
        if (b == 0) continue;
        const double *mr = p->spatial_mean + (size_t)i * nd;
        for (int k = 0; k < nd; k++) mean[k] += b * mr[k];
        if (!M) continue;
        for (int s = 0; s < nsp; s++) {
            const double *cr = p->spatial_comp + (size_t)s * nc + (size_t)i * nd;
            for (int k = 0; k < nd; k++) M[(size_t)k * nsp + s] += b * cr[k];
        }
    }
}

/* Clip frames per canonical frame at canonical time u for latent x. */
static double warp_rate(synth_ctx *c, int prim, const double *x, double u)
{
    const model_primitive *p = &c->m->prims[prim];
    bspline_basis(c->aux[prim].temporal, u, c->basis);
    double z = 0;
    for (int i = 0; i < p->ntcoefs; i++) {
        double coef = p->temporal_mean[i];
        for (int k = 0; k < p->ntemporal; k++)
            coef += x[p->nspatial + k] / p->temporal_scale * p->temporal_comp[(size_t)k * p->ntcoefs + i];
        z += c->basis[i] * coef;
    }
    double r = exp(z);
    if (!(r >= MODEL_WARP_MIN_RATE)) r = MODEL_WARP_MIN_RATE;
    if (r > MODEL_WARP_MAX_RATE) r = MODEL_WARP_MAX_RATE;
    return r;
}

static void apply_lin(const double *mean, const double *M, int nd, int nsp, const double *s, double *out)
{
    for (int k = 0; k < nd; k++) {
        double v = mean[k];
        const double *row = M + (size_t)k * nsp;
        for (int j = 0; j < nsp; j++) v += row[j] * s[j];
        out[k] = v;
    }
}

/* ================================================================ problems */

/* What a primitive must continue from: the previous frame's local rotations
 * (root: world), their change per frame, and the hips' world height. */
typedef struct {
    quat q[SKEL_MAX_JOINTS];
    quat v[SKEL_MAX_JOINTS];
    double root_y;
} seam_state;

typedef struct {
    int joint;
    vec3 target;
    unsigned mask;
    double sigma;
    double *mean, *M; /* params at the label's canonical time */
    int *chain, nchain; /* the joint and its ancestors, parents first: all its position depends on */
    double u;         /* that time */
    int has_time;
    double frame;     /* the clip frame (from the primitive's start) the label should fall on */
} key_term;

/* One primitive's optimisation problem (a step or a reach). */
typedef struct {
    synth_ctx *c;
    int prim, dim, nsp, nd;
    vec3 anchor;       /* world hips floor point where the primitive starts */
    double heading;    /* its placement heading */
    /* the linear maps at the start and end (the primitive's, shared) */
    const double *mean0, *M0, *mean1, *M1;
    /* step target */
    int has_pos;
    double tx, tz, sigma_pos;
    int has_face;
    double tface, sigma_face;
    /* keyframes */
    int nkeys;
    key_term keys[MAX_KEYS];
    /* seam: params at canonical time u1 (clip frame 1) */
    int has_seam;
    const seam_state *seam; /* read only while the guess sets the seam term up */
    double *mean_u1, *M_u1;
    /* the seam residual is affine in s; the solver gets its compressed form
     * L^T s + w with L L^T = A^T A (A its Jacobian), |.|^2 + seam_c = |A s + b|^2 */
    double *seam_L, *seam_w, seam_c;
    /* naturalness */
    int comp;
    double *linv; /* [dim x dim] L_comp^-1 */
    double *mu;
    /* scratch */
    double *params, *params1;
    vec3 *gpos;
    quat *grot;
} prim_problem;

static void *xcalloc(size_t n, size_t size, int *ok)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) *ok = 0;
    return p;
}

static void problem_free(prim_problem *pp)
{
    free(pp->mean_u1);
    free(pp->M_u1);
    free(pp->seam_L);
    free(pp->seam_w);
    for (int k = 0; k < pp->nkeys; k++) {
        free(pp->keys[k].mean);
        free(pp->keys[k].M);
        free(pp->keys[k].chain);
    }
    free(pp->linv);
    free(pp->params);
    free(pp->params1);
    free(pp->gpos);
    free(pp->grot);
    memset(pp, 0, sizeof *pp);
}

static int problem_init(prim_problem *pp, synth_ctx *c, int prim, vec3 anchor, double heading)
{
    memset(pp, 0, sizeof *pp);
    const model_primitive *p = &c->m->prims[prim];
    pp->c = c;
    pp->prim = prim;
    pp->dim = model_latent_dim(p);
    pp->nsp = p->nspatial;
    pp->nd = p->ndims;
    pp->anchor = anchor;
    pp->heading = heading;
    int ok = 1;
    size_t nd = (size_t)pp->nd, nm = nd * pp->nsp;
    pp->linv = xcalloc((size_t)pp->dim * pp->dim, sizeof(double), &ok);
    pp->params = xcalloc(nd, sizeof(double), &ok);
    pp->params1 = xcalloc(nd, sizeof(double), &ok);
    pp->gpos = xcalloc((size_t)c->nj, sizeof(vec3), &ok);
    pp->grot = xcalloc((size_t)c->nj, sizeof(quat), &ok);
    if (!ok) {
        problem_free(pp);
        return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    prim_aux *ax = &c->aux[prim];
    if (!ax->M1) {
        ax->mean0 = xcalloc(nd, sizeof(double), &ok);
        ax->M0 = xcalloc(nm, sizeof(double), &ok);
        ax->mean1 = xcalloc(nd, sizeof(double), &ok);
        ax->M1 = xcalloc(nm, sizeof(double), &ok);
        if (!ok) {
            free(ax->mean0);
            free(ax->M0);
            free(ax->mean1);
            free(ax->M1);
            ax->mean0 = ax->M0 = ax->mean1 = ax->M1 = NULL;
            problem_free(pp);
            return diag_error(c->d, NULL, 0, 0, "out of memory");
        }
        lin_at(c, prim, 0, ax->mean0, ax->M0);
        lin_at(c, prim, p->nframes - 1, ax->mean1, ax->M1);
    }
    pp->mean0 = ax->mean0;
    pp->M0 = ax->M0;
    pp->mean1 = ax->mean1;
    pp->M1 = ax->M1;
    return 0;
}

static int problem_add_key(prim_problem *pp, int joint, ir_point target, double u, double sigma)
{
    if (pp->nkeys == MAX_KEYS) return diag_error(pp->c->d, NULL, 0, 0, "too many keyframes on one primitive");
    key_term *k = &pp->keys[pp->nkeys];
    int ok = 1;
    k->mean = xcalloc((size_t)pp->nd, sizeof(double), &ok);
    k->M = xcalloc((size_t)pp->nd * pp->nsp, sizeof(double), &ok);
    k->chain = xcalloc((size_t)pp->c->nj, sizeof(int), &ok);
    if (!ok) {
        free(k->mean);
        free(k->M);
        free(k->chain);
        return diag_error(pp->c->d, NULL, 0, 0, "out of memory");
    }
    pp->nkeys++;
    k->joint = joint;
    const skeleton *sk = &pp->c->m->skel;
    k->nchain = 0;
    for (int j = joint; j >= 0; j = sk->joints[j].parent) k->nchain++;
    int at = k->nchain;
    for (int j = joint; j >= 0; j = sk->joints[j].parent) k->chain[--at] = j;
    k->target = target.p;
    k->mask = target.mask;
    k->sigma = sigma;
    k->u = u;
    lin_at(pp->c, pp->prim, u, k->mean, k->M);
    return 0;
}

/* The clip frame (not rounded) canonical time u falls on for latent x: the
 * warp t(u) as model_decode builds it, without its rescaling to a whole frame
 * count (within half a frame; keeping the function smooth for the solver). */
static double warp_frame(synth_ctx *c, int prim, const double *x, double u)
{
    const model_primitive *p = &c->m->prims[prim];
    int u0 = (int)floor(u);
    if (u0 >= p->nframes - 1) u0 = p->nframes - 2;
    double t = 0;
    for (int k = 1; k <= u0; k++) t += warp_rate(c, prim, x, k);
    return t + (u - u0) * warp_rate(c, prim, x, u0 + 1);
}

static int res_seam(void *user, const double *const *params, double *r, double **jac);
static int seam_count(const synth_ctx *c);

/* Sets up the seam term at x: the linear maps at clip frame 1 (warp fixed at x)
 * and the compressed residual (see prim_problem). */
static int problem_set_seam(prim_problem *pp, const double *x)
{
    int ok = 1, nsp = pp->nsp, dim = pp->dim, n = seam_count(pp->c);
    pp->mean_u1 = xcalloc((size_t)pp->nd, sizeof(double), &ok);
    pp->M_u1 = xcalloc((size_t)pp->nd * nsp, sizeof(double), &ok);
    pp->seam_L = xcalloc((size_t)nsp * nsp, sizeof(double), &ok);
    pp->seam_w = xcalloc((size_t)nsp, sizeof(double), &ok);
    double *J = malloc((size_t)n * dim * sizeof *J), *r = malloc((size_t)n * sizeof *r); /* res_seam fills them */
    if (!J || !r) ok = 0;
    if (!ok) {
        free(J);
        free(r);
        return diag_error(pp->c->d, NULL, 0, 0, "out of memory");
    }
    /* clip frame 1 sits at canonical time 1 / rate near the start */
    double u1 = 1.0 / warp_rate(pp->c, pp->prim, x, 1.0);
    lin_at(pp->c, pp->prim, u1, pp->mean_u1, pp->M_u1);
    const double *pv[1] = {x};
    double *jv[1] = {J};
    res_seam(pp, pv, r, jv);
    /* b = r(x) - A x; A^T A, A^T b, b^T b over the spatial columns */
    double *H = pp->seam_L, *g = pp->seam_w, trace = 0;
    pp->seam_c = 0;
    for (int i = 0; i < n; i++) {
        const double *row = J + (size_t)i * dim;
        double b = r[i];
        for (int k = 0; k < nsp; k++) b -= row[k] * x[k];
        pp->seam_c += b * b;
        for (int k = 0; k < nsp; k++) {
            g[k] += row[k] * b;
            for (int l = 0; l <= k; l++) H[k * nsp + l] += row[k] * row[l];
        }
    }
    for (int k = 0; k < nsp; k++) trace += H[k * nsp + k];
    /* in place: H -> its lower Cholesky factor (a tiny ridge keeps rank-deficient A factorable) */
    double ridge = 1e-12 * (trace > 0 ? trace : 1.0);
    for (int k = 0; k < nsp; k++) {
        for (int l = 0; l <= k; l++) {
            double v = H[k * nsp + l] + (k == l ? ridge : 0.0);
            for (int t = 0; t < l; t++) v -= H[k * nsp + t] * H[l * nsp + t];
            H[k * nsp + l] = k == l ? sqrt(v > ridge ? v : ridge) : v / H[l * nsp + l];
        }
        for (int l = k + 1; l < nsp; l++) H[k * nsp + l] = 0;
    }
    /* w = L^-1 g */
    for (int k = 0; k < nsp; k++) {
        double v = g[k];
        for (int t = 0; t < k; t++) v -= H[k * nsp + t] * g[t];
        g[k] = v / H[k * nsp + k];
    }
    for (int k = 0; k < nsp; k++) pp->seam_c -= g[k] * g[k];
    free(J);
    free(r);
    pp->has_seam = 1;
    return 0;
}

/* The compressed seam residual L^T s + w (nspatial values, analytic). */
static int res_seam_compressed(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    int nsp = pp->nsp, dim = pp->dim;
    const double *s = params[0], *L = pp->seam_L;
    for (int i = 0; i < nsp; i++) {
        double v = pp->seam_w[i];
        for (int k = i; k < nsp; k++) v += L[k * nsp + i] * s[k];
        r[i] = v;
    }
    if (jac && jac[0])
        for (int i = 0; i < nsp; i++)
            for (int k = 0; k < dim; k++) jac[0][(size_t)i * dim + k] = k >= i && k < nsp ? L[k * nsp + i] : 0.0;
    return 0;
}

/* Dominant component at x and its inverse factor for the naturalness residual. */
static void problem_set_natural(prim_problem *pp, const double *x)
{
    const gmm *g = &pp->c->m->prims[pp->prim].density;
    int d = g->d, best = 0;
    double best_ll = -HUGE_VAL;
    double *r = pp->linv; /* scratch before it is filled */
    for (int k = 0; k < g->k; k++) {
        gmm_residual(g, k, x, r);
        double q = 0;
        for (int i = 0; i < d; i++) q += r[i] * r[i];
        double ll = g->log_coef[k] - 0.5 * q;
        if (ll > best_ll) {
            best_ll = ll;
            best = k;
        }
    }
    pp->comp = best;
    pp->mu = g->means + (size_t)best * d;
    const double *L = g->chol + (size_t)best * d * d;
    /* columns of L^-1 by forward substitution */
    for (int col = 0; col < d; col++)
        for (int i = 0; i < d; i++) {
            double v = i == col ? 1.0 : 0.0;
            for (int k = col; k < i; k++) v -= L[i * d + k] * pp->linv[k * d + col];
            pp->linv[i * d + col] = i >= col ? v / L[i * d + i] : 0.0;
        }
}

/* ---------------------------------------------------------------- residuals */

/* Hips floor displacement of the step in its own frame, cm: affine in the spatial latent. */
static void step_delta(const prim_problem *pp, const double *s, double *dx, double *dz)
{
    double x = 0, z = 0;
    for (int j = 0; j < pp->nsp; j++) {
        x += (pp->M1[j] - pp->M0[j]) * s[j];
        z += (pp->M1[2 * pp->nsp + j] - pp->M0[2 * pp->nsp + j]) * s[j];
    }
    *dx = 100.0 * (x + pp->mean1[0] - pp->mean0[0]);
    *dz = 100.0 * (z + pp->mean1[2] - pp->mean0[2]);
}

static void step_end(const prim_problem *pp, const double *s, double *ex, double *ez)
{
    double dx, dz;
    step_delta(pp, s, &dx, &dz);
    vec3 w = rot_y(pp->heading, vec3_make(dx, 0, dz));
    *ex = pp->anchor.x + w.x;
    *ez = pp->anchor.z + w.z;
}

static int res_pos(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    double ex, ez;
    step_end(pp, params[0], &ex, &ez);
    r[0] = (ex - pp->tx) / pp->sigma_pos;
    r[1] = (ez - pp->tz) / pp->sigma_pos;
    if (jac && jac[0]) {
        double c = cos(pp->heading), sn = sin(pp->heading), k = 100.0 / pp->sigma_pos;
        int nsp = pp->nsp;
        for (int j = 0; j < pp->dim; j++) {
            double ax = 0, az = 0;
            if (j < nsp) {
                ax = pp->M1[j] - pp->M0[j];
                az = pp->M1[2 * nsp + j] - pp->M0[2 * nsp + j];
            }
            jac[0][j] = k * (c * ax + sn * az);
            jac[0][pp->dim + j] = k * (-sn * ax + c * az);
        }
    }
    return 0;
}

/* Body facing of a pose given by frame parameters (the primitive's own frame):
 * forward kinematics of just the joints the facing needs, from facing_chain[from]
 * on (the entries before it must hold this pose's values already). */
static double params_facing(const prim_problem *pp, const double *params, int from)
{
    const synth_ctx *c = pp->c;
    const skeleton *sk = &c->m->skel;
    for (int i = from; i < c->nfacing_chain; i++) {
        int j = c->facing_chain[i], par = sk->joints[j].parent;
        vec3 t = j == c->root ? vec3_make(100.0 * params[0], 100.0 * params[1], 100.0 * params[2]) : sk->joints[j].offset;
        pp->gpos[j] = par < 0 ? t : vec3_add(pp->gpos[par], quat_rotate(pp->grot[par], t));
        if (!c->facing_rot[i]) continue;
        const double *q = params + 3 + 4 * j;
        quat r = quat_normalize(quat_make(q[0], q[1], q[2], q[3]));
        pp->grot[j] = par < 0 ? r : quat_mul(pp->grot[par], r);
    }
    return synth_body_facing(c, pp->gpos, pp->grot);
}

/* The body facing at the primitive's last frame in its own frame (its first
 * frame faces +Z, as training normalised it): the step's facing change.  With
 * grad, also its gradient over the latent: the parameters are linear in s
 * (analytic), the few of them the facing depends on (rotations of the facing
 * joints' ancestors) are differentiated numerically. */
static double prim_turn_grad(const prim_problem *pp, const double *s, double *grad)
{
    const synth_ctx *c = pp->c;
    int nsp = pp->nsp;
    double *q = pp->params1;
    memcpy(q, pp->mean1, (size_t)pp->nd * sizeof *q);
    for (int f = 0; f < c->nfacing_params; f++) {
        int i = c->facing_params[f];
        const double *row = pp->M1 + (size_t)i * nsp;
        for (int j = 0; j < nsp; j++) q[i] += row[j] * s[j];
    }
    double t = params_facing(pp, q, 0);
    if (!grad) return t;
    for (int j = 0; j < pp->dim; j++) grad[j] = 0;
    /* a parameter of facing_chain[at] moves that joint and the ones after it only:
     * those are redone for the perturbed pose and then restored */
    vec3 gpos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    for (int k = 0; k < c->nfacing_chain; k++) {
        gpos[k] = pp->gpos[c->facing_chain[k]];
        grot[k] = pp->grot[c->facing_chain[k]];
    }
    for (int f = 0, at = 0; f < c->nfacing_params; f++) {
        int i = c->facing_params[f];
        while (c->facing_chain[at] != (i - 3) / 4) at++; /* both in joint order */
        /* forward differences: the map is smooth and the quaternion entries are O(1) */
        double keep = q[i], h = 1e-7;
        q[i] = keep + h;
        double dq = synth_wrap_angle(params_facing(pp, q, at) - t) / h;
        q[i] = keep;
        for (int k = at; k < c->nfacing_chain; k++) {
            pp->gpos[c->facing_chain[k]] = gpos[k];
            pp->grot[c->facing_chain[k]] = grot[k];
        }
        const double *row = pp->M1 + (size_t)i * nsp;
        for (int j = 0; j < nsp; j++) grad[j] += dq * row[j];
    }
    return t;
}

static double prim_turn(const prim_problem *pp, const double *s) { return prim_turn_grad(pp, s, NULL); }

/* The facing residual of a step turning the body by turn. */
static double face_residual(const prim_problem *pp, double turn)
{
    double k = SYNTH_FACING_CM_PER_RAD / pp->sigma_face;
    return synth_wrap_angle(pp->heading + turn - pp->tface) * k;
}

static int res_face(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    double k = SYNTH_FACING_CM_PER_RAD / pp->sigma_face;
    r[0] = face_residual(pp, prim_turn_grad(pp, params[0], jac && jac[0] ? jac[0] : NULL));
    if (jac && jac[0])
        for (int j = 0; j < pp->dim; j++) jac[0][j] *= k;
    return 0;
}

static int res_natural(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    int d = pp->dim;
    const double *s = params[0];
    for (int i = 0; i < d; i++) {
        double v = 0;
        for (int k = 0; k <= i; k++) v += pp->linv[i * d + k] * (s[k] - pp->mu[k]);
        r[i] = SYNTH_W_NATURAL * v;
    }
    if (jac && jac[0])
        for (int i = 0; i < d * d; i++) jac[0][i] = SYNTH_W_NATURAL * pp->linv[i];
    return 0;
}

static int seam_count(const synth_ctx *c) { return 8 * c->nj + 1; }


/* Continuity at the join: rotations (root in world) and their per-frame change. */
static int res_seam(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    const synth_ctx *c = pp->c;
    const seam_state *ss = pp->seam;
    const double *s = params[0];
    int nsp = pp->nsp, dim = pp->dim, nj = c->nj;
    apply_lin(pp->mean0, pp->M0, pp->nd, nsp, s, pp->params);
    apply_lin(pp->mean_u1, pp->M_u1, pp->nd, nsp, s, pp->params1);
    quat qy = quat_from_axis_angle(vec3_make(0, 1, 0), pp->heading);
    double *J = jac ? jac[0] : NULL;
    if (J) memset(J, 0, (size_t)seam_count(c) * dim * sizeof *J);
    for (int j = 0; j < nj; j++) {
        int o = 3 + 4 * j;
        const double *a = pp->params + o, *b = pp->params1 + o;
        quat q0 = quat_make(a[0], a[1], a[2], a[3]), q1 = quat_make(b[0], b[1], b[2], b[3]);
        if (j == c->root) {
            q0 = quat_mul(qy, q0);
            q1 = quat_mul(qy, q1);
        }
        double sign = quat_dot(q0, ss->q[j]) < 0 ? -1.0 : 1.0;
        double w0 = c->bone_cm[j] / SYNTH_SIGMA_SEAM_CM, w1 = c->bone_cm[j] / SYNTH_SIGMA_SEAM_VEL_CM;
        double d0[4] = {q0.w - sign * ss->q[j].w, q0.x - sign * ss->q[j].x, q0.y - sign * ss->q[j].y,
                        q0.z - sign * ss->q[j].z};
        double dv[4] = {q1.w - q0.w - sign * ss->v[j].w, q1.x - q0.x - sign * ss->v[j].x,
                        q1.y - q0.y - sign * ss->v[j].y, q1.z - q0.z - sign * ss->v[j].z};
        for (int i = 0; i < 4; i++) {
            r[8 * j + i] = w0 * d0[i];
            r[8 * j + 4 + i] = w1 * dv[i];
        }
        if (!J) continue;
        for (int i = 0; i < 4; i++) {
            const double *m0 = pp->M0 + (size_t)(o + i) * nsp, *m1 = pp->M_u1 + (size_t)(o + i) * nsp;
            double *j0 = J + (size_t)(8 * j + i) * dim, *j1 = J + (size_t)(8 * j + 4 + i) * dim;
            if (j == c->root) {
                /* q_y * q is linear in q: row i of its 4x4 left-multiplication matrix */
                double L[4][4] = {{qy.w, -qy.x, -qy.y, -qy.z},
                                  {qy.x, qy.w, -qy.z, qy.y},
                                  {qy.y, qy.z, qy.w, -qy.x},
                                  {qy.z, -qy.y, qy.x, qy.w}};
                for (int k = 0; k < nsp; k++) {
                    double g0 = 0, g1 = 0;
                    for (int t = 0; t < 4; t++) {
                        g0 += L[i][t] * pp->M0[(size_t)(o + t) * nsp + k];
                        g1 += L[i][t] * pp->M_u1[(size_t)(o + t) * nsp + k];
                    }
                    j0[k] = w0 * g0;
                    j1[k] = w1 * (g1 - g0);
                }
            } else {
                for (int k = 0; k < nsp; k++) {
                    j0[k] = w0 * m0[k];
                    j1[k] = w1 * (m1[k] - m0[k]);
                }
            }
        }
    }
    int last = 8 * nj;
    r[last] = (100.0 * pp->params[1] + pp->anchor.y - ss->root_y) / SYNTH_SIGMA_SEAM_CM;
    if (J)
        for (int k = 0; k < nsp; k++) J[(size_t)last * dim + k] = 100.0 * pp->M0[nsp + k] / SYNTH_SIGMA_SEAM_CM;
    return 0;
}

/* Frame parameter row `row` of the affine map mean + M s (apply_lin's value for it). */
static double lin_row(const double *mean, const double *M, int nsp, int row, const double *s)
{
    double v = mean[row];
    const double *m = M + (size_t)row * nsp;
    for (int j = 0; j < nsp; j++) v += m[j] * s[j];
    return v;
}

/* World position of a keyframe joint at its label: the placed pose's forward
 * kinematics along the joint's chain only (the same values as the whole pose's). */
static vec3 key_position(const prim_problem *pp, const key_term *k, const double *s)
{
    const synth_ctx *c = pp->c;
    const skeleton *sk = &c->m->skel;
    int nsp = pp->nsp;
    double x0 = 100.0 * pp->mean0[0], z0 = 100.0 * pp->mean0[2];
    for (int j = 0; j < nsp; j++) {
        x0 += 100.0 * pp->M0[j] * s[j];
        z0 += 100.0 * pp->M0[2 * nsp + j] * s[j];
    }
    quat qy = quat_from_axis_angle(vec3_make(0, 1, 0), pp->heading);
    for (int i = 0; i < k->nchain; i++) {
        int j = k->chain[i], par = sk->joints[j].parent, o = 3 + 4 * j;
        double q[4];
        for (int a = 0; a < 4; a++) q[a] = lin_row(k->mean, k->M, nsp, o + a, s);
        quat r = quat_normalize(quat_make(q[0], q[1], q[2], q[3]));
        vec3 t = sk->joints[j].offset;
        if (j == c->root) {
            vec3 tr = vec3_make(lin_row(k->mean, k->M, nsp, 0, s) * 100.0, lin_row(k->mean, k->M, nsp, 1, s) * 100.0,
                                lin_row(k->mean, k->M, nsp, 2, s) * 100.0);
            t = vec3_add(rot_y(pp->heading, vec3_make(tr.x - x0, tr.y, tr.z - z0)), pp->anchor);
            r = quat_mul(qy, r);
        }
        if (par < 0) {
            pp->gpos[j] = t;
            pp->grot[j] = r;
        } else {
            pp->gpos[j] = vec3_add(pp->gpos[par], quat_rotate(pp->grot[par], t));
            pp->grot[j] = quat_mul(pp->grot[par], r);
        }
    }
    return pp->gpos[k->joint];
}

/* d key_position / d s (3 x dim, row-major, added to J): the latent's
 * spatial part moves the chain's parameters linearly (k->M, pp->M0), and
 * through forward kinematics a parameter of chain joint i turns the key joint
 * about i (rotation components, through the quaternion's normalisation) or
 * shifts it (the root's translation).  Needs key_position(pp, k, s) first. */
static void key_jacobian(const prim_problem *pp, const key_term *k, const double *s, double *J)
{
    const synth_ctx *c = pp->c;
    const skeleton *sk = &c->m->skel;
    int nsp = pp->nsp, dim = pp->dim;
    vec3 pe = pp->gpos[k->joint];
    for (int ci = 0; ci < k->nchain; ci++) {
        int j = k->chain[ci], par = sk->joints[j].parent, o = 3 + 4 * j;
        double q[4];
        for (int a = 0; a < 4; a++) q[a] = lin_row(k->mean, k->M, nsp, o + a, s);
        double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(len > 1e-12)) continue;
        quat u = quat_make(q[0] / len, q[1] / len, q[2] / len, q[3] / len);
        vec3 lever = vec3_sub(pe, pp->gpos[j]);
        for (int a = 0; a < 4; a++) {
            /* the normalised quaternion's change for a unit change of raw component a, as a body rotation */
            double e[4] = {0, 0, 0, 0};
            e[a] = 1;
            double ua[4] = {u.w, u.x, u.y, u.z}, dot = ua[a];
            quat du = quat_make((e[0] - u.w * dot) / len, (e[1] - u.x * dot) / len, (e[2] - u.y * dot) / len,
                                (e[3] - u.z * dot) / len);
            quat w = quat_mul(quat_conj(u), du);
            vec3 omega = quat_rotate(pp->grot[j], vec3_make(2 * w.x, 2 * w.y, 2 * w.z));
            vec3 col = vec3_cross(omega, lever);
            const double *m = k->M + (size_t)(o + a) * nsp;
            for (int jj = 0; jj < nsp; jj++) {
                J[jj] += col.x * m[jj];
                J[dim + jj] += col.y * m[jj];
                J[2 * dim + jj] += col.z * m[jj];
            }
        }
        if (j == c->root) { /* the root's floor translation, relative to the primitive's first frame */
            quat up = par >= 0 ? pp->grot[par] : quat_identity();
            for (int jj = 0; jj < nsp; jj++) {
                vec3 d = vec3_make(100.0 * (k->M[jj] - pp->M0[jj]), 100.0 * k->M[nsp + jj],
                                   100.0 * (k->M[2 * nsp + jj] - pp->M0[2 * nsp + jj]));
                vec3 g = quat_rotate(up, rot_y(pp->heading, d));
                J[jj] += g.x;
                J[dim + jj] += g.y;
                J[2 * dim + jj] += g.z;
            }
        }
    }
}

/* Keyframe residuals: the joint's position at its label (analytic Jacobian,
 * key_jacobian) and the label's frame (the warp: central differences over
 * the latent's temporal part, which alone moves it). */
static int res_keys(void *user, const double *const *params, double *r, double **jac)
{
    const prim_problem *pp = user;
    const double *s = params[0];
    double *J = jac ? jac[0] : NULL;
    int dim = pp->dim;
    if (J) memset(J, 0, (size_t)4 * pp->nkeys * dim * sizeof *J);
    for (int i = 0; i < pp->nkeys; i++) {
        const key_term *k = &pp->keys[i];
        vec3 p = key_position(pp, k, s);
        double *Jk = J ? J + (size_t)4 * i * dim : NULL;
        if (Jk) key_jacobian(pp, k, s, Jk);
        for (int a = 0; a < 3; a++) {
            int on = (k->mask & (1u << a)) != 0;
            r[4 * i + a] = on ? (vec3_get(p, a) - vec3_get(k->target, a)) / k->sigma : 0.0;
            for (int jj = 0; Jk && jj < dim; jj++) Jk[(size_t)a * dim + jj] = on ? Jk[(size_t)a * dim + jj] / k->sigma : 0.0;
        }
        r[4 * i + 3] = k->has_time
                           ? (warp_frame(pp->c, pp->prim, s, k->u) - k->frame) / SYNTH_SIGMA_TIME_FRAMES
                           : 0.0;
        if (Jk && k->has_time) {
            double x[MAX_LATENT];
            memcpy(x, s, (size_t)dim * sizeof *x);
            for (int jj = pp->nsp; jj < dim; jj++) {
                double h = 1e-6 * (1 + fabs(s[jj]));
                x[jj] = s[jj] + h;
                double up = warp_frame(pp->c, pp->prim, x, k->u);
                x[jj] = s[jj] - h;
                double down = warp_frame(pp->c, pp->prim, x, k->u);
                x[jj] = s[jj];
                Jk[(size_t)3 * dim + jj] = (up - down) / (2 * h) / SYNTH_SIGMA_TIME_FRAMES;
            }
        }
    }
    return 0;
}

/* Half the sum of squared residuals of every term (the solver's cost), with
 * a known GMM log density and facing change of s (NAN: compute them). */
static double problem_cost_known(const prim_problem *pp, const double *s, double ll, double turn)
{
    double r[4 * MAX_KEYS + 2], cost = 0;
    const double *pv[1] = {s};
    if (pp->has_pos) {
        res_pos((void *)pp, pv, r, NULL);
        cost += r[0] * r[0] + r[1] * r[1];
    }
    if (pp->has_face) {
        double rf = face_residual(pp, isnan(turn) ? prim_turn(pp, s) : turn);
        cost += rf * rf;
    }
    if (pp->nkeys) {
        res_keys((void *)pp, pv, r, NULL);
        for (int i = 0; i < 4 * pp->nkeys; i++) cost += r[i] * r[i];
    }
    const gmm *g = &pp->c->m->prims[pp->prim].density;
    if (isnan(ll)) ll = gmm_log_density(g, s, pp->c->gmm_scratch);
    cost += -2.0 * SYNTH_W_NATURAL * SYNTH_W_NATURAL * ll;
    if (pp->has_seam) {
        double rs[MAX_LATENT];
        res_seam_compressed((void *)pp, pv, rs, NULL);
        for (int i = 0; i < pp->nsp; i++) cost += rs[i] * rs[i];
        cost += pp->seam_c;
    }
    return 0.5 * cost;
}

static double problem_cost(const prim_problem *pp, const double *s) { return problem_cost_known(pp, s, NAN, NAN); }

/* The search's cost.  Tree points (node means, samples) are fixed, so their GMM
 * log densities and facing changes (which do not depend on the placement) are
 * computed once per primitive and kept (the search visits the same nodes step
 * after step); x is recognised by its address in the tree. */
static double tree_cost(const double *x, int dim, void *user)
{
    const prim_problem *pp = user;
    prim_aux *ax = &pp->c->aux[pp->prim];
    const cluster_tree *t = &pp->c->m->prims[pp->prim].tree;
    uintptr_t a = (uintptr_t)x, m0 = (uintptr_t)t->means, s0 = (uintptr_t)t->samples;
    size_t row = (size_t)dim * sizeof *x;
    double *ll = NULL, *turn = NULL;
    if (a >= m0 && a < m0 + (size_t)t->nnodes * row) {
        ll = &ax->node_ll[(a - m0) / row];
        turn = &ax->node_turn[(a - m0) / row];
    } else if (a >= s0 && a < s0 + (size_t)t->nsamples * row) {
        ll = &ax->sample_ll[(a - s0) / row];
        turn = &ax->sample_turn[(a - s0) / row];
    }
    if (!ll) return problem_cost(pp, x);
    if (isnan(*ll)) *ll = gmm_log_density(&pp->c->m->prims[pp->prim].density, x, pp->c->gmm_scratch);
    if (pp->has_face && isnan(*turn)) *turn = prim_turn(pp, x);
    return problem_cost_known(pp, x, *ll, *turn);
}

/* Initial guess: the cheapest of the heaviest GMM mean, a cluster-tree beam
 * search and seeded GMM samples, clamped into the latent box; *cost its objective. */
static int problem_guess(prim_problem *pp, double *x, double *cost)
{
    synth_ctx *c = pp->c;
    const model_primitive *p = &c->m->prims[pp->prim];
    int dim = pp->dim;
    /* the seam's linear maps need a warp: take the GMM mean of the heaviest component */
    int heavy = 0;
    for (int k = 1; k < p->density.k; k++)
        if (p->density.weights[k] > p->density.weights[heavy]) heavy = k;
    memcpy(x, p->density.means + (size_t)heavy * dim, (size_t)dim * sizeof *x);
    if (pp->seam && !pp->has_seam && problem_set_seam(pp, x)) return -1;
    double best = problem_cost(pp, x);
    int beam = c->o->beam > 0 ? c->o->beam : 1;
    cluster_candidate *cand = malloc((size_t)beam * sizeof *cand);
    cluster_candidate *scr = malloc(cluster_tree_search_scratch(&p->tree, beam) * sizeof *scr);
    double *y = malloc((size_t)dim * sizeof *y);
    if (!cand || !scr || !y) {
        free(cand);
        free(scr);
        free(y);
        return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    int nc = cluster_tree_search(&p->tree, beam, tree_cost, pp, cand, scr);
    double sc;
    int row = cluster_tree_best_sample(&p->tree, cand, nc, tree_cost, pp, &sc);
    if (row >= 0 && sc < best) {
        best = sc;
        memcpy(x, p->tree.samples + (size_t)row * dim, (size_t)dim * sizeof *x);
    }
    rng r;
    rng_seed_stream(&r, c->o->seed, c->problems++);
    for (int i = 0; i < c->o->samples; i++) {
        gmm_sample_typical(&p->density, &r, y, NULL);
        double cy = problem_cost(pp, y);
        if (cy < best) {
            best = cy;
            memcpy(x, y, (size_t)dim * sizeof *x);
        }
    }
    free(cand);
    free(scr);
    free(y);
    const prim_aux *ax = &c->aux[pp->prim];
    for (int i = 0; i < dim; i++) x[i] = x[i] < ax->lo[i] ? ax->lo[i] : x[i] > ax->hi[i] ? ax->hi[i] : x[i];
    *cost = problem_cost(pp, x);
    return 0;
}

/* The naturalness floor: no optimised step is less likely under its GMM than
 * the 5th percentile of the primitive's training latents (model_stats; the
 * issue's goal).  Where the constraints pull a step below it, the step is
 * moved back along the line to its initial guess (or, when that is below as
 * well, to the mean of the heaviest component) until it is on the floor: what
 * the constraints then miss is left to IK editing (hands) and to the steps
 * that follow (paths). */
#define SYNTH_NATURAL_MARGIN 0.05 /* log-likelihood kept above the floor */
#define SYNTH_NATURAL_BISECTIONS 12

static int above_floor(const synth_ctx *c, int prim, double ll)
{
    return ll >= c->m->prims[prim].stats.loglik_p5 + SYNTH_NATURAL_MARGIN;
}

/* Lifts x (dim values) onto the naturalness floor of prim, towards anchor. */
static void keep_natural(synth_ctx *c, int prim, double *x, const double *anchor, int dim)
{
    const gmm *g = &c->m->prims[prim].density;
    if (above_floor(c, prim, gmm_log_density(g, x, c->gmm_scratch))) return;
    double from[MAX_LATENT], y[MAX_LATENT];
    memcpy(from, anchor, (size_t)dim * sizeof *from);
    if (!above_floor(c, prim, gmm_log_density(g, from, c->gmm_scratch))) {
        int heavy = 0;
        for (int k = 1; k < g->k; k++)
            if (g->weights[k] > g->weights[heavy]) heavy = k;
        memcpy(from, g->means + (size_t)heavy * dim, (size_t)dim * sizeof *from);
    }
    double lo = 0, hi = 1; /* from + lo (x - from) is on or above the floor, + hi (x - from) below */
    for (int it = 0; it < SYNTH_NATURAL_BISECTIONS; it++) {
        double t = 0.5 * (lo + hi);
        for (int i = 0; i < dim; i++) y[i] = from[i] + t * (x[i] - from[i]);
        if (above_floor(c, prim, gmm_log_density(g, y, c->gmm_scratch))) lo = t;
        else hi = t;
    }
    for (int i = 0; i < dim; i++) x[i] = from[i] + lo * (x[i] - from[i]);
}

/* Options of the latent solves.  They stop once a step changes the cost by a
 * relative 1e-6 or the latent point by 1e-5 (latent units are the GMM's, a
 * standard deviation about 1): the iterations after that crawl along flat
 * valleys of the naturalness term.  (At 1e-5 and 1e-4 a reach already stops
 * short enough to leave a table target beyond the IK's reach.) */
static void latent_solver_options(const synth_ctx *c, solver_options *so)
{
    solver_options_default(so);
    so->max_iterations = c->o->max_iterations;
    so->function_tolerance = 1e-6;
    so->parameter_tolerance = 1e-5;
    so->linear_solver = SOLVER_LINEAR_DENSE_NORMAL_CHOLESKY; /* small, well-conditioned (the GMM term) */
}

/* A latent problem's terms as one residual vector for solver_solve_small. */
#define LATENT_TERMS 5
typedef struct {
    const prim_problem *pp;
    int nterms, nres;
    int count[LATENT_TERMS];
    solver_residual_fn fn[LATENT_TERMS];
} latent_terms;

static void latent_term(latent_terms *t, solver_residual_fn fn, int count)
{
    t->fn[t->nterms] = fn;
    t->count[t->nterms++] = count;
    t->nres += count;
}

static int res_stacked(void *user, const double *const *params, double *r, double **jac)
{
    const latent_terms *t = user;
    int dim = t->pp->dim, row = 0;
    for (int i = 0; i < t->nterms; i++) {
        double *J[1] = {jac && jac[0] ? jac[0] + (size_t)row * dim : NULL};
        if (t->fn[i]((void *)t->pp, params, r + row, jac ? J : NULL)) return -1;
        row += t->count[i];
    }
    return 0;
}

/* Levenberg–Marquardt from the guess in x (bounded), then onto the
 * naturalness floor; x and *cost receive the optimum. */
static int problem_refine(prim_problem *pp, double *x, double *cost)
{
    synth_ctx *c = pp->c;
    const prim_aux *ax = &c->aux[pp->prim];
    int dim = pp->dim;
    double *y = malloc((size_t)dim * sizeof *y);
    if (!y) return diag_error(c->d, NULL, 0, 0, "out of memory");
    problem_set_natural(pp, x);
    memcpy(y, x, (size_t)dim * sizeof *x);

    /* one small dense problem: the terms' residuals stacked (solver_solve_small) */
    latent_terms t = {pp, 0, 0, {0}, {NULL}};
    if (pp->has_pos) latent_term(&t, res_pos, 2);
    if (pp->has_face) latent_term(&t, res_face, 1);
    if (pp->nkeys) latent_term(&t, res_keys, 4 * pp->nkeys);
    if (pp->has_seam) latent_term(&t, res_seam_compressed, pp->nsp);
    latent_term(&t, res_natural, dim);
    /* solver faults are not the user's: a failed solve keeps the initial guess */
    diag_sink quiet;
    diag_sink_init(&quiet);
    solver_options so;
    latent_solver_options(c, &so);
    solver_result res;
    if (solver_solve_small(x, dim, ax->lo, ax->hi, t.nres, res_stacked, &t, &so, &res, &quiet)) {
        memcpy(x, y, (size_t)dim * sizeof *x);
        c->st.solver_failures++;
    }
    keep_natural(c, pp->prim, x, y, dim);
    diag_sink_free(&quiet);
    free(y);
    *cost = problem_cost(pp, x);
    return 0;
}

static int problem_solve(prim_problem *pp, double *x, double *cost)
{
    return problem_guess(pp, x, cost) || problem_refine(pp, x, cost) ? -1 : 0;
}

/* ================================================================ assembly */

/* The state the output ends in; for a mirrored primitive, as the mirror shows it. */
static void seam_from_output(synth_ctx *c, prim_variant variant, seam_state *ss)
{
    int last = c->out.n - 1;
    const quat *q = out_rot(c, last), *qp = out_rot(c, last > 0 ? last - 1 : last);
    quat mq[SKEL_MAX_JOINTS], mqp[SKEL_MAX_JOINTS];
    if (variant == VARIANT_MIRRORED) {
        mirror_pose(&c->mirror, c->heading, q, mq);
        mirror_pose(&c->mirror, c->heading, qp, mqp);
        q = mq;
        qp = mqp;
    }
    for (int j = 0; j < c->nj; j++) {
        ss->q[j] = q[j];
        quat p = quat_hemisphere(qp[j], q[j]);
        ss->v[j] = quat_make(q[j].w - p.w, q[j].x - p.x, q[j].y - p.y, q[j].z - p.z);
    }
    ss->root_y = out_trans(c, last)[c->root].y;
}

/* The state a planned primitive ends in, for the seam of the next one. */
static int seam_from_plan(synth_ctx *c, const prim_problem *pp, const double *x, seam_state *ss)
{
    const model_primitive *p = &c->m->prims[pp->prim];
    double uend = p->nframes - 1, ub = uend - 1.0 / warp_rate(c, pp->prim, x, uend);
    double *M = malloc((size_t)pp->nd * pp->nsp * sizeof *M);
    if (!M) return diag_error(c->d, NULL, 0, 0, "out of memory");
    apply_lin(pp->mean1, pp->M1, pp->nd, pp->nsp, x, pp->params);
    lin_at(c, pp->prim, ub < 0 ? 0 : ub, pp->params1, M);
    apply_lin(pp->params1, M, pp->nd, pp->nsp, x, pp->params1);
    free(M);
    quat qy = quat_from_axis_angle(vec3_make(0, 1, 0), pp->heading);
    for (int j = 0; j < c->nj; j++) {
        const double *a = pp->params + 3 + 4 * j, *b = pp->params1 + 3 + 4 * j;
        quat q = quat_make(a[0], a[1], a[2], a[3]), qb = quat_make(b[0], b[1], b[2], b[3]);
        if (j == c->root) {
            q = quat_mul(qy, q);
            qb = quat_mul(qy, qb);
        }
        ss->q[j] = q;
        ss->v[j] = quat_make(q.w - qb.w, q.x - qb.x, q.y - qb.y, q.z - qb.z);
    }
    ss->root_y = 100.0 * pp->params[1] + pp->anchor.y;
    return 0;
}

/* Decodes a primitive, places it at the current state and appends it; the
 * join frame is shared with the output's last frame and the pose and velocity
 * mismatch there decays over SYNTH_SEAM_BLEND_FRAMES or more (synth.h).
 * *first receives the output frame of the primitive's frame 0; labels[i] its
 * label frames (output). */
/* The shoulder whose arm a symmetric variant of prim replaces: the one of the
 * hand its action does not name ("pickRight": the left shoulder). */
static int symmetric_side_root(const synth_ctx *c, int prim)
{
    const char *act = c->m->prims[prim].action;
    size_t n = strlen(act);
    int right = n >= 5 && strcmp(act + n - 5, "Right") == 0;
    return ir_joint_lookup(&c->m->skel, right ? "LeftShoulder" : "RightShoulder");
}

/* The decoded clip in c->tmp (its own frame: frame 0 faces +Z) made the variant. */
static void apply_variant(synth_ctx *c, int prim, int n, prim_variant variant)
{
    if (variant == VARIANT_AS_CAPTURED) return;
    int side_root = variant == VARIANT_SYMMETRIC ? symmetric_side_root(c, prim) : -1;
    quat mirrored[SKEL_MAX_JOINTS];
    for (int k = 0; k < n; k++) {
        quat *rt = motion_rot(&c->tmp, k);
        if (variant == VARIANT_MIRRORED) {
            mirror_pose(&c->mirror, 0, rt, mirrored);
            memcpy(rt, mirrored, (size_t)c->nj * sizeof *rt);
            vec3 *tr = motion_trans(&c->tmp, k);
            tr[c->root].x = -tr[c->root].x;
        } else if (side_root >= 0) {
            mirror_copy_side(&c->mirror, side_root, rt);
        }
    }
}

static ik_rig *limits_rig(synth_ctx *c);

/* Every joint of nframes poses (local rotations, nj each) into its range
 * (ik_clamp_pose); nothing to do for a model without a standing pose. */
static int clamp_into_limits(synth_ctx *c, quat *rot, int nframes)
{
    if (!c->has_stand) return 0;
    ik_rig *rig = limits_rig(c);
    if (!rig) return -1;
    for (int k = 0; k < nframes; k++) ik_clamp_pose(rig, rot + (size_t)k * c->nj);
    return 0;
}

static int append_prim(synth_ctx *c, int prim, const double *x, prim_variant variant, int *first, int *labels)
{
    const model_primitive *p = &c->m->prims[prim];
    int n = model_decode_nframes(c->dec, prim, x);
    int rel[MODEL_MAX_LABELS];
    if (n > c->tmp.nframes || model_decode(c->dec, prim, x, &c->tmp, 0, rel) != n)
        return diag_error(c->d, NULL, 0, 0, "primitive %s decodes to %d frames", p->name, n);
    apply_variant(c, prim, n, variant);
    /* what the model decodes beyond a joint's range (its Gaussians reach past
     * the captured poses) is brought inside before anything builds on it */
    if (clamp_into_limits(c, c->tmp.rot, n)) return -1;
    int nj = c->nj, root = c->root;
    double th = c->heading;
    quat qy = quat_from_axis_angle(vec3_make(0, 1, 0), th);
    vec3 t0 = motion_trans(&c->tmp, 0)[root];
    /* the body facing at the last frame, in the primitive's own frame: where the state turns */
    vec3 gp[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    fk_frame(&c->m->skel, &c->tmp, n - 1, gp, gr);
    double turn = synth_body_facing(c, gp, gr);
    for (int k = 0; k < n; k++) {
        vec3 *tr = motion_trans(&c->tmp, k);
        quat *rt = motion_rot(&c->tmp, k);
        vec3 w = rot_y(th, vec3_make(tr[root].x - t0.x, 0, tr[root].z - t0.z));
        tr[root] = vec3_make(c->pos.x + w.x, tr[root].y + c->pos.y, c->pos.z + w.z);
        rt[root] = quat_mul(qy, rt[root]);
        if (k > 0) rt[root] = quat_hemisphere(rt[root], motion_rot(&c->tmp, k - 1)[root]);
    }
    int join = c->out.n > 0;
    int base = join ? c->out.n - 1 : 0;
    if (synth_reserve(c, base + n)) return diag_error(c->d, NULL, 0, 0, "out of memory");
    if (!join) {
        memcpy(c->out.trans, c->tmp.trans, (size_t)n * nj * sizeof(vec3));
        memcpy(c->out.rot, c->tmp.rot, (size_t)n * nj * sizeof(quat));
    } else {
        int last = c->out.n - 1, prev = last > 0 ? last - 1 : last;
        /* offsets (half rotation vectors; root position) and their rates at the join */
        vec3 xr[SKEL_MAX_JOINTS], vr[SKEL_MAX_JOINTS];
        const quat *qa = out_rot(c, last), *qb = out_rot(c, prev);
        const quat *n0 = motion_rot(&c->tmp, 0), *n1 = motion_rot(&c->tmp, n > 1 ? 1 : 0);
        for (int j = 0; j < nj; j++) {
            quat a = qa[j];
            xr[j] = quat_log(quat_mul(a, quat_conj(quat_hemisphere(n0[j], a))));
            vec3 va = quat_log(quat_mul(a, quat_conj(quat_hemisphere(qb[j], a))));
            vec3 vn = quat_log(quat_mul(quat_hemisphere(n1[j], n0[j]), quat_conj(n0[j])));
            vr[j] = vec3_sub(va, vn);
        }
        vec3 pa = out_trans(c, last)[root], pb = out_trans(c, prev)[root];
        vec3 p0 = motion_trans(&c->tmp, 0)[root], p1 = motion_trans(&c->tmp, n > 1 ? 1 : 0)[root];
        vec3 xp = vec3_sub(pa, p0), vp = vec3_sub(vec3_sub(pa, pb), vec3_sub(p1, p0));
        /* the decay (1 + 3u)(1 - u)^3 of an offset x0 over K frames moves at most 16/9 x0 / K per frame */
        double most = vec3_len(xp) / SYNTH_SEAM_CM_PER_FRAME;
        for (int j = 0; j < nj; j++) most = fmax(most, 2 * vec3_len(xr[j]) / (SYNTH_SEAM_DEG_PER_FRAME * GEOM_DEG));
        int K = (int)ceil(16.0 / 9.0 * most);
        if (K < SYNTH_SEAM_BLEND_FRAMES) K = SYNTH_SEAM_BLEND_FRAMES;
        if (K > n - 1) K = n - 1;
        for (int k = 1; k < n; k++) {
            vec3 *dt = out_trans(c, base + k);
            quat *dr = out_rot(c, base + k);
            memcpy(dt, motion_trans(&c->tmp, k), (size_t)nj * sizeof(vec3));
            memcpy(dr, motion_rot(&c->tmp, k), (size_t)nj * sizeof(quat));
            if (k >= K) continue;
            /* x(k) = (x0 + (v0 + 3 x0 / K) k) (1 - k / K)^3: value x0 and rate v0 at 0, flat at K */
            double f = 1.0 - (double)k / K, f3 = f * f * f;
            for (int j = 0; j < nj; j++) {
                vec3 off = vec3_scale(vec3_add(xr[j], vec3_scale(vec3_add(vr[j], vec3_scale(xr[j], 3.0 / K)), k)),
                                      f3);
                dr[j] = quat_normalize(quat_mul(quat_exp(off), dr[j]));
            }
            vec3 off = vec3_scale(vec3_add(xp, vec3_scale(vec3_add(vp, vec3_scale(xp, 3.0 / K)), k)), f3);
            dt[root] = vec3_add(dt[root], off);
        }
        for (int k = 1; k < n; k++) {
            quat *dr = out_rot(c, base + k);
            const quat *pr = out_rot(c, base + k - 1);
            for (int j = 0; j < nj; j++) dr[j] = quat_hemisphere(dr[j], pr[j]);
        }
    }
    c->out.n = base + n;
    /* the state: hips floor point and heading where the primitive ends */
    vec3 end = out_trans(c, c->out.n - 1)[root];
    c->pos = vec3_make(end.x, c->pos.y, end.z);
    c->heading = synth_wrap_angle(th + turn);
    *first = base;
    for (int i = 0; i < p->nlabels; i++) labels[i] = base + rel[i];
    c->st.nprims++;
    placed_prim *pl = synth_grow((void **)&c->placed, &c->nplaced, &c->placed_cap, sizeof *pl);
    if (!pl) return diag_error(c->d, NULL, 0, 0, "out of memory");
    pl->prim = prim;
    pl->first = base;
    pl->n = n;
    pl->mirrored = variant == VARIANT_MIRRORED;
    memcpy(pl->labels, labels, sizeof pl->labels);
    return 0;
}

/* ================================================================ primitive sets */

static const char *hand_suffix(ir_hand h)
{
    switch (h) {
    case IR_HAND_LEFT: return "Left";
    case IR_HAND_RIGHT: return "Right";
    case IR_HAND_BOTH: return "Both";
    default: return "";
    }
}

void synth_prims_named(const motion_model *m, const char *action, prim_set *s)
{
    s->n = 0;
    for (int i = 0; i < m->nprims && s->n < MAX_PRIM_SET; i++)
        if (strcmp(m->prims[i].action, action) == 0) s->idx[s->n++] = i;
}

/* The model's primitives for an action: "walk"; "carryRight" or else "carry" or else "walk";
 * "pickRight", "placeLeft", ... */
static void prims_for_action(const motion_model *m, const ir_action *a, prim_set *s)
{
    char name[MODEL_NAME_MAX];
    const char *base = ir_action_name(a->kind);
    snprintf(name, sizeof name, "%s%s", base, hand_suffix(a->hand));
    synth_prims_named(m, name, s);
    /* carry: the model's carry steps, else its walk with the arms composed over it (compose_hold_layer) */
    if (s->n == 0 && a->kind == IR_CARRY) synth_prims_named(m, base, s);
    if (s->n == 0 && a->kind == IR_CARRY) synth_prims_named(m, ir_action_name(IR_WALK), s);
}

static int in_set(const prim_set *s, int prim)
{
    for (int i = 0; i < s->n; i++)
        if (s->idx[i] == prim) return 1;
    return 0;
}

/* Where a walk through the set may go next: from nothing, its start
 * primitives (all non-end ones when it has none); else the graph's successors. */
static void next_options(const motion_model *m, const prim_set *s, int cur, prim_set *out)
{
    out->n = 0;
    if (cur < 0) {
        for (int i = 0; i < s->n; i++)
            if (m->prims[s->idx[i]].type == MODEL_PRIM_START) out->idx[out->n++] = s->idx[i];
        if (out->n == 0)
            for (int i = 0; i < s->n; i++)
                if (m->prims[s->idx[i]].type != MODEL_PRIM_END) out->idx[out->n++] = s->idx[i];
        return;
    }
    for (int e = 0; e < m->nedges && out->n < MAX_OPTIONS; e++)
        if (m->edges[e].from == cur && in_set(s, m->edges[e].to)) out->idx[out->n++] = m->edges[e].to;
}

static int set_has_type(const motion_model *m, const prim_set *s, model_prim_type t)
{
    for (int i = 0; i < s->n; i++)
        if (m->prims[s->idx[i]].type == t) return 1;
    return 0;
}

static int prim_label(const model_primitive *p, const char *label)
{
    for (int i = 0; i < p->nlabels; i++)
        if (strcmp(p->labels[i].name, label) == 0) return i;
    return -1;
}


/* ================================================================ actions */

int synth_record(synth_ctx *c, action_run *ar, const char *name, int first, sidecar_origin origin, double ll,
                 const char *variant)
{
    sidecar_prim *sp = sidecar_add_prim(ar->sa, name, first, c->out.n - 1, origin, ll);
    if (!sp) return diag_error(c->d, NULL, 0, 0, "out of memory");
    snprintf(sp->variant, sizeof sp->variant, "%s", variant ? variant : "");
    return 0;
}

static const char *variant_name(prim_variant v)
{
    return v == VARIANT_MIRRORED ? "mirrored" : v == VARIANT_SYMMETRIC ? "symmetric" : NULL;
}

/* The primitive and, when labels is not NULL, its label frames (actions that
 * compose their own timeline give their labels themselves). */
static int record_prim(synth_ctx *c, action_run *ar, int prim, const double *x, int first, const int *labels,
                       prim_variant variant)
{
    const model_primitive *p = &c->m->prims[prim];
    double ll = gmm_log_density(&p->density, x, c->gmm_scratch);
    if (synth_record(c, ar, p->name, first, SIDECAR_CAPTURED, ll, variant_name(variant))) return -1;
    for (int i = 0; labels && i < p->nlabels; i++) {
        int dup = 0;
        for (size_t k = 0; k < ar->sa->nlabels; k++)
            dup |= strcmp(ar->sa->labels[k].label, p->labels[i].name) == 0 && ar->sa->labels[k].frame == labels[i];
        if (!dup && !sidecar_add_label(ar->sa, p->labels[i].name, labels[i]))
            return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    return 0;
}

/* ---------------------------------------------------------------- trajectories */

typedef struct {
    int n;
    const ir_point *pts;
    double *arc; /* [n] cumulative length */
    double length;
} path;

static vec3 path_at(const path *pa, double s, double *tangent)
{
    if (pa->n == 1) {
        *tangent = NAN;
        return vec3_make(pa->pts[0].p.x, 0, pa->pts[0].p.z);
    }
    int i = 0;
    while (i < pa->n - 2 && pa->arc[i + 1] < s) i++;
    vec3 a = vec3_make(pa->pts[i].p.x, 0, pa->pts[i].p.z), b = vec3_make(pa->pts[i + 1].p.x, 0, pa->pts[i + 1].p.z);
    double len = pa->arc[i + 1] - pa->arc[i];
    double t = len > 0 ? (s - pa->arc[i]) / len : 1;
    if (t < 0) t = 0;
    if (t > 1) t = 1;
    *tangent = len > 0 ? atan2(b.x - a.x, b.z - a.z) : NAN;
    return vec3_lerp(a, b, t);
}

/* Arc length of the path point nearest to p, not behind from. */
static double path_project(const path *pa, vec3 p, double from)
{
    double best = from, best_d = HUGE_VAL;
    for (int i = 0; i + 1 < pa->n; i++) {
        if (pa->arc[i + 1] < from) continue;
        vec3 a = vec3_make(pa->pts[i].p.x, 0, pa->pts[i].p.z), b = vec3_make(pa->pts[i + 1].p.x, 0, pa->pts[i + 1].p.z);
        vec3 ab = vec3_sub(b, a);
        double l2 = vec3_dot(ab, ab);
        double t = l2 > 0 ? vec3_dot(vec3_sub(vec3_make(p.x, 0, p.z), a), ab) / l2 : 0;
        if (t < 0) t = 0;
        if (t > 1) t = 1;
        double s = pa->arc[i] + t * sqrt(l2);
        if (s < from) s = from;
        vec3 q = path_at(pa, s, &t);
        double d = hypot(q.x - p.x, q.z - p.z);
        if (d < best_d) {
            best_d = d;
            best = s;
        }
    }
    return best;
}

typedef struct {
    prim_problem pp;
    double *x;
    double tx, tz, tface;
    int final;
} plan_step;

static void plan_step_free(plan_step *s)
{
    problem_free(&s->pp);
    free(s->x);
}

/* Sets up one step option from a state, with its initial guess (problem_refine finishes it). */
static int guess_step(synth_ctx *c, int prim, vec3 anchor, double heading, const seam_state *seam, double tx,
                      double tz, double tface, double sigma, plan_step *out, double *cost)
{
    memset(out, 0, sizeof *out);
    if (problem_init(&out->pp, c, prim, anchor, heading)) return -1;
    out->x = malloc((size_t)out->pp.dim * sizeof *out->x);
    if (!out->x) {
        problem_free(&out->pp);
        return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    out->pp.has_pos = 1;
    out->pp.tx = out->tx = tx;
    out->pp.tz = out->tz = tz;
    out->pp.sigma_pos = sigma;
    out->tface = tface;
    if (isfinite(tface)) {
        out->pp.has_face = 1;
        out->pp.tface = tface;
        out->pp.sigma_face = sigma;
    }
    out->pp.seam = seam;
    if (problem_guess(&out->pp, out->x, cost)) {
        plan_step_free(out);
        return -1;
    }
    return 0;
}

/* The window: the last steps optimised together (positions chained). */
typedef struct {
    plan_step *steps;
    int n;
    vec3 anchor;
    double heading;
    double end_sigma;
} window_problem;

/* Residuals 3i..3i+2: step i's end (x, z) and heading against its targets.
 * With d_k the step displacements and h_k the headings after step k,
 * pos_i = anchor + sum_{k<=i} R(h_{k-1}) d_k, so d pos_i / d s_k =
 * R(h_{k-1}) d d_k/d s_k + (sum_{k<m<=i} R'(h_{m-1}) d_m) d turn_k/d s_k. */
static int res_window(void *user, const double *const *params, double *r, double **jac)
{
    const window_problem *w = user;
    int n = w->n;
    double h[MAX_WINDOW + 1], dx[MAX_WINDOW], dz[MAX_WINDOW];
    h[0] = w->heading;
    for (int i = 0; i < n; i++) {
        step_delta(&w->steps[i].pp, params[i], &dx[i], &dz[i]);
        h[i + 1] = h[i] + prim_turn(&w->steps[i].pp, params[i]);
    }
    double px = w->anchor.x, pz = w->anchor.z;
    for (int i = 0; i < n; i++) {
        const plan_step *st = &w->steps[i];
        vec3 d = rot_y(h[i], vec3_make(dx[i], 0, dz[i]));
        px += d.x;
        pz += d.z;
        double sg = i == n - 1 ? w->end_sigma : SYNTH_SIGMA_STEP_CM;
        r[3 * i] = (px - st->tx) / sg;
        r[3 * i + 1] = (pz - st->tz) / sg;
        r[3 * i + 2] = isfinite(st->tface) ? synth_wrap_angle(h[i + 1] - st->tface) * SYNTH_FACING_CM_PER_RAD / sg : 0.0;
    }
    if (!jac) return 0;
    double grad[MAX_LATENT];
    for (int k = 0; k < n; k++) {
        if (!jac[k]) continue;
        const prim_problem *pp = &w->steps[k].pp;
        int dim = pp->dim, nsp = pp->nsp;
        if (dim > MAX_LATENT) return -1;
        prim_turn_grad(pp, params[k], grad);
        double c = cos(h[k]), sn = sin(h[k]);
        for (int i = 0; i < n; i++) {
            double sg = i == n - 1 ? w->end_sigma : SYNTH_SIGMA_STEP_CM;
            double *jx = jac[k] + (size_t)(3 * i) * dim, *jz = jx + dim, *jh = jz + dim;
            if (i < k) {
                memset(jx, 0, 3 * (size_t)dim * sizeof *jx);
                continue;
            }
            /* lever: sum over the later steps m in (k, i] of R'(h_{m-1}) d_m */
            double lx = 0, lz = 0;
            for (int m = k + 1; m <= i; m++) {
                double cm = cos(h[m]), sm = sin(h[m]);
                lx += -sm * dx[m] + cm * dz[m];
                lz += -cm * dx[m] - sm * dz[m];
            }
            for (int j = 0; j < dim; j++) {
                double ax = 0, az = 0;
                if (j < nsp) {
                    ax = 100.0 * (pp->M1[j] - pp->M0[j]);
                    az = 100.0 * (pp->M1[2 * nsp + j] - pp->M0[2 * nsp + j]);
                }
                jx[j] = ((c * ax + sn * az) + lx * grad[j]) / sg;
                jz[j] = ((-sn * ax + c * az) + lz * grad[j]) / sg;
                jh[j] = isfinite(w->steps[i].tface) ? grad[j] * SYNTH_FACING_CM_PER_RAD / sg : 0.0;
            }
        }
    }
    return 0;
}

static void window_optimise(synth_ctx *c, plan_step *steps, int n)
{
    if (n < 2) return;
    diag_sink quiet;
    diag_sink_init(&quiet);
    solver_problem *sp = solver_problem_new(&quiet);
    int blocks[MAX_WINDOW], ok = sp != NULL;
    for (int i = 0; ok && i < n; i++) {
        prim_aux *ax = &c->aux[steps[i].pp.prim];
        blocks[i] = solver_add_block(sp, steps[i].x, steps[i].pp.dim);
        ok = blocks[i] >= 0 && !solver_set_block_bounds(sp, blocks[i], ax->lo, ax->hi);
        problem_set_natural(&steps[i].pp, steps[i].x);
        solver_residual nat = {.nresiduals = steps[i].pp.dim, .nblocks = 1, .blocks = &blocks[i],
                               .fn = res_natural, .user = &steps[i].pp, .analytic_jacobian = 1};
        ok = ok && solver_add_residual(sp, &nat) >= 0;
    }
    window_problem w = {steps, n, steps[0].pp.anchor, steps[0].pp.heading, SYNTH_SIGMA_END_CM};
    solver_residual chain = {.nresiduals = 3 * n, .nblocks = n, .blocks = blocks, .fn = res_window, .user = &w,
                             .analytic_jacobian = 1};
    ok = ok && solver_add_residual(sp, &chain) >= 0;
    if (ok) {
        /* keep the stepwise result when the joint solve fails */
        double *keep[MAX_WINDOW];
        int kept = 1;
        for (int i = 0; i < n; i++) {
            keep[i] = malloc((size_t)steps[i].pp.dim * sizeof(double));
            if (keep[i]) memcpy(keep[i], steps[i].x, (size_t)steps[i].pp.dim * sizeof(double));
            else kept = 0;
        }
        solver_options so;
        latent_solver_options(c, &so);
        solver_result res;
        if (kept && solver_solve(sp, &so, &res)) {
            for (int i = 0; i < n; i++) memcpy(steps[i].x, keep[i], (size_t)steps[i].pp.dim * sizeof(double));
            c->st.solver_failures++;
        }
        for (int i = 0; kept && i < n; i++) keep_natural(c, steps[i].pp.prim, steps[i].x, keep[i], steps[i].pp.dim);
        for (int i = 0; i < n; i++) free(keep[i]);
    }
    solver_problem_free(sp);
    diag_sink_free(&quiet);
}

const ir_constraint *synth_find_trajectory(const synth_ctx *c, const ir_action *a)
{
    for (size_t i = 0; i < a->nconstraints; i++)
        if (a->constraints[i].kind == IR_TRAJECTORY && a->constraints[i].joint_index == c->root)
            return &a->constraints[i];
    return NULL;
}

/* Follows a hips floor path with the primitives of set, from the current state.
 * end_face (radians) is the facing at the path's end (NAN: the path's
 * direction there); keep_facing holds it on every step (sidesteps) instead of
 * following the path's direction. */
static int follow_path(synth_ctx *c, action_run *ar, const prim_set *setp, const ir_point *points, int npoints,
                       double end_face_in, int keep_facing)
{
    const ir_action *a = ar->a;
    prim_set set = *setp;
    path pa = {npoints, points, NULL, 0};
    pa.arc = malloc((size_t)pa.n * sizeof *pa.arc);
    if (!pa.arc) return diag_error(c->d, NULL, 0, 0, "out of memory");
    pa.arc[0] = 0;
    for (int i = 1; i < pa.n; i++)
        pa.arc[i] = pa.arc[i - 1] + hypot(pa.pts[i].p.x - pa.pts[i - 1].p.x, pa.pts[i].p.z - pa.pts[i - 1].p.z);
    pa.length = pa.arc[pa.n - 1];
    double end_tangent;
    vec3 end = path_at(&pa, pa.length, &end_tangent);
    double end_face = isfinite(end_face_in) ? end_face_in : end_tangent;
    int has_end_prims = set_has_type(c->m, &set, MODEL_PRIM_END);
    double min_step = HUGE_VAL;
    for (int i = 0; i < set.n; i++) {
        double st = fabs(c->m->prims[set.idx[i]].stats.median_step_cm);
        if (st >= 5 && st < min_step) min_step = st;
    }
    if (!isfinite(min_step)) min_step = 5;
    int max_steps = (int)(pa.length / min_step) * 2 + 8;
    plan_step *steps = calloc((size_t)max_steps, sizeof *steps);
    /* the seam the next step continues from (nsteps even: [0]) and the one after it */
    seam_state *seams = malloc(2 * sizeof *seams);
    double *step_time = calloc((size_t)max_steps, sizeof *step_time);
    int nsteps = 0, rc = steps && seams && step_time ? 0 : diag_error(c->d, NULL, 0, 0, "out of memory");
    vec3 pos = c->pos;
    double heading = c->heading, arc = 0;
    int cur = -1;
    if (!rc && c->out.n > 0) seam_from_output(c, VARIANT_AS_CAPTURED, &seams[0]);
    while (!rc && nsteps < max_steps) {
        prim_set opt;
        next_options(c->m, &set, cur, &opt);
        if (opt.n == 0) break;
        arc = path_project(&pa, pos, arc);
        double remaining = pa.length - arc;
        double best_cost = HUGE_VAL;
        plan_step best;
        memset(&best, 0, sizeof best);
        int have = 0, end_now = 0;
        for (int i = 0; i < opt.n; i++) {
            const model_primitive *p = &c->m->prims[opt.idx[i]];
            /* an end step once it can cover what is left */
            end_now |= p->type == MODEL_PRIM_END && remaining <= fabs(p->stats.median_step_cm) + 0.5 * min_step;
        }
        double t_step = synth_now();
        /* every option gets an initial guess; Levenberg–Marquardt refines those whose
         * guess is within SCREEN_MARGIN of the best, and the cheapest refined one is kept.
         * First pass: end steps when the end is near, else the others; second: anything. */
        plan_step cands[MAX_OPTIONS];
        double costs[MAX_OPTIONS];
        int ncand = 0;
        for (int pass = 0; pass < 2 && ncand == 0 && !rc; pass++)
            for (int i = 0; i < opt.n && !rc; i++) {
                const model_primitive *p = &c->m->prims[opt.idx[i]];
                double step = fabs(p->stats.median_step_cm);
                int is_end = p->type == MODEL_PRIM_END, final = is_end;
                double tx, tz, tface;
                if (pass == 0 && is_end != end_now) continue;
                if (!is_end && (arc + step >= pa.length - 0.5 * min_step || remaining < 1.5 * step) &&
                    !has_end_prims)
                    final = 1;
                if (final) {
                    tx = end.x, tz = end.z, tface = end_face;
                } else {
                    double s = arc + step > pa.length ? pa.length : arc + step;
                    vec3 q = path_at(&pa, s, &tface);
                    tx = q.x, tz = q.z;
                    if (keep_facing) tface = end_face;
                    if (!isfinite(tface)) tface = heading;
                }
                const seam_state *ss = (nsteps > 0 || c->out.n > 0) ? &seams[nsteps % 2] : NULL;
                if (guess_step(c, opt.idx[i], pos, heading, ss, tx, tz, tface,
                               final ? SYNTH_SIGMA_END_CM : SYNTH_SIGMA_STEP_CM, &cands[ncand], &costs[ncand])) {
                    rc = -1;
                    break;
                }
                cands[ncand++].final = final;
            }
        double least = HUGE_VAL;
        for (int i = 0; i < ncand; i++)
            if (costs[i] < least) least = costs[i];
        for (int i = 0; i < ncand; i++) {
            int keep = 0;
            if (!rc && costs[i] <= least + SCREEN_MARGIN) {
                rc = problem_refine(&cands[i].pp, cands[i].x, &costs[i]);
                keep = !rc && (!have || costs[i] < best_cost);
            }
            if (keep) {
                if (have) plan_step_free(&best);
                best = cands[i];
                best_cost = costs[i];
                have = 1;
            } else {
                plan_step_free(&cands[i]);
            }
        }
        if (rc || !have) break;
        step_time[nsteps] = synth_now() - t_step;
        steps[nsteps] = best;
        if (seam_from_plan(c, &best.pp, best.x, &seams[(nsteps + 1) % 2])) rc = -1;
        double dx, dz;
        step_delta(&best.pp, best.x, &dx, &dz);
        vec3 d = rot_y(heading, vec3_make(dx, 0, dz));
        pos = vec3_make(pos.x + d.x, pos.y, pos.z + d.z);
        heading = synth_wrap_angle(heading + prim_turn(&best.pp, best.x));
        cur = best.pp.prim;
        nsteps++;
        if (best.final) break;
    }
    if (!rc && nsteps == 0) rc = diag_error(c->d, NULL, 0, 0, "no step of %s fits the path", ir_action_name(a->kind));
    if (!rc) {
        int T = c->o->window < nsteps ? c->o->window : nsteps;
        if (T > MAX_WINDOW) T = MAX_WINDOW;
        window_optimise(c, steps + nsteps - T, T);
    }
    for (int i = 0; !rc && i < nsteps; i++) {
        double t0 = synth_now();
        int first, labels[MODEL_MAX_LABELS];
        rc = append_prim(c, steps[i].pp.prim, steps[i].x, VARIANT_AS_CAPTURED, &first, labels);
        if (!rc) rc = record_prim(c, ar, steps[i].pp.prim, steps[i].x, first, labels, VARIANT_AS_CAPTURED);
        double dt = synth_now() - t0 + step_time[i];
        if (dt > c->st.prim_seconds_max) c->st.prim_seconds_max = dt;
    }
    for (int i = 0; i < nsteps; i++) plan_step_free(&steps[i]);
    free(step_time);
    free(steps);
    free(seams);
    free(pa.arc);
    return rc;
}

/* The captured steps end within a few cm of a path's end; what they leave
 * (a sidestep shorter than the captured ones, say) is stepped on the spot. */
static int finish_path(synth_ctx *c, action_run *ar, const ir_point *end, double face)
{
    if ((end->mask & (IR_AXIS_X | IR_AXIS_Z)) != (IR_AXIS_X | IR_AXIS_Z)) return 0;
    double off = hypot(end->p.x - c->pos.x, end->p.z - c->pos.z);
    double turn = isfinite(face) ? fabs(synth_wrap_angle(face - c->heading)) : 0;
    if ((off <= SYNTH_PATH_END_CM && turn <= SYNTH_PATH_END_DEG * GEOM_DEG) || off > SYNTH_PATH_FIX_MAX_CM) return 0;
    return compose_reposition(c, ar, vec3_make(end->p.x, c->pos.y, end->p.z), isfinite(face) ? face : c->heading);
}

static int run_trajectory(synth_ctx *c, action_run *ar)
{
    const ir_constraint *tc = synth_find_trajectory(c, ar->a);
    /* a path shorter than a captured step is stepped on the spot */
    const ir_point *pts = tc->traj.points;
    size_t np = tc->traj.npoints;
    double len = 0;
    vec3 at = c->pos;
    for (size_t i = 0; i < np; i++) {
        len += hypot(pts[i].p.x - at.x, pts[i].p.z - at.z);
        at = vec3_make(pts[i].p.x, c->pos.y, pts[i].p.z);
    }
    if (len < SYNTH_SHORT_PATH_CM && (pts[np - 1].mask & (IR_AXIS_X | IR_AXIS_Z)) == (IR_AXIS_X | IR_AXIS_Z))
        return compose_reposition(c, ar, at, tc->traj.has_end_facing ? tc->traj.end_facing_deg * GEOM_DEG : c->heading);
    for (size_t i = 0; i < np; i++) {
        double dx = pts[i].p.x - c->pos.x, dz = pts[i].p.z - c->pos.z;
        if ((pts[i].mask & (IR_AXIS_X | IR_AXIS_Z)) != (IR_AXIS_X | IR_AXIS_Z) || hypot(dx, dz) < SYNTH_FACE_PATH_AHEAD_CM)
            continue;
        double along = atan2(dx, dz); /* facing a looks along (sin a, 0, cos a) */
        if (fabs(synth_wrap_angle(along - c->heading)) > SYNTH_FACE_PATH_DEG * GEOM_DEG &&
            compose_reposition(c, ar, c->pos, along))
            return -1;
        break;
    }
    prim_set set;
    prims_for_action(c->m, ar->a, &set);
    double face = tc->traj.has_end_facing ? tc->traj.end_facing_deg * GEOM_DEG : NAN;
    if (follow_path(c, ar, &set, tc->traj.points, (int)tc->traj.npoints, face, 0)) return -1;
    return finish_path(c, ar, &pts[np - 1], face);
}

/* The model's sidestep primitive toward a side ("walk_sidestepLeft"), or -1. */
static int sidestep_prim(const motion_model *m, ir_side side)
{
    return model_find(m, side == IR_SIDE_LEFT ? "walk_sidestepLeft" : "walk_sidestepRight");
}

/* Sidesteps: the hips move distance_cm to the left or right of the facing, which stays. */
static int run_sidestep(synth_ctx *c, action_run *ar)
{
    const ir_params *pr = &ar->a->params;
    prim_set set = {1, {sidestep_prim(c->m, pr->direction)}};
    /* facing a looks along (sin a, 0, cos a); its left is a + 90 degrees */
    double side = pr->direction == IR_SIDE_LEFT ? 0.5 * GEOM_PI : -0.5 * GEOM_PI;
    vec3 dir = vec3_make(sin(c->heading + side), 0, cos(c->heading + side));
    ir_point pts[2] = {ir_point_floor(c->pos.x, c->pos.z),
                       ir_point_floor(c->pos.x + pr->distance_cm * dir.x, c->pos.z + pr->distance_cm * dir.z)};
    double face = c->heading;
    const model_primitive *sp = &c->m->prims[set.idx[0]];
    /* a hips path (the compiler's) says exactly where the step ends and facing what */
    const ir_constraint *tc = synth_find_trajectory(c, ar->a);
    if (tc) {
        const ir_point *end = &tc->traj.points[tc->traj.npoints - 1];
        if ((end->mask & (IR_AXIS_X | IR_AXIS_Z)) == (IR_AXIS_X | IR_AXIS_Z)) pts[1] = ir_point_floor(end->p.x, end->p.z);
        if (tc->traj.has_end_facing) face = tc->traj.end_facing_deg * GEOM_DEG;
    }
    /* shorter than the captured sidestep: stepped on the spot */
    if (hypot(pts[1].p.x - c->pos.x, pts[1].p.z - c->pos.z) < SYNTH_SHORT_STEP_SHARE * sp->stats.median_step_cm)
        return compose_reposition(c, ar, vec3_make(pts[1].p.x, c->pos.y, pts[1].p.z), face);
    if (follow_path(c, ar, &set, pts, 2, face, 1)) return -1;
    return finish_path(c, ar, &pts[1], face);
}

/* ---------------------------------------------------------------- keyframes */

static int in_subtree(const skeleton *sk, int root, int j)
{
    for (; j >= 0; j = sk->joints[j].parent)
        if (j == root) return 1;
    return 0;
}

/* A key as the primitive of a variant sees it: joints of the mirrored side
 * (all of them for a mirrored primitive, the replaced arm's for a symmetric
 * one) become their mirror joints and their targets the mirror image. */
static void key_for_variant(const synth_ctx *c, int prim, prim_variant variant, const synth_key *k, int *joint,
                            ir_point *target)
{
    *joint = k->joint;
    *target = k->target;
    int flip = variant == VARIANT_MIRRORED ||
               (variant == VARIANT_SYMMETRIC && in_subtree(&c->m->skel, symmetric_side_root(c, prim), k->joint));
    if (!flip) return;
    *joint = c->mirror.joint[k->joint];
    if (k->target.mask == IR_AXIS_ALL) target->p = mirror_point(k->target.p, c->pos, c->heading);
}

/* The best successor of *cur in set for the keys, optimised: its index
 * (*best), latent (*bx, malloc'd) and its keys' largest miss in cm (*miss).
 * 1 when the set has no successor. */
/* The feet stay on the floor while the hands reach: each ankle's height at
 * the keys' label is held (SYNTH_SIGMA_GROUND_CM) at the height the
 * primitive's mean motion has there, so the optimiser cannot lift the whole
 * body towards a target (the root height is a latent dimension like any
 * other). */
static int add_ground_keys(prim_problem *pp, double u)
{
    static const char *const feet[2] = {"LeftFoot", "RightFoot"};
    double zeros[MAX_LATENT] = {0};
    for (int k = 0; k < 2 && pp->nkeys < MAX_KEYS; k++) {
        int j = ir_joint_lookup(&pp->c->m->skel, feet[k]);
        if (j < 0) continue;
        ir_point floor = {{0, 0, 0}, IR_AXIS_Y, {0, 0}};
        if (problem_add_key(pp, j, floor, u, SYNTH_SIGMA_GROUND_CM)) return -1;
        key_term *kt = &pp->keys[pp->nkeys - 1];
        kt->target.y = key_position(pp, kt, zeros).y;
    }
    return 0;
}

static int step_solve(synth_ctx *c, const action_run *ar, const prim_set *set, prim_variant variant, int cur,
                      const synth_key *keys, int nkeys, const synth_end *end, int *best, double **bx, double *miss)
{
    prim_set opt;
    next_options(c->m, set, cur, &opt);
    *best = -1;
    *bx = NULL;
    *miss = 0;
    if (opt.n == 0) return 1;
    double best_cost = HUGE_VAL;
    int rc = 0;
    seam_state ss;
    if (c->out.n > 0) seam_from_output(c, variant, &ss);
    for (int i = 0; i < opt.n && !rc; i++) {
        const model_primitive *p = &c->m->prims[opt.idx[i]];
        prim_problem pp;
        if (problem_init(&pp, c, opt.idx[i], c->pos, c->heading)) return -1;
        pp.seam = c->out.n > 0 ? &ss : NULL;
        if (end) {
            /* a mirrored primitive ends where the mirror image of the end state is */
            int mir = variant == VARIANT_MIRRORED;
            vec3 e = mir ? mirror_point(end->pos, c->pos, c->heading) : end->pos;
            pp.has_pos = end->has_pos;
            pp.has_face = 1;
            pp.tx = e.x;
            pp.tz = e.z;
            pp.tface = mir ? 2 * c->heading - end->facing : end->facing;
            pp.sigma_pos = pp.sigma_face = end->sigma > 0 ? end->sigma : SYNTH_SIGMA_STEP_CM;
        }
        for (int k = 0; k < nkeys && !rc; k++) {
            int li = prim_label(p, keys[k].label), joint;
            ir_point target;
            if (li < 0) continue;
            key_for_variant(c, opt.idx[i], variant, &keys[k], &joint, &target);
            rc = problem_add_key(&pp, joint, target, p->labels[li].time, SYNTH_SIGMA_KEY_CM);
            if (!rc && keys[k].has_time) {
                /* seconds from the action's start (the frame it joins at) to frames from this primitive's */
                int start = ar->first_frame > 0 ? ar->first_frame - 1 : 0, base = c->out.n > 0 ? c->out.n - 1 : 0;
                key_term *kt = &pp.keys[pp.nkeys - 1];
                kt->has_time = 1;
                kt->frame = keys[k].time_s * c->m->fps - (base - start);
            }
        }
        int nhand = pp.nkeys;
        if (!rc && nhand > 0) rc = add_ground_keys(&pp, pp.keys[0].u);
        double *x = rc ? NULL : malloc((size_t)pp.dim * sizeof *x);
        double cost;
        if (!rc && !x) rc = diag_error(c->d, NULL, 0, 0, "out of memory");
        if (!rc) rc = problem_solve(&pp, x, &cost);
        if (!rc && cost < best_cost) {
            free(*bx);
            *bx = x;
            *best = opt.idx[i];
            best_cost = cost;
            *miss = 0;
            for (int k = 0; k < nhand; k++)
                *miss = fmax(*miss, vec3_dist(key_position(&pp, &pp.keys[k], x), pp.keys[k].target));
        } else {
            free(x);
        }
        problem_free(&pp);
    }
    if (!rc && *best < 0) rc = diag_error(c->d, NULL, 0, 0, "no primitive could be optimised");
    if (rc) {
        free(*bx);
        *bx = NULL;
    }
    return rc;
}

int synth_step_solve(synth_ctx *c, const action_run *ar, const prim_set *set, prim_variant variant, int cur,
                     const synth_key *keys, int nkeys, const synth_end *end, int *prim, double **x, double *miss)
{
    double t0 = synth_now();
    int rc = step_solve(c, ar, set, variant, cur, keys, nkeys, end, prim, x, miss);
    double dt = synth_now() - t0;
    if (dt > c->st.prim_seconds_max) c->st.prim_seconds_max = dt;
    return rc;
}

int synth_step_append(synth_ctx *c, action_run *ar, int prim, const double *x, prim_variant variant, int *first,
                      int *labels)
{
    if (append_prim(c, prim, x, variant, first, labels)) return -1;
    return record_prim(c, ar, prim, x, *first, NULL, variant);
}

int synth_step(synth_ctx *c, action_run *ar, const prim_set *set, prim_variant variant, int *cur,
               const synth_key *keys, int nkeys, const synth_end *end, int *first, int *labels)
{
    double miss, *bx;
    int best, rc = synth_step_solve(c, ar, set, variant, *cur, keys, nkeys, end, &best, &bx, &miss);
    if (rc) return rc;
    rc = synth_step_append(c, ar, best, bx, variant, first, labels);
    free(bx);
    if (!rc) *cur = best;
    return rc;
}

/* ---------------------------------------------------------------- wait */

/* A standing pose to start from when the plan begins without motion: the
 * first frame of the model's first start primitive at its GMM mean. */
int synth_ensure_pose(synth_ctx *c)
{
    if (c->out.n > 0) return 0;
    int prim = 0;
    for (int i = 0; i < c->m->nprims; i++)
        if (c->m->prims[i].type == MODEL_PRIM_START) {
            prim = i;
            break;
        }
    const model_primitive *p = &c->m->prims[prim];
    int first, labels[MODEL_MAX_LABELS];
    double h = c->heading;
    vec3 pos = c->pos;
    if (append_prim(c, prim, p->density.means, VARIANT_AS_CAPTURED, &first, labels)) return -1;
    c->out.n = 1; /* keep the first frame only: a pose, not the primitive */
    c->st.nprims--;
    c->nplaced--;
    c->heading = h;
    c->pos = pos;
    return 0;
}

int synth_hold(synth_ctx *c, int n)
{
    if (synth_ensure_pose(c)) return -1;
    int base = c->out.n - 1, prev = base > 0 ? base - 1 : base;
    if (synth_reserve(c, base + 1 + n)) return diag_error(c->d, NULL, 0, 0, "out of memory");
    /* the motion comes to rest: its last velocity decays linearly to zero over the first
     * SYNTH_SETTLE_FRAMES (velocity continuous, a constant small deceleration), then the pose holds */
    int K = SYNTH_SETTLE_FRAMES;
    vec3 vt = vec3_sub(out_trans(c, base)[c->root], out_trans(c, prev)[c->root]);
    if (vec3_len(vt) * 0.5 * K > SYNTH_SETTLE_MAX_CM) vt = vec3_scale(vt, SYNTH_SETTLE_MAX_CM / (vec3_len(vt) * 0.5 * K));
    vec3 vr[SKEL_MAX_JOINTS];
    for (int j = 0; j < c->nj; j++) { /* half angles per frame (quat_log) */
        vr[j] = quat_log(quat_mul(out_rot(c, base)[j], quat_conj(quat_hemisphere(out_rot(c, prev)[j], out_rot(c, base)[j]))));
        double travel = 2 * vec3_len(vr[j]) * 0.5 * K, most = SYNTH_SETTLE_MAX_DEG * GEOM_DEG;
        if (travel > most) vr[j] = vec3_scale(vr[j], most / travel);
    }
    for (int k = 1; k <= n; k++) {
        vec3 *t = out_trans(c, base + k);
        quat *r = out_rot(c, base + k);
        memcpy(t, out_trans(c, base), (size_t)c->nj * sizeof(vec3));
        memcpy(r, out_rot(c, base), (size_t)c->nj * sizeof(quat));
        double d = k < K ? k - (double)k * k / (2.0 * K) : 0.5 * K;
        t[c->root] = vec3_add(t[c->root], vec3_scale(vt, d));
        for (int j = 0; j < c->nj; j++) r[j] = quat_normalize(quat_mul(quat_exp(vec3_scale(vr[j], d)), r[j]));
    }
    c->out.n = base + 1 + n;
    vec3 end = out_trans(c, c->out.n - 1)[c->root];
    c->pos = vec3_make(end.x, c->pos.y, end.z);
    return 0;
}

/* The joint-limit rig on the model's standing pose (where a plan happens to be
 * when the first edit needs it would shift the limits); NULL, reported, for a
 * model without a start primitive. */
static ik_rig *limits_rig(synth_ctx *c)
{
    if (c->has_rig) return &c->rig;
    if (!c->has_stand)
        return diag_error(c->d, NULL, 0, 0, "the model has no start primitive to take a standing pose from"), NULL;
    if (ik_rig_init(&c->rig, &c->m->skel, c->stand_trans, c->stand_rot, c->d)) return NULL;
    c->has_rig = 1;
    return &c->rig;
}

ik_rig *synth_rig(synth_ctx *c)
{
    if (synth_ensure_pose(c)) return NULL; /* its users then edit a pose */
    return limits_rig(c);
}

static int run_wait(synth_ctx *c, action_run *ar)
{
    const ir_action *a = ar->a;
    double dur = (a->params.present & IR_PARAM_DURATION) ? a->params.duration_s : 1.0;
    if (synth_ensure_pose(c)) return -1;
    int base = c->out.n - 1;
    if (synth_hold(c, (int)lround(dur * c->m->fps))) return -1;
    return synth_record(c, ar, "hold", base, SIDECAR_COMPOSED, 0, NULL);
}

/* ================================================================ dispatch */

typedef int (*action_check_fn)(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d);
typedef int (*action_run_fn)(synth_ctx *c, action_run *ar);

/* Where to report about an action: the JSON position of loc or of the action,
 * else (plans built in code, e.g. by the compiler) the instruction's source. */
static const char *action_where(const ir_plan *plan, const ir_action *a, ir_loc loc, ir_loc *out)
{
    *out = loc.line ? loc : a->loc;
    if (out->line || !a->source.line) return plan->name;
    out->line = a->source.line;
    out->col = a->source.col;
    return a->source.file ? a->source.file : plan->name;
}

int synth_action_error(const ir_plan *plan, const ir_action *a, ir_loc loc, diag_sink *d, const char *msg)
{
    ir_loc l;
    const char *file = action_where(plan, a, loc, &l);
    return diag_error(d, file, l.line, l.col, "%s", msg);
}

/* Errors raised deep inside an action's synthesis (IK, stepping) know no
 * position: they get the action's. */
static void locate_errors(const ir_plan *plan, const ir_action *a, diag_sink *d, size_t from)
{
    ir_loc l;
    const char *file = action_where(plan, a, a->loc, &l);
    for (size_t i = from; file && i < d->count; i++) {
        diag *e = &d->items[i];
        if (e->file || !(e->file = strdup(file))) continue;
        e->line = l.line;
        e->col = l.col;
    }
}

static int no_primitive(const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    char msg[160];
    snprintf(msg, sizeof msg, "the model has no primitive for %s%s%s", ir_action_name(a->kind),
             a->hand != IR_HAND_NONE ? " with the hand " : "", a->hand != IR_HAND_NONE ? ir_hand_name(a->hand) : "");
    return synth_action_error(plan, a, a->loc, d, msg);
}

static int check_trajectory(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    prim_set set;
    prims_for_action(m, a, &set);
    if (set.n == 0) return no_primitive(plan, a, d);
    int rc = 0, has = 0;
    for (size_t i = 0; i < a->nconstraints; i++) {
        const ir_constraint *con = &a->constraints[i];
        char msg[200];
        if (con->kind == IR_TRAJECTORY && con->joint_index == m->root_joint) {
            has = 1;
            continue;
        }
        snprintf(msg, sizeof msg, "%s supports only a trajectory of the hips (%s), not a %s on %s",
                 ir_action_name(a->kind), m->skel.joints[m->root_joint].name,
                 con->kind == IR_TRAJECTORY ? "trajectory" : "keyframe", con->joint);
        rc = synth_action_error(plan, a, con->loc, d, msg);
    }
    if (!has) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s needs a trajectory constraint on the hips (%s)", ir_action_name(a->kind),
                 m->skel.joints[m->root_joint].name);
        rc = synth_action_error(plan, a, a->loc, d, msg);
    }
    return rc;
}

static int check_sidestep(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    const ir_params *pr = &a->params;
    if (!(pr->present & IR_PARAM_DIRECTION) || pr->direction == IR_SIDE_NONE || !(pr->present & IR_PARAM_DISTANCE))
        return synth_action_error(plan, a, a->loc, d, "sidestep needs params.direction (left or right) and params.distance_cm");
    if (sidestep_prim(m, pr->direction) < 0) return no_primitive(plan, a, d);
    return synth_check_hips_path_only(m, plan, a, d);
}

int synth_check_hips_path_only(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    char msg[200];
    int paths = 0;
    for (size_t i = 0; i < a->nconstraints; i++) {
        const ir_constraint *con = &a->constraints[i];
        if (con->kind == IR_TRAJECTORY && con->joint_index == m->root_joint && !paths++) continue;
        snprintf(msg, sizeof msg, "%s takes at most a trajectory of the hips (%s: where it ends, facing what)",
                 ir_action_name(a->kind), m->skel.joints[m->root_joint].name);
        return synth_action_error(plan, a, con->loc, d, msg);
    }
    if (a->nevents) {
        snprintf(msg, sizeof msg, "%s takes no events", ir_action_name(a->kind));
        return synth_action_error(plan, a, a->events[0].loc, d, msg);
    }
    return 0;
}

static int check_wait(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    (void)m;
    if (a->nconstraints || a->nevents)
        return synth_action_error(plan, a, a->loc, d, "wait takes no constraints or events");
    return 0;
}

static const struct {
    ir_action_kind kind;
    action_check_fn check;
    action_run_fn run;
} dispatch[] = {
    {IR_WALK, check_trajectory, run_trajectory},
    {IR_CARRY, check_trajectory, run_trajectory},
    {IR_PICK, compose_check_hand, compose_run_hand},
    {IR_PLACE, compose_check_hand, compose_run_hand},
    {IR_INSERT, compose_check_hand, compose_run_hand},
    {IR_SCREW, compose_check_hand, compose_run_hand},
    {IR_TRANSFER, compose_check_transfer, compose_run_transfer},
    {IR_LOOK_AT, compose_check_look, compose_run_look},
    {IR_SIDESTEP, check_sidestep, run_sidestep},
    {IR_TURN, compose_check_turn, compose_run_turn},
    {IR_WAIT, check_wait, run_wait},
};

static int dispatch_of(ir_action_kind k)
{
    for (size_t i = 0; i < sizeof dispatch / sizeof dispatch[0]; i++)
        if (dispatch[i].kind == k) return (int)i;
    return -1;
}

int synth_check(const motion_model *m, ir_plan *plan, diag_sink *d)
{
    if (ir_validate(plan, d)) return -1;
    if (ir_resolve_joints(plan, &m->skel, d)) return -1;
    int rc = 0;
    for (size_t i = 0; i < plan->nactions; i++) {
        const ir_action *a = &plan->actions[i];
        int k = dispatch_of(a->kind);
        if (k < 0)
            rc = no_primitive(plan, a, d);
        else if (dispatch[k].check(m, plan, a, d))
            rc = -1;
    }
    return rc;
}

/* ================================================================ the run */

static void ctx_free(synth_ctx *c)
{
    if (c->aux)
        for (int i = 0; i < c->m->nprims; i++) {
            bspline_destroy(c->aux[i].spatial);
            bspline_destroy(c->aux[i].temporal);
            free(c->aux[i].lo);
            free(c->aux[i].hi);
            free(c->aux[i].node_ll);
            free(c->aux[i].sample_ll);
            free(c->aux[i].node_turn);
            free(c->aux[i].sample_turn);
            free(c->aux[i].mean0);
            free(c->aux[i].M0);
            free(c->aux[i].mean1);
            free(c->aux[i].M1);
        }
    free(c->aux);
    model_decoder_destroy(c->dec);
    free(c->bone_cm);
    free(c->basis);
    free(c->gmm_scratch);
    motion_free(&c->tmp);
    free(c->out.trans);
    free(c->out.rot);
    free(c->placed);
    for (int i = 0; i < SYNTH_NTRACKS; i++) track_free(&c->tracks[i]);
    free(c->twists);
    mirror_free(&c->mirror);
    if (c->has_rig) ik_rig_free(&c->rig);
}

/* The mirror map, measured on the model's standing pose.  Without joint
 * pairs the synthesis goes on without mirrored variants (has_mirror 0). */
static void init_mirror(synth_ctx *c)
{
    vec3 gp[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    if (!c->has_stand) return;
    fk_pose(&c->m->skel, c->stand_trans, c->stand_rot, gp, gr);
    diag_sink quiet;
    diag_sink_init(&quiet);
    c->has_mirror = !mirror_init(&c->mirror, &c->m->skel, c->stand_rot, synth_body_facing(c, gp, gr), &quiet);
    diag_sink_free(&quiet);
    /* mirrored hands are what the variants are for */
    int left = c->tracks[SYNTH_TRACK_LEFT].joint, right = c->tracks[SYNTH_TRACK_RIGHT].joint;
    if (c->has_mirror && (left < 0 || right < 0 || c->mirror.joint[left] != right)) {
        mirror_free(&c->mirror);
        c->has_mirror = 0;
    }
}

static int ctx_init(synth_ctx *c, const motion_model *m, const synth_options *o, diag_sink *d)
{
    memset(c, 0, sizeof *c);
    c->m = m;
    c->o = o;
    c->d = d;
    c->nj = m->skel.njoints;
    c->nd = 3 + 4 * c->nj;
    c->root = m->root_joint;
    c->out.nj = c->nj;
    int ok = 1, max_c = 4, max_n = 2;
    size_t max_gmm = 1;
    c->aux = xcalloc((size_t)m->nprims, sizeof *c->aux, &ok);
    c->bone_cm = xcalloc((size_t)c->nj, sizeof *c->bone_cm, &ok);
    c->dec = model_decoder_create(m, d);
    if (!c->dec) ok = 0;
    for (int i = 0; ok && i < m->nprims; i++) {
        const model_primitive *p = &m->prims[i];
        prim_aux *ax = &c->aux[i];
        ax->spatial = bspline_create(p->ncoefs, 0, p->nframes - 1, d);
        ax->temporal = bspline_create(p->ntcoefs, 1, p->nframes - 1, d);
        int dim = model_latent_dim(p);
        if (dim > MAX_LATENT) {
            ctx_free(c);
            return diag_error(d, NULL, 0, 0, "primitive %s: latent dimension %d is above the synthesis' %d", p->name,
                              dim, MAX_LATENT);
        }
        ax->lo = xcalloc((size_t)dim, sizeof(double), &ok);
        ax->hi = xcalloc((size_t)dim, sizeof(double), &ok);
        ax->node_ll = xcalloc((size_t)p->tree.nnodes, sizeof(double), &ok);
        ax->sample_ll = xcalloc((size_t)p->tree.nsamples, sizeof(double), &ok);
        ax->node_turn = xcalloc((size_t)p->tree.nnodes, sizeof(double), &ok);
        ax->sample_turn = xcalloc((size_t)p->tree.nsamples, sizeof(double), &ok);
        if (!ax->spatial || !ax->temporal || !ok) {
            ok = 0;
            break;
        }
        for (int k = 0; k < p->tree.nnodes; k++) ax->node_ll[k] = ax->node_turn[k] = NAN;
        for (int k = 0; k < p->tree.nsamples; k++) ax->sample_ll[k] = ax->sample_turn[k] = NAN;
        /* the latent box: every component's mean +- SYNTH_LATENT_BOUND_SD standard deviations */
        const gmm *g = &p->density;
        for (int k = 0; k < dim; k++) {
            ax->lo[k] = HUGE_VAL;
            ax->hi[k] = -HUGE_VAL;
        }
        for (int cpt = 0; cpt < g->k; cpt++)
            for (int k = 0; k < dim; k++) {
                const double *L = g->chol + (size_t)cpt * dim * dim + (size_t)k * dim;
                double var = 0;
                for (int t = 0; t <= k; t++) var += L[t] * L[t];
                double mu = g->means[(size_t)cpt * dim + k], sd = SYNTH_LATENT_BOUND_SD * sqrt(var);
                if (mu - sd < ax->lo[k]) ax->lo[k] = mu - sd;
                if (mu + sd > ax->hi[k]) ax->hi[k] = mu + sd;
            }
        if (p->ncoefs > max_c) max_c = p->ncoefs;
        if (p->ntcoefs > max_c) max_c = p->ntcoefs;
        int n = (int)ceil((p->nframes - 1) * MODEL_WARP_MAX_RATE) + 2;
        if (n > max_n) max_n = n;
        if (gmm_scratch_size(g) > max_gmm) max_gmm = gmm_scratch_size(g);
    }
    if (ok) {
        c->basis = xcalloc((size_t)max_c, sizeof(double), &ok);
        c->gmm_scratch = xcalloc(max_gmm, sizeof(double), &ok);
        if (ok && motion_init(&c->tmp, max_n, c->nj, m->fps)) ok = 0;
    }
    if (!ok) {
        ctx_free(c);
        return diag_error(d, NULL, 0, 0, "out of memory setting up the synthesis");
    }
    /* 2 x the distance from each joint to its farthest descendant (at least 5 cm) */
    double *ext = c->bone_cm;
    for (int j = c->nj - 1; j >= 0; j--) {
        const skel_joint *jt = &m->skel.joints[j];
        if (jt->has_end_site && vec3_len(jt->end_site) > ext[j]) ext[j] = vec3_len(jt->end_site);
        if (jt->parent >= 0) {
            double e = vec3_len(jt->offset) + ext[j];
            if (e > ext[jt->parent]) ext[jt->parent] = e;
        }
    }
    for (int j = 0; j < c->nj; j++) c->bone_cm[j] = 2.0 * (ext[j] > 5.0 ? ext[j] : 5.0);
    static const char *const facing_names[4] = {"LeftUpLeg", "RightUpLeg", "LeftArm", "RightArm"};
    int have = 1;
    for (int k = 0; k < 4; k++) {
        c->facing_joints[k] = ir_joint_lookup(&m->skel, facing_names[k]);
        have &= c->facing_joints[k] >= 0;
    }
    /* the rotations the facing depends on: the facing joints' ancestors (the hips alone without them) */
    char used[SKEL_MAX_JOINTS] = {0};
    used[c->root] = 1;
    for (int k = 0; have && k < 4; k++)
        for (int j = m->skel.joints[c->facing_joints[k]].parent; j >= 0; j = m->skel.joints[j].parent) used[j] = 1;
    for (int j = 0; j < c->nj && c->nfacing_params + 4 <= 64; j++)
        if (used[j])
            for (int i = 0; i < 4; i++) c->facing_params[c->nfacing_params++] = 3 + 4 * j + i;
    for (int j = c->root; j >= 0; j = m->skel.joints[j].parent) used[j] = 1;
    for (int k = 0; have && k < 4; k++) used[c->facing_joints[k]] = 1;
    for (int j = 0; j < c->nj; j++)
        if (used[j]) c->facing_chain[c->nfacing_chain++] = j;
    /* rotations needed: of the chain's inner joints, and the hips' when the facing is theirs */
    for (int i = 0; i < c->nfacing_chain; i++) {
        int j = c->facing_chain[i];
        c->facing_rot[i] = !have && j == c->root;
        for (int k = i + 1; k < c->nfacing_chain; k++)
            c->facing_rot[i] |= m->skel.joints[c->facing_chain[k]].parent == j;
    }
    static const char *const track_names[SYNTH_NTRACKS] = {"LeftHand", "RightHand", "Head"};
    for (int i = 0; i < SYNTH_NTRACKS; i++) c->tracks[i].joint = ir_joint_lookup(&m->skel, track_names[i]);
    c->has_stand = !model_standing_pose(m, c->dec, c->stand_trans, c->stand_rot);
    init_mirror(c);
    return 0;
}

/* Facing of the body as training measured it: the hips' and shoulders' left-right
 * axis turned to the front (atan2 of forward x, z). */
double synth_body_facing(const synth_ctx *c, const vec3 *gpos, const quat *grot)
{
    const int *j = c->facing_joints;
    if (j[0] < 0 || j[1] < 0 || j[2] < 0 || j[3] < 0) return heading_of(grot[c->root]);
    vec3 lr = vec3_add(vec3_sub(gpos[j[0]], gpos[j[1]]), vec3_sub(gpos[j[2]], gpos[j[3]]));
    vec3 fwd = vec3_cross(lr, vec3_make(0, 1, 0));
    return atan2(fwd.x, fwd.z);
}

/* Achieved values of every constraint, from the finished motion. */
static int measure_constraints(synth_ctx *c, sidecar *sc, const ir_plan *plan)
{
    vec3 *gpos = malloc((size_t)c->nj * sizeof *gpos);
    quat *grot = malloc((size_t)c->nj * sizeof *grot);
    if (!gpos || !grot) {
        free(gpos);
        free(grot);
        return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    for (size_t i = 0; i < sc->nactions; i++) {
        sidecar_action *sa = &sc->actions[i];
        const ir_action *a = &plan->actions[sa->index];
        for (size_t k = 0; k < a->nconstraints; k++) {
            const ir_constraint *con = &a->constraints[k];
            sidecar_constraint *scn = sidecar_add_constraint(sa);
            if (!scn) {
                free(gpos);
                free(grot);
                return diag_error(c->d, NULL, 0, 0, "out of memory");
            }
            scn->index = (int)k;
            scn->kind = con->kind;
            snprintf(scn->joint, sizeof scn->joint, "%s", c->m->skel.joints[con->joint_index].name);
            const ir_point *target;
            if (con->kind == IR_TRAJECTORY) {
                scn->frame = sa->last;
                target = &con->traj.points[con->traj.npoints - 1];
            } else {
                snprintf(scn->label, sizeof scn->label, "%s", con->key.label);
                scn->frame = sa->last;
                for (size_t l = 0; l < sa->nlabels; l++)
                    if (strcmp(sa->labels[l].label, con->key.label) == 0) {
                        scn->frame = sa->labels[l].frame;
                        break;
                    }
                target = &con->key.position;
            }
            fk_pose(&c->m->skel, out_trans(c, scn->frame), out_rot(c, scn->frame), gpos, grot);
            scn->target = target->p;
            scn->mask = target->mask;
            scn->achieved = gpos[con->joint_index];
            double e2 = 0;
            for (int ax = 0; ax < 3; ax++)
                if (target->mask & (1u << ax)) {
                    double e = vec3_get(scn->achieved, ax) - vec3_get(target->p, ax);
                    e2 += e * e;
                }
            scn->error_cm = sqrt(e2);
            if (con->kind == IR_KEYFRAME && scn->error_cm > SYNTH_KEY_WARN_CM) {
                ir_loc l;
                const char *file = action_where(plan, a, con->loc, &l);
                diag_add(c->d, DIAG_WARNING, file, l.line, l.col,
                         "%s misses its %s target by %.1f cm: outside what the model's %s primitives and IK editing "
                         "reach from where the worker stands",
                         scn->joint, scn->label, scn->error_cm, ir_action_name(a->kind));
            }
            if (con->kind == IR_TRAJECTORY && con->traj.has_end_facing) {
                scn->has_facing = 1;
                scn->target_facing_deg = con->traj.end_facing_deg;
                scn->achieved_facing_deg = synth_body_facing(c, gpos, grot) / GEOM_DEG;
                scn->facing_error_deg =
                    fabs(synth_wrap_angle((scn->achieved_facing_deg - scn->target_facing_deg) * GEOM_DEG)) / GEOM_DEG;
            }
        }
    }
    free(gpos);
    free(grot);
    return 0;
}

/* Foot contacts of a placed primitive from its labels: a foot is down from its
 * "SIDE_contact" to its "SIDE_liftoff", and at the start when its first label is
 * a liftoff; without labels for that foot it stays down.  A primitive with no
 * foot labels at all stands (reaches, retrieves): both feet stay down where
 * the step before left them, so a stance that differs from the captured one is
 * taken up by the legs, not by feet dragged over the floor (frames where the
 * capture lifts a foot are dropped after, see drop_raised). */
static int label_contacts(const synth_ctx *c, const placed_prim *pl, int side, unsigned char *contact)
{
    static const char *const down[2] = {"left_contact", "right_contact"}, *const up[2] = {"left_liftoff", "right_liftoff"};
    const model_primitive *p = &c->m->prims[pl->prim];
    if (pl->mirrored) side = 1 - side;
    int any = 0, first_kind = 1, first_frame = INT_MAX;
    for (int i = 0; i < p->nlabels; i++) {
        int d = strcmp(p->labels[i].name, down[0]) == 0 || strcmp(p->labels[i].name, down[1]) == 0;
        int u = strcmp(p->labels[i].name, up[0]) == 0 || strcmp(p->labels[i].name, up[1]) == 0;
        any |= d || u;
        if (strcmp(p->labels[i].name, down[side]) && strcmp(p->labels[i].name, up[side])) continue;
        if (pl->labels[i] < first_frame) {
            first_frame = pl->labels[i];
            first_kind = d ? 0 : 1; /* 1: the first event lifts the foot, so it starts down */
        }
    }
    if (!any) { /* a standing primitive (reach, retrieve): both feet stay where they are, unless lifted */
        memset(contact + pl->first, 1, (size_t)pl->n);
        return 1;
    }
    for (int k = 0; k < pl->n; k++) {
        int f = pl->first + k, state = first_kind, best = INT_MIN;
        for (int i = 0; i < p->nlabels; i++) {
            int d = strcmp(p->labels[i].name, down[side]) == 0, u = strcmp(p->labels[i].name, up[side]) == 0;
            if ((d || u) && pl->labels[i] <= f && pl->labels[i] > best) {
                best = pl->labels[i];
                state = d;
            }
        }
        contact[f] = (unsigned char)state;
    }
    return 1;
}

/* A label's contact lasts to the toe-off, but the ankle rolls forward over
 * the toes once the heel rises: frames where a leg's ankle is more than
 * height_cm above its lowest in the motion are not pinned. */
static int drop_raised(synth_ctx *c, const motion *m, const footlock_leg legs[2], double height_cm,
                       unsigned char *const contact[2])
{
    double *y = malloc((size_t)m->nframes * 2 * sizeof *y), lowest[2] = {HUGE_VAL, HUGE_VAL};
    vec3 *g = malloc((size_t)c->nj * sizeof *g);
    if (!y || !g) {
        free(y);
        free(g);
        return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(&c->m->skel, m, f, g, NULL);
        for (int s = 0; s < 2; s++) {
            y[2 * f + s] = g[legs[s].ankle].y;
            lowest[s] = fmin(lowest[s], y[2 * f + s]);
        }
    }
    for (int f = 0; f < m->nframes; f++)
        for (int s = 0; s < 2; s++)
            if (y[2 * f + s] > lowest[s] + height_cm) contact[s][f] = 0;
    free(y);
    free(g);
    return 0;
}

/* Planted feet do not slide: contacts from the primitives' foot labels (and
 * detection where no primitive has them), then footlock.h pins them. */
static int lock_feet(synth_ctx *c)
{
    if (!c->o->footlock || c->out.n < 3) return 0;
    footlock_leg legs[2];
    diag_sink quiet;
    diag_sink_init(&quiet);
    int have = !footlock_leg_find(&c->m->skel, FOOTLOCK_LEFT, &legs[0], &quiet) &&
               !footlock_leg_find(&c->m->skel, FOOTLOCK_RIGHT, &legs[1], &quiet);
    diag_sink_free(&quiet);
    if (!have) return 0; /* a skeleton without the two legs footlock knows */
    motion view = {c->out.n, c->nj, c->m->fps, c->out.trans, c->out.rot};
    footlock_options fo;
    footlock_options_default(&fo);
    unsigned char *contact[2] = {malloc((size_t)c->out.n), malloc((size_t)c->out.n)};
    int rc = contact[0] && contact[1] ? 0 : diag_error(c->d, NULL, 0, 0, "out of memory");
    for (int side = 0; !rc && side < 2; side++) {
        rc = footlock_detect(&c->m->skel, &view, &legs[side], &fo, contact[side], c->d);
        for (int i = 0; !rc && i < c->nplaced; i++) label_contacts(c, &c->placed[i], side, contact[side]);
    }
    if (!rc) rc = drop_raised(c, &view, legs, fo.height_cm, contact);
    footlock_report rep;
    if (!rc) rc = footlock_apply(&c->m->skel, &view, legs, 2, (const unsigned char *const *)contact, &fo, &rep, c->d);
    free(contact[0]);
    free(contact[1]);
    return rc;
}

/* Events at the frames of their labels. */
static int place_events(synth_ctx *c, action_run *ar)
{
    const ir_action *a = ar->a;
    for (size_t i = 0; i < a->nevents; i++) {
        const ir_event *e = &a->events[i];
        int frame = ar->sa->last;
        for (size_t l = 0; l < ar->sa->nlabels; l++)
            if (strcmp(ar->sa->labels[l].label, e->label) == 0) {
                frame = ar->sa->labels[l].frame;
                break;
            }
        if (!sidecar_add_event(ar->sa, e->kind, e->label, c->m->skel.joints[e->joint_index].name, e->object, frame))
            return diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    return 0;
}

int synth_plan(const motion_model *m, const char *model_file, ir_plan *plan, const synth_options *o, motion *out,
               sidecar *sc, synth_stats *stats, diag_sink *d)
{
    memset(out, 0, sizeof *out);
    sidecar_init(sc);
    if (synth_check(m, plan, d)) {
        sidecar_free(sc);
        return -1;
    }
    double t0 = synth_now();
    synth_ctx c;
    if (ctx_init(&c, m, o, d)) {
        sidecar_free(sc);
        return -1;
    }
    int rc = sidecar_set_names(sc, plan->name, model_file) ? diag_error(d, NULL, 0, 0, "out of memory") : 0;
    sc->fps = m->fps;
    sc->njoints = m->skel.njoints;
    sc->seed = o->seed;
    c.pos = plan->start_position;
    c.heading = plan->start_facing_deg * GEOM_DEG;
    for (size_t i = 0; !rc && i < plan->nactions; i++) {
        const ir_action *a = &plan->actions[i];
        action_run ar = {a, i + 1 < plan->nactions ? &plan->actions[i + 1] : NULL, sidecar_add_action(sc, (int)i, a),
                         c.out.n};
        if (!ar.sa) {
            rc = diag_error(d, NULL, 0, 0, "out of memory");
            break;
        }
        size_t reported = d->count;
        rc = dispatch[dispatch_of(a->kind)].run(&c, &ar);
        if (!rc) rc = compose_hold_layer(&c, &ar);
        if (rc) {
            locate_errors(plan, a, d, reported);
            break;
        }
        ar.sa->first = c.out.n > 0 && ar.first_frame > 0 ? ar.first_frame : 0;
        ar.sa->last = c.out.n > 0 ? c.out.n - 1 : 0;
        if (ar.sa->first > ar.sa->last) ar.sa->first = ar.sa->last;
        rc = place_events(&c, &ar);
    }
    if (!rc && c.out.n == 0) rc = synth_ensure_pose(&c);
    if (!rc) rc = lock_feet(&c);
    /* foot locking turns legs under feet that keep their global rotations,
     * and seams blend between poses: what that takes beyond a range is brought
     * in before the tracks' IK, which moves joints only within their ranges */
    if (!rc) rc = clamp_into_limits(&c, c.out.rot, c.out.n);
    if (!rc) rc = compose_apply(&c);
    if (!rc) rc = measure_constraints(&c, sc, plan);
    if (!rc && motion_init(out, c.out.n, c.nj, m->fps)) rc = diag_error(d, NULL, 0, 0, "out of memory");
    if (!rc) {
        memcpy(out->trans, c.out.trans, (size_t)c.out.n * c.nj * sizeof(vec3));
        memcpy(out->rot, c.out.rot, (size_t)c.out.n * c.nj * sizeof(quat));
        sc->nframes = c.out.n;
    }
    c.st.nframes = c.out.n;
    c.st.seconds = synth_now() - t0;
    c.st.prim_seconds_mean = c.st.nprims ? c.st.seconds / c.st.nprims : 0;
    if (stats) *stats = c.st;
    ctx_free(&c);
    if (rc) {
        motion_free(out);
        sidecar_free(sc);
    }
    return rc;
}
