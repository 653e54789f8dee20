/* kmeans.h — k-means clustering: k-means++ seeding, then Lloyd iterations.
 *
 * Deterministic for a given rng state.  A cluster that loses all its points is
 * re-seeded with the point farthest from its centre (taken from a cluster that
 * keeps at least one point), so every cluster ends non-empty when n >= k.
 * Ties go to the lower cluster index. */
#ifndef MC_KMEANS_H
#define MC_KMEANS_H

#include "runtime/core/diag.h"
#include "runtime/core/rng.h"

#define KMEANS_DEFAULT_ITERATIONS 100

typedef struct {
    int iterations; /* Lloyd iterations run */
    int converged;  /* assignments stopped changing within max_iter */
    double inertia; /* sum of squared distances to the assigned centres */
} kmeans_report;

/* Clusters data (n × d row-major) into 1 <= k <= n clusters with at most max_iter (>= 1)
 * Lloyd updates: centers is k × d, assign[n]
 * receives each point's cluster.  report may be NULL. */
int kmeans_fit(const double *data, int n, int d, int k, int max_iter, rng *r, double *centers, int *assign,
               kmeans_report *report, diag_sink *dg);

#endif
