/* cluster_tree.h — the space-partitioning tree of a motion primitive's latent space
 * (seed section 2.1.4), as the runtime searches it.
 *
 * A flat array of nodes: node 0 is the root, every node's children are the
 * contiguous nodes [first_child, first_child + nchildren) with indices above its
 * own, and its samples are the contiguous rows [first_sample, first_sample +
 * nsamples) of the sample matrix (children partition their parent's rows).  Each
 * node stores the mean of its samples.  Built offline by cluster_tree_build.h;
 * loaded trees are checked with cluster_tree_validate before use. */
#ifndef MC_CLUSTER_TREE_H
#define MC_CLUSTER_TREE_H

#include <stddef.h>

#include "runtime/core/diag.h"

typedef struct {
    int first_child, nchildren; /* nchildren == 0: a leaf */
    int first_sample, nsamples;
} cluster_node;

typedef struct {
    int dim, nnodes, nsamples;
    int max_children;    /* widest node (set by validate and by the builder) */
    cluster_node *nodes; /* [nnodes] */
    double *means;       /* [nnodes * dim] */
    double *samples;     /* [nsamples * dim] */
} cluster_tree;

/* Zeroed storage (nnodes >= 1, nsamples >= 1, dim >= 1). */
int cluster_tree_alloc(cluster_tree *t, int nnodes, int nsamples, int dim, diag_sink *dg);
void cluster_tree_free(cluster_tree *t);
/* Checks the structure described above and that every value is finite; sets max_children. */
int cluster_tree_validate(cluster_tree *t, diag_sink *dg);

/* Cost of a latent point (lower is better), e.g. the constraint error of its decoded motion. */
typedef double (*cluster_cost_fn)(const double *x, int dim, void *user);

typedef struct {
    int node;
    double cost; /* cost of the node's mean */
} cluster_candidate;

/* Entries of scratch cluster_tree_search needs for a beam width. */
size_t cluster_tree_search_scratch(const cluster_tree *t, int beam);
/* Beam search from the root: every level evaluates the children of the kept nodes at their
 * means and keeps the beam (>= 1) cheapest nodes, leaves staying in the running, until
 * only leaves remain.  Writes them cheapest first (ties: lower node) to out[beam] and returns
 * how many.  Each node's cost is evaluated at most once. */
int cluster_tree_search(const cluster_tree *t, int beam, cluster_cost_fn cost, void *user, cluster_candidate *out,
                        cluster_candidate *scratch);
/* The cheapest sample row among the samples of the given nodes (first on ties); its cost
 * goes to *best_cost (may be NULL).  -1 when the nodes hold no samples. */
int cluster_tree_best_sample(const cluster_tree *t, const cluster_candidate *nodes, int n, cluster_cost_fn cost,
                             void *user, double *best_cost);

#endif
