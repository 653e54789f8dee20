#include "runtime/core/gmm.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double LOG_2PI = 1.8378770664093454836;

int gmm_alloc(gmm *g, int k, int d, diag_sink *dg)
{
    memset(g, 0, sizeof *g);
    if (k < 1 || d < 1) return diag_error(dg, NULL, 0, 0, "Gaussian mixture of %d components of dimension %d", k, d);
    g->k = k;
    g->d = d;
    g->weights = calloc((size_t)k, sizeof *g->weights);
    g->means = calloc((size_t)k * d, sizeof *g->means);
    g->chol = calloc((size_t)k * d * d, sizeof *g->chol);
    g->log_coef = calloc((size_t)k, sizeof *g->log_coef);
    if (!g->weights || !g->means || !g->chol || !g->log_coef) {
        gmm_free(g);
        return diag_error(dg, NULL, 0, 0, "out of memory for a Gaussian mixture of %d x %d", k, d);
    }
    return 0;
}

void gmm_free(gmm *g)
{
    free(g->weights);
    free(g->means);
    free(g->chol);
    free(g->log_coef);
    memset(g, 0, sizeof *g);
}

int gmm_prepare(gmm *g, diag_sink *dg)
{
    const int k = g->k, d = g->d;
    double sum = 0;
    for (int c = 0; c < k; c++) {
        if (!(g->weights[c] > 0) || !isfinite(g->weights[c]))
            return diag_error(dg, NULL, 0, 0, "mixture component %d has weight %g", c, g->weights[c]);
        sum += g->weights[c];
    }
    if (fabs(sum - 1.0) > 1e-6) return diag_error(dg, NULL, 0, 0, "mixture weights sum to %.9g, not 1", sum);
    for (int c = 0; c < k; c++) {
        const double *l = g->chol + (size_t)c * d * d;
        double log_det_half = 0;
        for (int i = 0; i < d; i++) {
            if (!isfinite(g->means[(size_t)c * d + i]))
                return diag_error(dg, NULL, 0, 0, "mixture component %d has a non-finite mean", c);
            for (int j = 0; j < d; j++) {
                double v = l[(size_t)i * d + j];
                if (!isfinite(v) || (j > i && v != 0) || (j == i && !(v > 0)))
                    return diag_error(dg, NULL, 0, 0,
                                      "mixture component %d: covariance factor entry (%d, %d) = %g is not a "
                                      "lower Cholesky factor",
                                      c, i, j, v);
            }
            log_det_half += log(l[(size_t)i * d + i]);
        }
        g->log_coef[c] = log(g->weights[c]) - 0.5 * d * LOG_2PI - log_det_half;
    }
    return 0;
}

size_t gmm_scratch_size(const gmm *g) { return (size_t)g->k * ((size_t)g->d + 1); }

void gmm_residual(const gmm *g, int c, const double *x, double *r)
{
    const int d = g->d;
    const double *l = g->chol + (size_t)c * d * d, *mu = g->means + (size_t)c * d;
    for (int i = 0; i < d; i++) {
        const double *row = l + (size_t)i * d;
        double s = x[i] - mu[i];
        for (int j = 0; j < i; j++) s -= row[j] * r[j];
        r[i] = s / row[i];
    }
}

/* Fills scratch with the k component log terms followed by the k residuals; returns log p(x). */
static double component_terms(const gmm *g, const double *x, double *scratch)
{
    const int k = g->k, d = g->d;
    double *terms = scratch, *res = scratch + k;
    double best = -INFINITY;
    for (int c = 0; c < k; c++) {
        double *r = res + (size_t)c * d, m2 = 0;
        gmm_residual(g, c, x, r);
        for (int i = 0; i < d; i++) m2 += r[i] * r[i];
        terms[c] = g->log_coef[c] - 0.5 * m2;
        if (terms[c] > best) best = terms[c];
    }
    if (best == -INFINITY) return best; /* x infinitely far from every component */
    double sum = 0;
    for (int c = 0; c < k; c++) sum += exp(terms[c] - best);
    return best + log(sum);
}

double gmm_log_density(const gmm *g, const double *x, double *scratch) { return component_terms(g, x, scratch); }

double gmm_log_density_grad(const gmm *g, const double *x, double *grad, double *scratch)
{
    const int k = g->k, d = g->d;
    double lp = component_terms(g, x, scratch);
    for (int i = 0; i < d; i++) grad[i] = 0;
    if (!isfinite(lp)) return lp;
    for (int c = 0; c < k; c++) {
        double gamma = exp(scratch[c] - lp);
        if (gamma == 0) continue;
        /* S^-1 (x - mu) = L^-T r: back substitution, in place on r. */
        const double *l = g->chol + (size_t)c * d * d;
        double *r = scratch + k + (size_t)c * d;
        for (int i = d - 1; i >= 0; i--) {
            double s = r[i];
            for (int j = i + 1; j < d; j++) s -= l[(size_t)j * d + i] * r[j];
            r[i] = s / l[(size_t)i * d + i];
        }
        for (int i = 0; i < d; i++) grad[i] -= gamma * r[i];
    }
    return lp;
}

static int pick_component(const gmm *g, rng *r)
{
    double u = rng_uniform(r), acc = 0;
    for (int i = 0; i < g->k - 1; i++) {
        acc += g->weights[i];
        if (u < acc) return i;
    }
    return g->k - 1; /* the last one absorbs the rounding of the weight sum */
}

/* x <- mu_c + L_c z in place: row i reads z_0..z_i, which rows below i have not overwritten. */
static void colour_draw(const gmm *g, int c, double *x)
{
    const int d = g->d;
    const double *l = g->chol + (size_t)c * d * d, *mu = g->means + (size_t)c * d;
    for (int i = d - 1; i >= 0; i--) {
        double s = mu[i];
        for (int j = 0; j <= i; j++) s += l[(size_t)i * d + j] * x[j];
        x[i] = s;
    }
}

void gmm_sample(const gmm *g, rng *r, double *x, int *component)
{
    int c = pick_component(g, r);
    rng_normal_fill(r, x, (size_t)g->d);
    colour_draw(g, c, x);
    if (component) *component = c;
}

void gmm_sample_typical(const gmm *g, rng *r, double *x, int *component)
{
    int c = pick_component(g, r);
    /* about half of all draws qualify: 64 tries fail with probability ~1e-19,
     * and the last draw is then scaled onto the boundary */
    double r2 = 0;
    for (int attempt = 0; attempt < 64; attempt++) {
        rng_normal_fill(r, x, (size_t)g->d);
        r2 = 0;
        for (int i = 0; i < g->d; i++) r2 += x[i] * x[i];
        if (r2 <= g->d) break;
    }
    if (r2 > g->d) {
        double s = sqrt(g->d / r2);
        for (int i = 0; i < g->d; i++) x[i] *= s;
    }
    colour_draw(g, c, x);
    if (component) *component = c;
}
