/* Cluster tree: Algorithm 1 on GMM samples gives a valid partition tree; beam search finds
 * the nearest leaf mean; loaded trees are validated; same seed, same bytes. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/cluster_tree.h"
#include "runtime/offline/cluster_tree_build.h"

enum { D = 3 };

static void mixture(gmm *g)
{
    static const double means[3][D] = {{0, 0, 0}, {6, 0, 0}, {0, 6, 3}};
    assert_int_equal(gmm_alloc(g, 3, D, NULL), 0);
    for (int c = 0; c < 3; c++) {
        g->weights[c] = 1.0 / 3;
        memcpy(g->means + c * D, means[c], sizeof means[c]);
        for (int i = 0; i < D; i++) g->chol[c * D * D + i * D + i] = 1.0 + 0.3 * c;
        g->chol[c * D * D + 1 * D + 0] = 0.4;
    }
    g->weights[2] = 1.0 - 2.0 / 3;
    assert_int_equal(gmm_prepare(g, NULL), 0);
}

typedef struct {
    double q[D];
    int calls;
} query;

static double dist_cost(const double *x, int dim, void *user)
{
    query *q = user;
    q->calls++;
    double s = 0;
    for (int j = 0; j < dim; j++) s += (x[j] - q->q[j]) * (x[j] - q->q[j]);
    return s;
}

static void build(cluster_tree *t, uint64_t seed)
{
    gmm g;
    mixture(&g);
    cluster_tree_options o;
    cluster_tree_default_options(&o);
    rng r;
    rng_seed(&r, seed);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(cluster_tree_build_from_gmm(t, &g, &o, &r, &d), 0);
    assert_int_equal(d.errors, 0);
    diag_sink_free(&d);
    gmm_free(&g);
}

static void test_structure(void **state)
{
    (void)state;
    cluster_tree t;
    build(&t, 3);
    assert_int_equal(t.nsamples, 1000);
    assert_int_equal(t.max_children, 4);
    assert_int_equal(cluster_tree_validate(&t, NULL), 0);
    int leaves = 0;
    for (int i = 0; i < t.nnodes; i++) {
        const cluster_node *nd = &t.nodes[i];
        assert_true(nd->nchildren == 0 || nd->nchildren == 4);
        if (nd->nchildren == 0) leaves++;
        else assert_true(nd->nsamples >= 8);
        for (int j = 0; j < D; j++) {
            double m = 0;
            for (int s = nd->first_sample; s < nd->first_sample + nd->nsamples; s++) m += t.samples[s * D + j];
            assert_true(fabs(m / nd->nsamples - t.means[i * D + j]) < 1e-9);
        }
    }
    print_message("%d nodes, %d leaves\n", t.nnodes, leaves);
    assert_true(leaves > 100);
    cluster_tree again;
    build(&again, 3);
    assert_int_equal(again.nnodes, t.nnodes);
    assert_memory_equal(again.nodes, t.nodes, sizeof(cluster_node) * t.nnodes);
    assert_memory_equal(again.means, t.means, sizeof(double) * t.nnodes * D);
    assert_memory_equal(again.samples, t.samples, sizeof(double) * t.nsamples * D);
    cluster_tree_free(&again);
    cluster_tree_free(&t);
}

static int nearest_leaf(const cluster_tree *t, const double *q)
{
    int best = -1;
    double bd = INFINITY;
    for (int i = 0; i < t->nnodes; i++) {
        if (t->nodes[i].nchildren) continue;
        double e = 0;
        for (int j = 0; j < D; j++) e += pow(t->means[i * D + j] - q[j], 2);
        if (e < bd) bd = e, best = i;
    }
    return best;
}

static void test_search_finds_nearest_mean(void **state)
{
    (void)state;
    cluster_tree t;
    build(&t, 4);
    rng r;
    rng_seed(&r, 99);
    int nleaves = 0;
    for (int i = 0; i < t.nnodes; i++) nleaves += t.nodes[i].nchildren == 0;
    /* A beam as wide as the leaf count is exhaustive: always the nearest leaf mean. */
    cluster_candidate *out = malloc(sizeof *out * nleaves), *scratch = malloc(sizeof *scratch * cluster_tree_search_scratch(&t, nleaves));
    for (int trial = 0; trial < 50; trial++) {
        query q = {{0}, 0};
        for (int j = 0; j < D; j++) q.q[j] = 3 + 4 * rng_normal(&r);
        int n = cluster_tree_search(&t, nleaves, dist_cost, &q, out, scratch);
        assert_true(n >= 1);
        assert_int_equal(out[0].node, nearest_leaf(&t, q.q));
        for (int i = 1; i < n; i++) assert_true(out[i].cost >= out[i - 1].cost);
        assert_true(q.calls <= t.nnodes);
    }
    /* Beam 4: a fraction of the evaluations; nearly always the nearest leaf, and the best
     * sample in the returned leaves is close to the true nearest sample. */
    cluster_candidate small[4], *small_scratch = malloc(sizeof *small_scratch * cluster_tree_search_scratch(&t, 4));
    int hits = 0, calls = 0;
    enum { TRIALS = 200 };
    for (int trial = 0; trial < TRIALS; trial++) {
        query q = {{0}, 0};
        for (int j = 0; j < D; j++) q.q[j] = 3 + 3 * rng_normal(&r);
        int n = cluster_tree_search(&t, 4, dist_cost, &q, small, small_scratch);
        calls += q.calls;
        hits += small[0].node == nearest_leaf(&t, q.q);
        double found;
        int s = cluster_tree_best_sample(&t, small, n, dist_cost, &q, &found);
        assert_true(s >= 0);
        double truth = INFINITY;
        for (int i = 0; i < t.nsamples; i++) {
            double e = 0;
            for (int j = 0; j < D; j++) e += pow(t.samples[i * D + j] - q.q[j], 2);
            if (e < truth) truth = e;
        }
        assert_true(sqrt(found) <= sqrt(truth) + 1.0);
    }
    print_message("beam 4: nearest leaf %d/%d, %.1f cost calls per search (%d nodes)\n", hits, TRIALS,
                  (double)calls / TRIALS, t.nnodes);
    assert_true(hits >= TRIALS * 8 / 10);
    assert_true(calls / TRIALS < t.nnodes / 3);
    free(out);
    free(scratch);
    free(small_scratch);
    cluster_tree_free(&t);
}

