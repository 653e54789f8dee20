#include "runtime/offline/gmm_fit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/offline/kmeans.h"
#include "runtime/offline/linalg.h"

void gmm_fit_default_options(gmm_fit_options *o)
{
    o->criterion = GMM_SELECT_AIC;
    o->kmax = 8;
    o->max_iter = 300;
    o->tol = 1e-5;
    o->reg = 1e-6;
    o->kmeans_iter = 20;
    o->kmeans_runs = 5;
    o->max_reseeds = 3;
    o->seed = 1;
}

/* Smallest effective count a component may keep before it is re-seeded or dropped. */
static const double MIN_SUPPORT = 2.0;

typedef struct {
    const double *x;
    int n, d;
    const gmm_fit_options *o;
    gmm g;            /* current parameters; g.k shrinks when components are dropped */
    double *resp;     /* [n * k] log terms, then responsibilities */
    double *point_ll; /* [n] log-likelihood of every sample (a proxy before the first E-step) */
    double *centred;  /* [n * d] */
    double *cov;      /* [d * d] */
    double *var;      /* [d] */
    double *nk;       /* [k] effective counts */
    int *slot_of;     /* [k] destination slot of each component in an M-step; -1 = dropped */
    int *picked;      /* [k] samples re-seeded at in one M-step */
    char *diagonal;   /* [k] covariance is diagonal */
    double *data_var; /* [d] per-dimension variance of the data */
    double data_trace_per_dim;
    int reseeds, dropped;
    diag_sink *dg;
} em_state;

static void em_free(em_state *s)
{
    gmm_free(&s->g);
    free(s->resp);
    free(s->point_ll);
    free(s->centred);
    free(s->cov);
    free(s->var);
    free(s->nk);
    free(s->slot_of);
    free(s->picked);
    free(s->diagonal);
    free(s->data_var);
}

static int em_alloc(em_state *s, const double *x, int n, int d, int k, const gmm_fit_options *o, diag_sink *dg)
{
    memset(s, 0, sizeof *s);
    s->x = x;
    s->n = n;
    s->d = d;
    s->o = o;
    s->dg = dg;
    if (gmm_alloc(&s->g, k, d, dg)) return -1;
    s->resp = malloc((size_t)n * k * sizeof *s->resp);
    s->point_ll = malloc((size_t)n * sizeof *s->point_ll);
    s->centred = malloc((size_t)n * d * sizeof *s->centred);
    s->cov = malloc((size_t)d * d * sizeof *s->cov);
    s->var = malloc((size_t)d * sizeof *s->var);
    s->nk = malloc((size_t)k * sizeof *s->nk);
    s->slot_of = malloc((size_t)k * sizeof *s->slot_of);
    s->picked = malloc((size_t)k * sizeof *s->picked);
    s->diagonal = malloc((size_t)k);
    s->data_var = calloc((size_t)d, sizeof *s->data_var);
    if (!s->resp || !s->point_ll || !s->centred || !s->cov || !s->var || !s->nk || !s->slot_of || !s->picked ||
        !s->diagonal || !s->data_var) {
        em_free(s);
        return diag_error(dg, NULL, 0, 0, "out of memory fitting a %d-component mixture to %d x %d data", k, n, d);
    }
    for (int j = 0; j < d; j++) {
        double mean = 0, var = 0;
        for (int i = 0; i < n; i++) mean += x[(size_t)i * d + j];
        mean /= n;
        for (int i = 0; i < n; i++) var += (x[(size_t)i * d + j] - mean) * (x[(size_t)i * d + j] - mean);
        s->data_var[j] = var / n;
        s->data_trace_per_dim += s->data_var[j] / d;
    }
    return 0;
}

/* The ridge added to a covariance with the given trace. */
static double ridge(const em_state *s, double trace)
{
    double scale = trace > 0 ? trace / s->d : s->data_trace_per_dim;
    return s->o->reg * (scale > 0 ? scale : 1.0);
}

