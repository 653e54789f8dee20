/* cluster_tree_build.h — building the runtime cluster tree (cluster_tree.h) offline:
 * seed Algorithm 1, DIVIDE(data, k) = Node(mean(data), [DIVIDE(c, k) for c in k-means(data, k)]),
 * on samples drawn from the primitive's GMM.
 *
 * A node becomes a leaf when it holds fewer than min_node_size samples (or fewer than
 * branching) or sits at max_depth (root = depth 0). */
#ifndef MC_CLUSTER_TREE_BUILD_H
#define MC_CLUSTER_TREE_BUILD_H

#include "runtime/core/cluster_tree.h"
#include "runtime/core/gmm.h"
#include "runtime/core/rng.h"

typedef struct {
    int branching;     /* k of every k-means split (default 4, as the seed) */
    int min_node_size; /* default 8 */
    int max_depth;     /* default 10 */
    int nsamples;      /* samples drawn by cluster_tree_build_from_gmm (default 1000, as the seed) */
    int kmeans_iter;   /* Lloyd iterations per split (default 50) */
} cluster_tree_options;

void cluster_tree_default_options(cluster_tree_options *o);

/* Tree over samples (n × d row-major, n >= 1); t is allocated here (cluster_tree_free). */
int cluster_tree_build(cluster_tree *t, const double *samples, int n, int d, const cluster_tree_options *o, rng *r,
                       diag_sink *dg);
/* Tree over o->nsamples draws from g (the draws use r first, then the k-means seeding). */
int cluster_tree_build_from_gmm(cluster_tree *t, const gmm *g, const cluster_tree_options *o, rng *r, diag_sink *dg);

#endif
