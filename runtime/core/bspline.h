/* bspline.h — cubic B-spline bases on uniform knots (the one module that uses GSL).
 *
 * A basis of n >= 4 cubic B-splines over [t0, t1] has n - 3 equal knot intervals
 * with clamped ends, so the spline interpolates its first and last coefficient.
 * Multivariate data are row-major: samples are nsamples × dims (one row per frame),
 * coefficients are ncoeffs × dims (one row per basis function).
 *
 * Two layers:
 *   bspline       the basis itself (owns a GSL workspace; not thread-safe);
 *   bspline_grid  the basis sampled at fixed times, stored sparsely (4 values per
 *                 time).  Read-only once built: fitting and decoding many frames
 *                 go through it, and threads may share one grid. */
#ifndef MC_BSPLINE_H
#define MC_BSPLINE_H

#include "runtime/core/diag.h"

#define BSPLINE_ORDER 4 /* cubic: at most 4 basis functions are nonzero at any time */

typedef struct bspline bspline;

/* ncoeffs >= 4 basis functions over [t0, t1] (t0 < t1).  NULL with a diagnostic on error. */
bspline *bspline_create(int ncoeffs, double t0, double t1, diag_sink *d);
void bspline_destroy(bspline *b);
int bspline_ncoeffs(const bspline *b);
double bspline_t0(const bspline *b);
double bspline_t1(const bspline *b);

/* Values of all ncoeffs basis functions at t (clamped into [t0, t1]). */
void bspline_basis(bspline *b, double t, double *values);
/* One point of a dims-valued spline: out[dims] = sum_i B_i(t) coeffs[i]. */
void bspline_eval(bspline *b, const double *coeffs, int dims, double t, double *out);

typedef struct {
    int ncoeffs, nsamples;
    int *first;        /* [nsamples] index of the first nonzero basis function */
    double *values;    /* [nsamples * BSPLINE_ORDER] basis values first[s] .. first[s]+3 */
    double *gram_chol; /* [ncoeffs * ncoeffs] lower Cholesky factor of B^T B (row-major),
                          NULL when the times cannot determine every coefficient */
} bspline_grid;

/* Samples the basis at times[0..nsamples) (any order, clamped into the domain). */
int bspline_grid_init(bspline_grid *g, bspline *b, const double *times, int nsamples, diag_sink *d);
/* nsamples >= 2 equally spaced times from t0 to t1 inclusive (frame i of a clip). */
int bspline_grid_init_uniform(bspline_grid *g, bspline *b, int nsamples, diag_sink *d);
void bspline_grid_free(bspline_grid *g);

/* The dense basis matrix B, nsamples × ncoeffs row-major: B[s][i] = B_i(times[s]). */
void bspline_grid_dense(const bspline_grid *g, double *basis);
/* Least-squares coefficients (ncoeffs × dims) of samples (nsamples × dims):
 * minimises |B C - Y|^2 through the normal equations B^T B C = B^T Y.
 * Fails when fewer well-spread times than coefficients make B^T B singular. */
int bspline_grid_fit(const bspline_grid *g, const double *samples, int dims, double *coeffs, diag_sink *d);
/* Decodes coefficients (ncoeffs × dims) at every grid time: out is nsamples × dims. */
void bspline_grid_eval(const bspline_grid *g, const double *coeffs, int dims, double *out);

#endif
