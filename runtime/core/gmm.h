/* gmm.h — Gaussian mixture densities for the runtime (no LAPACK: only precomputed factors).
 *
 * Component c has weight w_c, mean mu_c and covariance S_c = L_c L_c^T with L_c lower
 * triangular (positive diagonal, strict upper triangle zero, row-major d × d).
 * gmm_prepare() validates a filled model and precomputes the log normalisers
 *     log_coef_c = log w_c - d/2 log(2 pi) - sum_i log L_c[i][i],
 * so that log p(x) = logsumexp_c (log_coef_c - |r_c|^2 / 2) with the whitened
 * residual r_c = L_c^-1 (x - mu_c).  All queries are read-only on the model
 * (threads may share one) and use caller-owned scratch. */
#ifndef MC_GMM_H
#define MC_GMM_H

#include <stddef.h>

#include "runtime/core/diag.h"
#include "runtime/core/rng.h"

typedef struct {
    int k, d;
    double *weights;  /* [k] positive, summing to 1 */
    double *means;    /* [k * d] */
    double *chol;     /* [k * d * d] lower Cholesky factors */
    double *log_coef; /* [k] set by gmm_prepare */
} gmm;

/* Zeroed storage for k >= 1 components of dimension d >= 1. */
int gmm_alloc(gmm *g, int k, int d, diag_sink *dg);
void gmm_free(gmm *g);
/* Checks the filled parameters (finite, weights positive and summing to 1 within 1e-6,
 * factors lower triangular with positive diagonal) and computes log_coef. */
int gmm_prepare(gmm *g, diag_sink *dg);

/* Doubles of scratch the density queries need: k * (d + 1). */
size_t gmm_scratch_size(const gmm *g);
double gmm_log_density(const gmm *g, const double *x, double *scratch);
/* log p(x), and its gradient grad[d] = -sum_c gamma_c S_c^-1 (x - mu_c) with gamma_c the
 * posterior responsibility of component c. */
double gmm_log_density_grad(const gmm *g, const double *x, double *grad, double *scratch);
/* Whitened residual r[d] = L_c^-1 (x - mu_c): |r|^2 is the squared Mahalanobis distance and
 * log_coef_c - |r|^2 / 2 the component's joint log density (least-squares form for optimisers). */
void gmm_residual(const gmm *g, int c, const double *x, double *r);
/* Draws x[d] (and, if component is not NULL, the component it came from). */
void gmm_sample(const gmm *g, rng *r, double *x, int *component);
/* The same, restricted to the component's typical region: the whitened draw z
 * (x = mu + L z) is redrawn until |z|^2 <= d, the mean squared radius of a
 * d-dimensional Gaussian.  Tail samples extrapolate beyond what the training
 * clips show (feet slide, poses drift); this keeps sampled motions within it. */
void gmm_sample_typical(const gmm *g, rng *r, double *x, int *component);

#endif