/* Factor of the diagonal covariance diag(var) + ridge into slot. */
static void set_diagonal_factor(em_state *s, int slot, const double *var, int stride)
{
    const int d = s->d;
    double *l = s->g.chol + (size_t)slot * d * d, trace = 0;
    for (int j = 0; j < d; j++) trace += var[(size_t)j * stride];
    double eps = ridge(s, trace);
    memset(l, 0, (size_t)d * d * sizeof *l);
    for (int j = 0; j < d; j++) l[(size_t)j * d + j] = sqrt(var[(size_t)j * stride] + eps);
    s->diagonal[slot] = 1;
}

/* Responsibilities below this contribute nothing measurable to a component's moments
 * (at most n * 1e-12 of its weight) and are skipped, which makes the M-step of separated
 * components cost their own size rather than n. */
static const double NEGLIGIBLE_RESP = 1e-12;

/* Mean and covariance of responsibility column c into slot (slot <= c). */
static int update_component(em_state *s, int c, int slot)
{
    const int n = s->n, d = s->d, k = s->g.k;
    const double nk = s->nk[c];
    double *mu = s->g.means + (size_t)slot * d;
    for (int j = 0; j < d; j++) mu[j] = 0;
    for (int i = 0; i < n; i++) {
        double r = s->resp[(size_t)i * k + c];
        if (r < NEGLIGIBLE_RESP) continue;
        const double *xi = s->x + (size_t)i * d;
        for (int j = 0; j < d; j++) mu[j] += r * xi[j];
    }
    for (int j = 0; j < d; j++) mu[j] /= nk;
    /* sqrt(r_i) (x_i - mu) rows, so the weighted scatter is one Gram product. */
    int rows = 0;
    for (int i = 0; i < n; i++) {
        double r = s->resp[(size_t)i * k + c];
        if (r < NEGLIGIBLE_RESP) continue;
        double w = sqrt(r);
        const double *xi = s->x + (size_t)i * d;
        double *di = s->centred + (size_t)rows++ * d;
        for (int j = 0; j < d; j++) di[j] = w * (xi[j] - mu[j]);
    }
    linalg_gram(rows, d, s->centred, s->cov);
    for (int j = 0; j < d * d; j++) s->cov[j] /= nk;
    if (nk <= d) { /* too little support for d(d+1)/2 covariance parameters */
        set_diagonal_factor(s, slot, s->cov, d + 1);
        return 0;
    }
    double trace = 0;
    for (int j = 0; j < d; j++) trace += s->cov[(size_t)j * d + j];
    double eps = ridge(s, trace);
    for (int j = 0; j < d; j++) s->cov[(size_t)j * d + j] += eps;
    s->diagonal[slot] = 0;
    return linalg_cholesky(d, s->cov, s->g.chol + (size_t)slot * d * d, NULL, s->dg);
}

/* A broad diagonal component at the worst-explained sample not picked yet in this M-step. */
static void reseed_component(em_state *s, int slot, int npicked, int kept)
{
    int worst = -1;
    for (int i = 0; i < s->n; i++) {
        int taken = 0;
        for (int p = 0; p < npicked; p++) taken |= s->picked[p] == i;
        if (!taken && (worst < 0 || s->point_ll[i] < s->point_ll[worst])) worst = i;
    }
    s->picked[npicked] = worst;
    memcpy(s->g.means + (size_t)slot * s->d, s->x + (size_t)worst * s->d, (size_t)s->d * sizeof(double));
    for (int j = 0; j < s->d; j++) s->var[j] = s->data_var[j] / kept;
    set_diagonal_factor(s, slot, s->var, 1);
}

