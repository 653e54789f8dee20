#include "runtime/core/bspline.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_bspline.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_vector.h>

struct bspline {
    int ncoeffs;
    double t0, t1;
    gsl_bspline_workspace *ws;
    gsl_vector *values; /* all ncoeffs basis values, GSL's output buffer */
};

bspline *bspline_create(int ncoeffs, double t0, double t1, diag_sink *d)
{
    if (ncoeffs < BSPLINE_ORDER) {
        diag_error(d, NULL, 0, 0, "a cubic B-spline basis needs at least %d functions, got %d", BSPLINE_ORDER,
                   ncoeffs);
        return NULL;
    }
    if (!(t0 < t1) || !isfinite(t0) || !isfinite(t1)) {
        diag_error(d, NULL, 0, 0, "B-spline domain [%g, %g] is empty or not finite", t0, t1);
        return NULL;
    }
    /* Errors are values here: GSL's default handler would abort the process.
     * Our arguments are validated, so only allocation failures remain. */
    gsl_set_error_handler_off();
    bspline *b = calloc(1, sizeof *b);
    if (b) {
        b->ncoeffs = ncoeffs;
        b->t0 = t0;
        b->t1 = t1;
        /* ncoeffs = nbreak + order - 2 */
        b->ws = gsl_bspline_alloc(BSPLINE_ORDER, (size_t)(ncoeffs - BSPLINE_ORDER + 2));
        b->values = gsl_vector_alloc((size_t)ncoeffs);
    }
    if (!b || !b->ws || !b->values || gsl_bspline_knots_uniform(t0, t1, b->ws) != GSL_SUCCESS) {
        bspline_destroy(b);
        diag_error(d, NULL, 0, 0, "out of memory creating a B-spline basis of %d functions", ncoeffs);
        return NULL;
    }
    return b;
}

void bspline_destroy(bspline *b)
{
    if (!b) return;
    if (b->ws) gsl_bspline_free(b->ws);
    if (b->values) gsl_vector_free(b->values);
    free(b);
}

int bspline_ncoeffs(const bspline *b) { return b->ncoeffs; }
double bspline_t0(const bspline *b) { return b->t0; }
double bspline_t1(const bspline *b) { return b->t1; }

static double clamp_time(const bspline *b, double t)
{
    if (!(t > b->t0)) return b->t0; /* also maps NaN to t0 */
    return t < b->t1 ? t : b->t1;
}

static const double *eval_all(bspline *b, double t)
{
    gsl_bspline_eval(clamp_time(b, t), b->values, b->ws);
    return b->values->data;
}

/* The knot interval holding t; the nonzero functions there are span .. span+3. */
static int knot_span(const bspline *b, double t)
{
    int intervals = b->ncoeffs - BSPLINE_ORDER + 1;
    int span = (int)floor((clamp_time(b, t) - b->t0) / (b->t1 - b->t0) * intervals);
    if (span < 0) span = 0;
    if (span > intervals - 1) span = intervals - 1;
    return span;
}

void bspline_basis(bspline *b, double t, double *values)
{
    memcpy(values, eval_all(b, t), (size_t)b->ncoeffs * sizeof *values);
}

void bspline_eval(bspline *b, const double *coeffs, int dims, double t, double *out)
{
    const double *v = eval_all(b, t);
    int first = knot_span(b, t);
    for (int k = 0; k < dims; k++) out[k] = 0;
    for (int a = 0; a < BSPLINE_ORDER; a++) {
        const double *c = coeffs + (size_t)(first + a) * dims;
        for (int k = 0; k < dims; k++) out[k] += v[first + a] * c[k];
    }
}

/* Banded Cholesky of the Gram matrix B^T B (bandwidth order-1); 0 on success, -1 when a pivot
 * vanishes, i.e. some coefficient is not determined by the sample times. */
static int gram_cholesky(double *l, int n)
{
    const int band = BSPLINE_ORDER - 1;
    for (int i = 0; i < n; i++) {
        int j0 = i - band > 0 ? i - band : 0;
        for (int j = j0; j <= i; j++) {
            double s = l[(size_t)i * n + j];
            /* row j is nonzero from j - band <= j0 on */
            for (int k = j0; k < j; k++) s -= l[(size_t)i * n + k] * l[(size_t)j * n + k];
            if (j < i) {
                l[(size_t)i * n + j] = s / l[(size_t)j * n + j];
            } else {
                double diag = l[(size_t)i * n + i];
                if (!(s > 1e-12 * diag)) return -1;
                l[(size_t)i * n + i] = sqrt(s);
            }
        }
    }
    return 0;
}

