/* k-means: separated blobs are recovered exactly; empty clusters are refilled; seeded. */
#include "tests/support/testutil.h"

#include <math.h>
#include <string.h>

#include "runtime/offline/kmeans.h"

enum { PER = 100, NB = 4, D = 3, N = PER * NB };
static const double CENTRES[NB][D] = {{0, 0, 0}, {8, 0, 0}, {0, 8, 0}, {0, 0, 8}};

static void blobs(double *x)
{
    rng r;
    rng_seed(&r, 31);
    for (int b = 0; b < NB; b++)
        for (int i = 0; i < PER; i++)
            for (int j = 0; j < D; j++) x[(b * PER + i) * D + j] = CENTRES[b][j] + 0.5 * rng_normal(&r);
}

static void test_separated_blobs(void **state)
{
    (void)state;
    static double x[N * D];
    blobs(x);
    double centers[NB * D];
    int assign[N];
    kmeans_report rep;
    rng r;
    rng_seed(&r, 5);
    assert_int_equal(kmeans_fit(x, N, D, NB, KMEANS_DEFAULT_ITERATIONS, &r, centers, assign, &rep, NULL), 0);
    assert_true(rep.converged);
    /* Every blob maps to one cluster, and the clusters are distinct. */
    int label[NB];
    for (int b = 0; b < NB; b++) {
        label[b] = assign[b * PER];
        for (int i = 0; i < PER; i++) assert_int_equal(assign[b * PER + i], label[b]);
        for (int p = 0; p < b; p++) assert_int_not_equal(label[p], label[b]);
        for (int j = 0; j < D; j++) assert_true(fabs(centers[label[b] * D + j] - CENTRES[b][j]) < 0.2);
    }
    /* Inertia ~ n d sigma^2. */
    assert_true(fabs(rep.inertia / (N * D * 0.25) - 1) < 0.15);
}

static void test_same_seed_same_bytes(void **state)
{
    (void)state;
    static double x[N * D];
    blobs(x);
    double c1[5 * D], c2[5 * D];
    int a1[N], a2[N];
    rng r1, r2;
    rng_seed(&r1, 123);
    rng_seed(&r2, 123);
    /* k = 5 on 4 blobs: the split depends on seeding, which must repeat. */
    assert_int_equal(kmeans_fit(x, N, D, 5, 50, &r1, c1, a1, NULL, NULL), 0);
    assert_int_equal(kmeans_fit(x, N, D, 5, 50, &r2, c2, a2, NULL, NULL), 0);
    assert_memory_equal(c1, c2, sizeof c1);
    assert_memory_equal(a1, a2, sizeof a1);
}

static void test_empty_clusters_refilled(void **state)
{
    (void)state;
    /* Seven identical points and one other: seeding and Lloyd would leave clusters empty. */
    double x[8 * 2] = {0};
    x[14] = 1;
    x[15] = 1;
    double centers[4 * 2];
    int assign[8], count[4] = {0};
    rng r;
    rng_seed(&r, 1);
    assert_int_equal(kmeans_fit(x, 8, 2, 4, 10, &r, centers, assign, NULL, NULL), 0);
    for (int i = 0; i < 8; i++) count[assign[i]]++;
    for (int c = 0; c < 4; c++) assert_true(count[c] >= 1);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(kmeans_fit(x, 8, 2, 9, 10, &r, centers, assign, NULL, &d), -1);
    assert_int_equal(d.errors, 1);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_separated_blobs),
        cmocka_unit_test(test_same_seed_same_bytes),
        cmocka_unit_test(test_empty_clusters_refilled),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