static void test_validate_rejects_corruption(void **state)
{
    (void)state;
    cluster_tree t;
    build(&t, 5);
    diag_sink d;
    diag_sink_init(&d);
    int internal = -1;
    for (int i = 1; i < t.nnodes && internal < 0; i++)
        if (t.nodes[i].nchildren) internal = i;
    assert_true(internal > 0);
    cluster_node saved = t.nodes[internal];
    t.nodes[internal].first_child = t.nnodes - 2; /* runs past the end */
    assert_int_equal(cluster_tree_validate(&t, &d), -1);
    t.nodes[internal].first_child = internal; /* points at itself */
    assert_int_equal(cluster_tree_validate(&t, &d), -1);
    t.nodes[internal] = saved;
    t.nodes[saved.first_child].nsamples += 1; /* children overlap */
    assert_int_equal(cluster_tree_validate(&t, &d), -1);
    t.nodes[saved.first_child].nsamples -= 1;
    double mean0 = t.means[internal * D];
    t.means[internal * D] = NAN;
    assert_int_equal(cluster_tree_validate(&t, &d), -1);
    t.means[internal * D] = mean0;
    assert_int_equal(cluster_tree_validate(&t, &d), 0);
    assert_int_equal(d.errors, 4);
    diag_sink_free(&d);
    cluster_tree_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_structure),
        cmocka_unit_test(test_search_finds_nearest_mean),
        cmocka_unit_test(test_validate_rejects_corruption),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
