/* pca.h — principal component analysis of row samples, through the SVD of the
 * centred data (linalg.h).
 *
 * Keeps the fewest leading components whose variance reaches a given fraction of
 * the total.  Signs are fixed (the largest-magnitude entry of every component is
 * positive, the first one on ties), so the same data give the same bytes. */
#ifndef MC_PCA_H
#define MC_PCA_H

#include "runtime/core/diag.h"

#define PCA_DEFAULT_FRACTION 0.95

typedef struct {
    int dim;               /* input dimension d */
    int ncomp;             /* kept components, 1 <= ncomp <= rank */
    int rank;              /* min(n, d): components the SVD produced */
    double *mean;          /* [dim] */
    double *components;    /* [ncomp * dim] orthonormal rows, by decreasing variance */
    double *variance;      /* [rank] sample variance (divisor n - 1) along every component */
    double total_variance; /* sum of variance[] = trace of the sample covariance */
    double explained;      /* fraction of total_variance kept (1 when the total is 0) */
} pca_model;

/* Fits data (n × d row-major, n >= 1) keeping a fraction min_fraction in (0, 1] of the variance. */
int pca_fit(pca_model *p, const double *data, int n, int d, double min_fraction, diag_sink *dg);
void pca_free(pca_model *p);
/* Keeps only the first ncomp components (no-op unless 1 <= ncomp < p->ncomp). */
void pca_truncate(pca_model *p, int ncomp);

/* z[ncomp] = components (x - mean). */
void pca_project(const pca_model *p, const double *x, double *z);
/* x[dim] = mean + components^T z. */
void pca_back_project(const pca_model *p, const double *z, double *x);

#endif
