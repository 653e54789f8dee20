#include "runtime/offline/cluster_tree_build.h"

#include <stdlib.h>
#include <string.h>

#include "runtime/offline/kmeans.h"

void cluster_tree_default_options(cluster_tree_options *o)
{
    o->branching = 4;
    o->min_node_size = 8;
    o->max_depth = 10;
    o->nsamples = 1000;
    o->kmeans_iter = 50;
}

typedef struct {
    const double *x; /* input samples */
    int d;
    const cluster_tree_options *o;
    rng *r;
    cluster_tree *t;
    int *perm;        /* [n] input row of every tree sample row */
    int *assign;      /* [n] k-means labels of the node being split */
    int *regrouped;   /* [n] the node's perm entries grouped by label */
    double *gathered; /* [n * d] the node's samples, contiguous for k-means */
    double *centers;  /* [branching * d] */
    diag_sink *dg;
} builder;

static void node_mean(builder *b, int node)
{
    const cluster_node *nd = &b->t->nodes[node];
    double *m = b->t->means + (size_t)node * b->d;
    for (int j = 0; j < b->d; j++) m[j] = 0;
    for (int s = nd->first_sample; s < nd->first_sample + nd->nsamples; s++)
        for (int j = 0; j < b->d; j++) m[j] += b->x[(size_t)b->perm[s] * b->d + j];
    for (int j = 0; j < b->d; j++) m[j] /= nd->nsamples;
}

static int divide(builder *b, int node, int depth)
{
    node_mean(b, node);
    cluster_tree *t = b->t;
    const int k = b->o->branching, d = b->d;
    const int first = t->nodes[node].first_sample, n = t->nodes[node].nsamples;
    if (n < b->o->min_node_size || n < k || depth >= b->o->max_depth) return 0;
    for (int s = 0; s < n; s++)
        memcpy(b->gathered + (size_t)s * d, b->x + (size_t)b->perm[first + s] * d, (size_t)d * sizeof(double));
    if (kmeans_fit(b->gathered, n, d, k, b->o->kmeans_iter, b->r, b->centers, b->assign, NULL, b->dg)) return -1;
    /* Stable regrouping of the node's rows by cluster (counting sort). */
    int count[64] = {0}, start[64], at = 0;
    for (int s = 0; s < n; s++) count[b->assign[s]]++;
    for (int c = 0; c < k; c++) {
        start[c] = at;
        at += count[c];
    }
    for (int s = 0; s < n; s++) b->regrouped[start[b->assign[s]]++] = b->perm[first + s];
    memcpy(b->perm + first, b->regrouped, (size_t)n * sizeof *b->regrouped);
    /* Children are appended as one contiguous block, then divided in turn. */
    int child0 = t->nnodes;
    t->nodes[node].first_child = child0;
    t->nodes[node].nchildren = k;
    if (k > t->max_children) t->max_children = k;
    at = first;
    for (int c = 0; c < k; c++) {
        cluster_node *ch = &t->nodes[child0 + c];
        memset(ch, 0, sizeof *ch);
        ch->first_sample = at;
        ch->nsamples = count[c];
        at += count[c];
    }
    t->nnodes += k;
    for (int c = 0; c < k; c++)
        if (divide(b, child0 + c, depth + 1)) return -1;
    return 0;
}

int cluster_tree_build(cluster_tree *t, const double *samples, int n, int d, const cluster_tree_options *o, rng *r,
                       diag_sink *dg)
{
    memset(t, 0, sizeof *t);
    if (o->branching < 2 || o->branching > 64)
        return diag_error(dg, NULL, 0, 0, "cluster tree branching %d is outside 2..64", o->branching);
    /* Every split makes >= 2 non-empty children, so there are at most 2n - 1 nodes. */
    if (cluster_tree_alloc(t, 2 * n - 1 > 0 ? 2 * n - 1 : 1, n, d, dg)) return -1;
    builder b = {samples, d, o, r, t, NULL, NULL, NULL, NULL, NULL, dg};
    b.perm = malloc((size_t)n * sizeof *b.perm);
    b.assign = malloc((size_t)n * sizeof *b.assign);
    b.regrouped = malloc((size_t)n * sizeof *b.regrouped);
    b.gathered = malloc((size_t)n * d * sizeof *b.gathered);
    b.centers = malloc((size_t)o->branching * d * sizeof *b.centers);
    int rc = -1;
    if (!b.perm || !b.assign || !b.regrouped || !b.gathered || !b.centers) {
        diag_error(dg, NULL, 0, 0, "out of memory building a cluster tree over %d samples", n);
    } else {
        for (int i = 0; i < n; i++) b.perm[i] = i;
        t->nnodes = 1;
        t->nodes[0].nsamples = n;
        rc = divide(&b, 0, 0);
    }
    if (rc == 0) {
        for (int s = 0; s < n; s++)
            memcpy(t->samples + (size_t)s * d, samples + (size_t)b.perm[s] * d, (size_t)d * sizeof(double));
        cluster_node *nodes = realloc(t->nodes, (size_t)t->nnodes * sizeof *nodes);
        double *means = realloc(t->means, (size_t)t->nnodes * d * sizeof *means);
        if (nodes) t->nodes = nodes;
        if (means) t->means = means;
    } else {
        cluster_tree_free(t);
    }
    free(b.perm);
    free(b.assign);
    free(b.regrouped);
    free(b.gathered);
    free(b.centers);
    return rc;
}

int cluster_tree_build_from_gmm(cluster_tree *t, const gmm *g, const cluster_tree_options *o, rng *r, diag_sink *dg)
{
    memset(t, 0, sizeof *t);
    if (o->nsamples < 1) return diag_error(dg, NULL, 0, 0, "cluster tree needs at least one sample, got %d", o->nsamples);
    double *x = malloc((size_t)o->nsamples * g->d * sizeof *x);
    if (!x) return diag_error(dg, NULL, 0, 0, "out of memory drawing %d mixture samples", o->nsamples);
    for (int i = 0; i < o->nsamples; i++) gmm_sample(g, r, x + (size_t)i * g->d, NULL);
    int rc = cluster_tree_build(t, x, o->nsamples, g->d, o, r, dg);
    free(x);
    return rc;
}