int bspline_grid_init(bspline_grid *g, bspline *b, const double *times, int nsamples, diag_sink *d)
{
    memset(g, 0, sizeof *g);
    if (nsamples < 1) return diag_error(d, NULL, 0, 0, "a B-spline grid needs at least one time, got %d", nsamples);
    int n = b->ncoeffs;
    g->ncoeffs = n;
    g->nsamples = nsamples;
    g->first = malloc((size_t)nsamples * sizeof *g->first);
    g->values = malloc((size_t)nsamples * BSPLINE_ORDER * sizeof *g->values);
    double *gram = calloc((size_t)n * n, sizeof *gram);
    if (!g->first || !g->values || !gram) {
        free(gram);
        bspline_grid_free(g);
        return diag_error(d, NULL, 0, 0, "out of memory sampling a B-spline basis at %d times", nsamples);
    }
    for (int s = 0; s < nsamples; s++) {
        const double *all = eval_all(b, times[s]);
        int f = knot_span(b, times[s]);
        double *v = g->values + (size_t)s * BSPLINE_ORDER;
        g->first[s] = f;
        memcpy(v, all + f, BSPLINE_ORDER * sizeof *v);
        for (int a = 0; a < BSPLINE_ORDER; a++)
            for (int c = 0; c <= a; c++) gram[(size_t)(f + a) * n + f + c] += v[a] * v[c];
    }
    if (gram_cholesky(gram, n) == 0) {
        g->gram_chol = gram;
    } else {
        free(gram);
    }
    return 0;
}

int bspline_grid_init_uniform(bspline_grid *g, bspline *b, int nsamples, diag_sink *d)
{
    memset(g, 0, sizeof *g);
    if (nsamples < 2) return diag_error(d, NULL, 0, 0, "a uniform B-spline grid needs at least 2 times, got %d", nsamples);
    double *times = malloc((size_t)nsamples * sizeof *times);
    if (!times) return diag_error(d, NULL, 0, 0, "out of memory sampling a B-spline basis at %d times", nsamples);
    for (int s = 0; s < nsamples; s++)
        times[s] = s == nsamples - 1 ? b->t1 : b->t0 + (b->t1 - b->t0) * s / (nsamples - 1);
    int rc = bspline_grid_init(g, b, times, nsamples, d);
    free(times);
    return rc;
}

void bspline_grid_free(bspline_grid *g)
{
    free(g->first);
    free(g->values);
    free(g->gram_chol);
    memset(g, 0, sizeof *g);
}

void bspline_grid_dense(const bspline_grid *g, double *basis)
{
    memset(basis, 0, (size_t)g->nsamples * g->ncoeffs * sizeof *basis);
    for (int s = 0; s < g->nsamples; s++)
        memcpy(basis + (size_t)s * g->ncoeffs + g->first[s], g->values + (size_t)s * BSPLINE_ORDER,
               BSPLINE_ORDER * sizeof *basis);
}

int bspline_grid_fit(const bspline_grid *g, const double *samples, int dims, double *coeffs, diag_sink *d)
{
    const int n = g->ncoeffs, band = BSPLINE_ORDER - 1;
    if (!g->gram_chol)
        return diag_error(d, NULL, 0, 0, "%d sample times do not determine %d B-spline coefficients (too few or too clustered)",
                          g->nsamples, n);
    const double *l = g->gram_chol;
    /* coeffs <- B^T Y, then the two banded triangular solves in place, all dims at once. */
    memset(coeffs, 0, (size_t)n * dims * sizeof *coeffs);
    for (int s = 0; s < g->nsamples; s++) {
        const double *v = g->values + (size_t)s * BSPLINE_ORDER, *y = samples + (size_t)s * dims;
        for (int a = 0; a < BSPLINE_ORDER; a++) {
            double *c = coeffs + (size_t)(g->first[s] + a) * dims;
            for (int k = 0; k < dims; k++) c[k] += v[a] * y[k];
        }
    }
    for (int i = 0; i < n; i++) {
        double *ci = coeffs + (size_t)i * dims;
        for (int j = i - band > 0 ? i - band : 0; j < i; j++) {
            const double *cj = coeffs + (size_t)j * dims;
            double lij = l[(size_t)i * n + j];
            for (int k = 0; k < dims; k++) ci[k] -= lij * cj[k];
        }
        double inv = 1.0 / l[(size_t)i * n + i];
        for (int k = 0; k < dims; k++) ci[k] *= inv;
    }
    for (int i = n - 1; i >= 0; i--) {
        double *ci = coeffs + (size_t)i * dims;
        for (int j = i + 1; j <= i + band && j < n; j++) {
            const double *cj = coeffs + (size_t)j * dims;
            double lji = l[(size_t)j * n + i];
            for (int k = 0; k < dims; k++) ci[k] -= lji * cj[k];
        }
        double inv = 1.0 / l[(size_t)i * n + i];
        for (int k = 0; k < dims; k++) ci[k] *= inv;
    }
    return 0;
}

void bspline_grid_eval(const bspline_grid *g, const double *coeffs, int dims, double *out)
{
    for (int s = 0; s < g->nsamples; s++) {
        const double *v = g->values + (size_t)s * BSPLINE_ORDER;
        const double *c = coeffs + (size_t)g->first[s] * dims;
        double *o = out + (size_t)s * dims;
        for (int k = 0; k < dims; k++)
            o[k] = v[0] * c[k] + v[1] * c[dims + k] + v[2] * c[2 * dims + k] + v[3] * c[3 * dims + k];
    }
}
