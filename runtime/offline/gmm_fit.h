/* gmm_fit.h — fitting Gaussian mixtures with full covariances by EM, and choosing
 * the number of components by AIC (the seed's choice, default) or BIC; both are
 * reported.  AIC is known to overfit mixtures: on 40 draws of well-separated planted
 * 3-component mixtures (2-D n=600, 5-D n=900) it chose K=3 in 33 and 28, BIC in 40 and 40.
 *
 * One fit: the best (lowest inertia) of several k-means++ / Lloyd runs initialises
 * EM with a log-sum-exp E-step.
 * Covariances are regularised, S_c + eps_c I with eps_c = reg * trace(S_c) / d
 * (falling back to the data's trace when a component has no spread), and factored
 * with linalg_cholesky.  A component with too little support for a full covariance
 * (effective count <= d, always the case when n <= d) gets a diagonal one.  A
 * component whose effective count falls below 2 is re-seeded at the worst-explained
 * sample, at most max_reseeds times per fit, and dropped after that.  EM stops when
 * the mean log-likelihood per sample improves by less than tol.
 *
 * Free parameters: k d (means) + per component d(d+1)/2 (full) or d (diagonal) + k - 1;
 * AIC = 2 p - 2 logL, BIC = p ln n - 2 logL.  Lower is better.  Everything is
 * deterministic for a given seed; fit K uses its own stream (seed, K). */
#ifndef MC_GMM_FIT_H
#define MC_GMM_FIT_H

#include <stdint.h>

#include "runtime/core/diag.h"
#include "runtime/core/gmm.h"

typedef enum { GMM_SELECT_AIC, GMM_SELECT_BIC } gmm_criterion;

typedef struct {
    gmm_criterion criterion; /* what gmm_fit_select minimises (default AIC, as the seed) */
    int kmax;        /* gmm_fit_select tries K = 1 .. min(kmax, n) (default 8) */
    int max_iter;    /* EM iterations per fit (default 300) */
    double tol;      /* convergence on the mean log-likelihood per sample (default 1e-5) */
    double reg;      /* relative covariance ridge (default 1e-6) */
    int kmeans_iter; /* Lloyd iterations of the initialisation (default 20) */
    int kmeans_runs; /* k-means++ runs; the lowest inertia initialises EM (default 5) */
    int max_reseeds; /* re-seeds of degenerate components per fit before dropping (default 3) */
    uint64_t seed;
} gmm_fit_options;

typedef struct {
    int k_requested, k; /* components asked for, and kept */
    int iterations, converged;
    int reseeds, dropped;
    int diagonal;       /* components with a diagonal covariance */
    int nparams;
    double loglik, mean_loglik, aic, bic;
} gmm_fit_report;

void gmm_fit_default_options(gmm_fit_options *o);

/* Fits k components to data (n × d row-major, n >= 2, k <= n); out is allocated here
 * (gmm_free it) and prepared.  report may be NULL. */
int gmm_fit_em(const double *data, int n, int d, int k, const gmm_fit_options *o, gmm *out, gmm_fit_report *report,
               diag_sink *dg);

/* Fits K = 1 .. min(kmax, n) and keeps the lowest criterion (lowest K on ties) in best.
 * reports (kmax entries) receives every fit, *nreports how many were made, *chosen the index
 * of the kept one; reports, nreports and chosen may be NULL. */
int gmm_fit_select(const double *data, int n, int d, const gmm_fit_options *o, gmm *best, gmm_fit_report *reports,
                   int *nreports, int *chosen, diag_sink *dg);

#endif