/* M-step from s->resp (n × k).  *changed says a component was re-seeded or dropped. */
static int m_step(em_state *s, int *changed)
{
    const int n = s->n, k = s->g.k;
    *changed = 0;
    for (int c = 0; c < k; c++) s->nk[c] = 0;
    for (int i = 0; i < n; i++)
        for (int c = 0; c < k; c++) s->nk[c] += s->resp[(size_t)i * k + c];
    int best = 0;
    for (int c = 1; c < k; c++)
        if (s->nk[c] > s->nk[best]) best = c;
    /* Decide first: degenerate components are re-seeded while allowed, then dropped;
     * the best supported one always stays. */
    int kept = 0, reseeds = 0;
    for (int c = 0; c < k; c++) {
        if (s->nk[c] >= MIN_SUPPORT || c == best) {
            s->slot_of[c] = kept++;
        } else if (s->reseeds + reseeds < s->o->max_reseeds) {
            s->slot_of[c] = kept++;
            reseeds++;
        } else {
            s->slot_of[c] = -1;
            s->dropped++;
        }
    }
    *changed = reseeds > 0 || kept < k;
    /* Slots increase with c and never exceed it: writing slot leaves later columns intact. */
    int npicked = 0;
    for (int c = 0; c < k; c++) {
        int slot = s->slot_of[c];
        if (slot < 0) continue;
        if (s->nk[c] >= MIN_SUPPORT || c == best) {
            if (update_component(s, c, slot)) return -1;
            s->nk[slot] = s->nk[c];
        } else {
            reseed_component(s, slot, npicked++, kept);
            s->nk[slot] = (double)n / kept;
        }
    }
    s->reseeds += reseeds;
    s->g.k = kept;
    double total = 0;
    for (int c = 0; c < kept; c++) total += s->nk[c];
    for (int c = 0; c < kept; c++) s->g.weights[c] = s->nk[c] / total;
    return gmm_prepare(&s->g, s->dg);
}

/* E-step: responsibilities into s->resp, per-sample log-likelihoods; returns the total. */
static double e_step(em_state *s)
{
    const int n = s->n, d = s->d, k = s->g.k;
    for (int c = 0; c < k; c++) {
        const double *mu = s->g.means + (size_t)c * d;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < d; j++) s->centred[(size_t)i * d + j] = s->x[(size_t)i * d + j] - mu[j];
        linalg_solve_lower_rows(n, d, s->g.chol + (size_t)c * d * d, s->centred);
        for (int i = 0; i < n; i++) {
            const double *r = s->centred + (size_t)i * d;
            double m2 = 0;
            for (int j = 0; j < d; j++) m2 += r[j] * r[j];
            s->resp[(size_t)i * k + c] = s->g.log_coef[c] - 0.5 * m2;
        }
    }
    double total = 0;
    for (int i = 0; i < n; i++) {
        double *row = s->resp + (size_t)i * k, best = row[0], sum = 0;
        for (int c = 1; c < k; c++)
            if (row[c] > best) best = row[c];
        for (int c = 0; c < k; c++) sum += row[c] - best > -700 ? exp(row[c] - best) : 0;
        double lse = best + log(sum);
        for (int c = 0; c < k; c++) {
            double v = row[c] - lse;
            row[c] = v > -700 ? exp(v) : 0; /* below, exp underflows (slowly) to 0 anyway */
        }
        s->point_ll[i] = lse;
        total += lse;
    }
    return total;
}

/* Hard assignments of the best k-means run as responsibilities, then one M-step. */
static int initialise(em_state *s, rng *r)
{
    const int n = s->n, d = s->d, k = s->g.k;
    int *assign = malloc(2 * (size_t)n * sizeof *assign);
    double *centers = malloc(2 * (size_t)k * d * sizeof *centers);
    if (!assign || !centers) {
        free(assign);
        free(centers);
        return diag_error(s->dg, NULL, 0, 0, "out of memory initialising a %d-component mixture", k);
    }
    int *trial = assign + n;
    double *trial_centers = centers + (size_t)k * d;
    double best = INFINITY;
    for (int run = 0; run < (s->o->kmeans_runs > 1 ? s->o->kmeans_runs : 1); run++) {
        kmeans_report rep;
        if (kmeans_fit(s->x, n, d, k, s->o->kmeans_iter, r, trial_centers, trial, &rep, s->dg)) {
            free(assign);
            free(centers);
            return -1;
        }
        if (rep.inertia < best) {
            best = rep.inertia;
            memcpy(assign, trial, (size_t)n * sizeof *assign);
            memcpy(centers, trial_centers, (size_t)k * d * sizeof *centers);
        }
    }
    memset(s->resp, 0, (size_t)n * k * sizeof *s->resp);
    for (int i = 0; i < n; i++) {
        s->resp[(size_t)i * k + assign[i]] = 1;
        /* worst explained = farthest from its centre, until there are likelihoods */
        double e = 0;
        for (int j = 0; j < d; j++) {
            double v = s->x[(size_t)i * d + j] - centers[(size_t)assign[i] * d + j];
            e += v * v;
        }
        s->point_ll[i] = -e;
    }
    free(assign);
    free(centers);
    int changed;
    return m_step(s, &changed);
}

