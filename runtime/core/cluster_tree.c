#include "runtime/core/cluster_tree.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int cluster_tree_alloc(cluster_tree *t, int nnodes, int nsamples, int dim, diag_sink *dg)
{
    memset(t, 0, sizeof *t);
    if (nnodes < 1 || nsamples < 1 || dim < 1)
        return diag_error(dg, NULL, 0, 0, "cluster tree of %d nodes, %d samples of dimension %d", nnodes, nsamples,
                          dim);
    t->nodes = calloc((size_t)nnodes, sizeof *t->nodes);
    t->means = calloc((size_t)nnodes * dim, sizeof *t->means);
    t->samples = calloc((size_t)nsamples * dim, sizeof *t->samples);
    if (!t->nodes || !t->means || !t->samples) {
        cluster_tree_free(t);
        return diag_error(dg, NULL, 0, 0, "out of memory for a cluster tree of %d nodes", nnodes);
    }
    t->nnodes = nnodes;
    t->nsamples = nsamples;
    t->dim = dim;
    return 0;
}

void cluster_tree_free(cluster_tree *t)
{
    free(t->nodes);
    free(t->means);
    free(t->samples);
    memset(t, 0, sizeof *t);
}

int cluster_tree_validate(cluster_tree *t, diag_sink *dg)
{
    const cluster_node *nodes = t->nodes;
    if (nodes[0].first_sample != 0 || nodes[0].nsamples != t->nsamples)
        return diag_error(dg, NULL, 0, 0, "cluster tree root does not hold all %d samples", t->nsamples);
    int max_children = 0;
    for (int i = 0; i < t->nnodes; i++) {
        const cluster_node *nd = &nodes[i];
        if (nd->nsamples < 1 || nd->first_sample < 0 || nd->first_sample > t->nsamples - nd->nsamples)
            return diag_error(dg, NULL, 0, 0, "cluster tree node %d: sample range [%d, +%d) outside %d samples", i,
                              nd->first_sample, nd->nsamples, t->nsamples);
        if (nd->nchildren < 0 || (nd->nchildren > 0 && (nd->first_child <= i || nd->first_child > t->nnodes - nd->nchildren)))
            return diag_error(dg, NULL, 0, 0, "cluster tree node %d: child range [%d, +%d) invalid", i,
                              nd->first_child, nd->nchildren);
        /* Children tile the parent's rows in order. */
        int next = nd->first_sample;
        for (int c = 0; c < nd->nchildren; c++) {
            const cluster_node *ch = &nodes[nd->first_child + c];
            if (ch->first_sample != next)
                return diag_error(dg, NULL, 0, 0, "cluster tree node %d: children do not partition its samples", i);
            next += ch->nsamples;
        }
        if (nd->nchildren > 0 && next != nd->first_sample + nd->nsamples)
            return diag_error(dg, NULL, 0, 0, "cluster tree node %d: children do not partition its samples", i);
        if (nd->nchildren > max_children) max_children = nd->nchildren;
        for (int j = 0; j < t->dim; j++)
            if (!isfinite(t->means[(size_t)i * t->dim + j]))
                return diag_error(dg, NULL, 0, 0, "cluster tree node %d has a non-finite mean", i);
    }
    for (size_t i = 0; i < (size_t)t->nsamples * t->dim; i++)
        if (!isfinite(t->samples[i]))
            return diag_error(dg, NULL, 0, 0, "cluster tree sample %zu is not finite", i / (size_t)t->dim);
    /* Child ranges lie above their parents, so the structure is acyclic; each node must have one parent. */
    char *has_parent = calloc((size_t)t->nnodes, 1);
    if (!has_parent) return diag_error(dg, NULL, 0, 0, "out of memory validating a cluster tree");
    int rc = 0;
    for (int i = 0; i < t->nnodes && rc == 0; i++)
        for (int c = 0; c < nodes[i].nchildren && rc == 0; c++) {
            int ch = nodes[i].first_child + c;
            if (has_parent[ch]) rc = diag_error(dg, NULL, 0, 0, "cluster tree node %d has two parents", ch);
            has_parent[ch] = 1;
        }
    for (int i = 1; i < t->nnodes && rc == 0; i++)
        if (!has_parent[i]) rc = diag_error(dg, NULL, 0, 0, "cluster tree node %d is unreachable", i);
    free(has_parent);
    if (rc == 0) t->max_children = max_children;
    return rc;
}

size_t cluster_tree_search_scratch(const cluster_tree *t, int beam)
{
    size_t b = beam > 1 ? (size_t)beam : 1, w = t->max_children > 1 ? (size_t)t->max_children : 1;
    return b * w;
}

static int cheaper(const cluster_candidate *a, const cluster_candidate *b)
{
    return a->cost < b->cost || (a->cost == b->cost && a->node < b->node);
}

/* Sorts cand[0..n) by cost (insertion sort: n is a few dozen). */
static void sort_candidates(cluster_candidate *cand, int n)
{
    for (int i = 1; i < n; i++) {
        cluster_candidate c = cand[i];
        int j = i;
        for (; j > 0 && cheaper(&c, &cand[j - 1]); j--) cand[j] = cand[j - 1];
        cand[j] = c;
    }
}

int cluster_tree_search(const cluster_tree *t, int beam, cluster_cost_fn cost, void *user, cluster_candidate *out,
                        cluster_candidate *scratch)
{
    if (beam < 1) beam = 1;
    int nkept = 1;
    out[0].node = 0;
    out[0].cost = cost(t->means, t->dim, user);
    for (;;) {
        int nnext = 0, expanded = 0;
        for (int i = 0; i < nkept; i++) {
            const cluster_node *nd = &t->nodes[out[i].node];
            if (nd->nchildren == 0) {
                scratch[nnext++] = out[i];
                continue;
            }
            expanded = 1;
            for (int c = 0; c < nd->nchildren; c++) {
                int ch = nd->first_child + c;
                scratch[nnext].node = ch;
                scratch[nnext].cost = cost(t->means + (size_t)ch * t->dim, t->dim, user);
                nnext++;
            }
        }
        if (!expanded) break;
        sort_candidates(scratch, nnext);
        nkept = nnext < beam ? nnext : beam;
        memcpy(out, scratch, (size_t)nkept * sizeof *out);
    }
    return nkept;
}

int cluster_tree_best_sample(const cluster_tree *t, const cluster_candidate *nodes, int n, cluster_cost_fn cost,
                             void *user, double *best_cost)
{
    int best = -1;
    double bc = INFINITY;
    for (int i = 0; i < n; i++) {
        const cluster_node *nd = &t->nodes[nodes[i].node];
        for (int s = nd->first_sample; s < nd->first_sample + nd->nsamples; s++) {
            double c = cost(t->samples + (size_t)s * t->dim, t->dim, user);
            if (best < 0 || c < bc) {
                bc = c;
                best = s;
            }
        }
    }
    if (best_cost) *best_cost = bc;
    return best;
}