static int count_params(const em_state *s)
{
    const int k = s->g.k, d = s->d;
    int p = k * d + k - 1;
    for (int c = 0; c < k; c++) p += s->diagonal[c] ? d : d * (d + 1) / 2;
    return p;
}

int gmm_fit_em(const double *data, int n, int d, int k, const gmm_fit_options *o, gmm *out, gmm_fit_report *report,
               diag_sink *dg)
{
    memset(out, 0, sizeof *out);
    if (n < 2 || d < 1 || k < 1 || k > n)
        return diag_error(dg, NULL, 0, 0, "cannot fit %d mixture components to %d samples of dimension %d", k, n, d);
    for (size_t i = 0; i < (size_t)n * d; i++)
        if (!isfinite(data[i]))
            return diag_error(dg, NULL, 0, 0, "mixture training sample %zu has a non-finite value", i / (size_t)d);
    em_state s;
    if (em_alloc(&s, data, n, d, k, o, dg)) return -1;
    rng r;
    rng_seed_stream(&r, o->seed, (uint64_t)k);
    gmm_fit_report rep;
    memset(&rep, 0, sizeof rep);
    rep.k_requested = k;
    int rc = initialise(&s, &r);
    double ll = -INFINITY, prev = -INFINITY;
    int changed = 1;
    while (rc == 0) {
        ll = e_step(&s);
        if (!changed && fabs(ll - prev) < o->tol * n) {
            rep.converged = 1;
            break;
        }
        if (rep.iterations == o->max_iter) break;
        rc = m_step(&s, &changed);
        prev = ll;
        rep.iterations++;
    }
    if (rc == 0 && !isfinite(ll))
        rc = diag_error(dg, NULL, 0, 0, "mixture log-likelihood is not finite (data scale %g)",
                        s.data_trace_per_dim);
    if (rc == 0 && (rc = gmm_alloc(out, s.g.k, d, dg)) == 0) {
        memcpy(out->weights, s.g.weights, (size_t)s.g.k * sizeof(double));
        memcpy(out->means, s.g.means, (size_t)s.g.k * d * sizeof(double));
        memcpy(out->chol, s.g.chol, (size_t)s.g.k * d * d * sizeof(double));
        rc = gmm_prepare(out, dg);
    }
    if (rc == 0) {
        rep.k = s.g.k;
        rep.reseeds = s.reseeds;
        rep.dropped = s.dropped;
        for (int c = 0; c < s.g.k; c++) rep.diagonal += s.diagonal[c];
        rep.nparams = count_params(&s);
        rep.loglik = ll;
        rep.mean_loglik = ll / n;
        rep.aic = 2.0 * rep.nparams - 2.0 * ll;
        rep.bic = rep.nparams * log((double)n) - 2.0 * ll;
        if (report) *report = rep;
    } else {
        gmm_free(out);
    }
    em_free(&s);
    return rc;
}

int gmm_fit_select(const double *data, int n, int d, const gmm_fit_options *o, gmm *best, gmm_fit_report *reports,
                   int *nreports, int *chosen, diag_sink *dg)
{
    memset(best, 0, sizeof *best);
    if (o->kmax < 1) return diag_error(dg, NULL, 0, 0, "mixture model selection needs kmax >= 1, got %d", o->kmax);
    int kmax = o->kmax < n ? o->kmax : n, pick = -1;
    double best_score = INFINITY;
    for (int k = 1; k <= kmax; k++) {
        gmm g;
        gmm_fit_report rep;
        if (gmm_fit_em(data, n, d, k, o, &g, &rep, dg)) {
            gmm_free(best);
            return -1;
        }
        if (reports) reports[k - 1] = rep;
        double score = o->criterion == GMM_SELECT_BIC ? rep.bic : rep.aic;
        if (score < best_score) {
            best_score = score;
            pick = k - 1;
            gmm_free(best);
            *best = g;
        } else {
            gmm_free(&g);
        }
    }
    if (nreports) *nreports = kmax;
    if (chosen) *chosen = pick;
    return 0;
}
