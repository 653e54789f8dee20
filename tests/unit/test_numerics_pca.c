/* PCA: recovers a planted low-rank subspace and its variance; fixed signs; same bytes twice. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/rng.h"
#include "runtime/offline/pca.h"

enum { N = 300, D = 10, R = 3 };

/* Orthonormal rows q[R][D] by Gram-Schmidt on normals. */
static void random_orthonormal(rng *r, double *q)
{
    for (int k = 0; k < R; k++) {
        double *v = q + k * D;
        for (int j = 0; j < D; j++) v[j] = rng_normal(r);
        for (int p = 0; p < k; p++) {
            double dot = 0;
            for (int j = 0; j < D; j++) dot += v[j] * q[p * D + j];
            for (int j = 0; j < D; j++) v[j] -= dot * q[p * D + j];
        }
        double norm = 0;
        for (int j = 0; j < D; j++) norm += v[j] * v[j];
        for (int j = 0; j < D; j++) v[j] /= sqrt(norm);
    }
}

/* x = offset + sum_k sd_k z_k q_k + noise */
static void planted_data(double *x, double *q, double noise)
{
    rng r;
    rng_seed(&r, 2024);
    random_orthonormal(&r, q);
    const double sd[R] = {5.0, 3.0, 2.0};
    for (int i = 0; i < N; i++)
        for (int j = 0; j < D; j++) x[i * D + j] = 1.0 + j;
    for (int i = 0; i < N; i++)
        for (int k = 0; k < R; k++) {
            double z = sd[k] * rng_normal(&r);
            for (int j = 0; j < D; j++) x[i * D + j] += z * q[k * D + j];
        }
    for (int i = 0; i < N * D; i++) x[i] += noise * rng_normal(&r);
}

static void test_recovers_subspace(void **state)
{
    (void)state;
    static double x[N * D], q[R * D];
    planted_data(x, q, 0.01);
    diag_sink d;
    diag_sink_init(&d);
    pca_model p;
    assert_int_equal(pca_fit(&p, x, N, D, PCA_DEFAULT_FRACTION, &d), 0);
    /* Variances ~25, 9, 4: two components explain ~89 %, so 95 % needs exactly three. */
    assert_int_equal(p.ncomp, R);
    assert_int_equal(p.rank, D);
    assert_true(p.explained >= 0.95 && p.explained > 0.9999);
    double trace = 0;
    for (int j = 0; j < D; j++) {
        double var = 0;
        for (int i = 0; i < N; i++) var += (x[i * D + j] - p.mean[j]) * (x[i * D + j] - p.mean[j]);
        trace += var / (N - 1);
        assert_true(fabs(p.mean[j] - (1.0 + j)) < 1.0);
    }
    assert_true(fabs(trace - p.total_variance) < 1e-9 * trace);
    assert_true(fabs(p.variance[0] / 25.0 - 1) < 0.2 && fabs(p.variance[2] / 4.0 - 1) < 0.2);
    /* Same subspace: the projectors agree. */
    for (int a = 0; a < D; a++)
        for (int b = 0; b < D; b++) {
            double pq = 0, pp = 0;
            for (int k = 0; k < R; k++) {
                pq += q[k * D + a] * q[k * D + b];
                pp += p.components[k * D + a] * p.components[k * D + b];
            }
            if (fabs(pq - pp) > 1e-3) fail_msg("projector entry (%d,%d): %g vs %g", a, b, pp, pq);
        }
    /* Round trip of the training data is within the noise. */
    double z[R], back[D], err = 0;
    for (int i = 0; i < N; i++) {
        pca_project(&p, x + i * D, z);
        pca_back_project(&p, z, back);
        for (int j = 0; j < D; j++) err += (back[j] - x[i * D + j]) * (back[j] - x[i * D + j]);
    }
    err = sqrt(err / (N * D));
    assert_true(err < 0.02 && err > 0.002);
    pca_free(&p);
    diag_sink_free(&d);
}

static void test_full_fraction_is_exact(void **state)
{
    (void)state;
    /* Fewer samples than dimensions: rank n. */
    const int n = 5, dim = 12;
    double x[5 * 12], z[5], back[12];
    rng r;
    rng_seed(&r, 8);
    for (int i = 0; i < n * dim; i++) x[i] = rng_normal(&r);
    pca_model p;
    assert_int_equal(pca_fit(&p, x, n, dim, 1.0, NULL), 0);
    assert_int_equal(p.rank, n);
    assert_true(p.ncomp >= n - 1); /* centring removes one direction */
    for (int i = 0; i < n; i++) {
        pca_project(&p, x + i * dim, z);
        pca_back_project(&p, z, back);
        for (int j = 0; j < dim; j++) assert_true(fabs(back[j] - x[i * dim + j]) < 1e-10);
    }
    pca_free(&p);
}

static void test_signs_and_determinism(void **state)
{
    (void)state;
    static double x[N * D], neg[N * D], q[R * D];
    planted_data(x, q, 0.05);
    for (int i = 0; i < N * D; i++) neg[i] = -x[i];
    pca_model a, b, c;
    assert_int_equal(pca_fit(&a, x, N, D, 0.99, NULL), 0);
    assert_int_equal(pca_fit(&b, x, N, D, 0.99, NULL), 0);
    assert_int_equal(pca_fit(&c, neg, N, D, 0.99, NULL), 0);
    assert_int_equal(a.ncomp, b.ncomp);
    assert_memory_equal(a.components, b.components, sizeof(double) * a.ncomp * D);
    assert_memory_equal(a.mean, b.mean, sizeof(double) * D);
    assert_memory_equal(a.variance, b.variance, sizeof(double) * a.rank);
    /* Negated data span the same axes: the sign rule picks the same vectors. */
    assert_int_equal(a.ncomp, c.ncomp);
    for (int k = 0; k < a.ncomp; k++) {
        int big = 0;
        for (int j = 0; j < D; j++) {
            assert_true(fabs(a.components[k * D + j] - c.components[k * D + j]) < 1e-9);
            if (fabs(a.components[k * D + j]) > fabs(a.components[k * D + big])) big = j;
        }
        assert_true(a.components[k * D + big] > 0);
    }
    pca_free(&a);
    pca_free(&b);
    pca_free(&c);
}

/* Truncating a full fit to the planted rank gives the 95 % fit's components and variance share. */
static void test_truncate_matches_fraction_fit(void **state)
{
    (void)state;
    static double x[N * D], q[R * D];
    planted_data(x, q, 0.01);
    pca_model full, part;
    assert_int_equal(pca_fit(&full, x, N, D, 1.0, NULL), 0);
    assert_int_equal(pca_fit(&part, x, N, D, PCA_DEFAULT_FRACTION, NULL), 0);
    assert_true(full.ncomp > R);
    pca_truncate(&full, 0); /* out of range: unchanged */
    assert_true(full.ncomp > R);
    pca_truncate(&full, R);
    assert_int_equal(full.ncomp, R);
    assert_true(fabs(full.explained - part.explained) < 1e-12);
    assert_memory_equal(full.components, part.components, (size_t)R * D * sizeof(double));
    double z[D];
    for (int k = 0; k < D; k++) z[k] = 99;
    pca_project(&full, x, z); /* writes the ncomp kept coordinates only */
    assert_true(z[R - 1] != 99 && z[R] == 99);
    pca_free(&full);
    pca_free(&part);
}

static void test_rejects_bad_input(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    double x[4] = {1, 2, 3, 4};
    pca_model p;
    assert_int_equal(pca_fit(&p, x, 2, 2, 0.0, &d), -1);
    assert_int_equal(pca_fit(&p, x, 0, 2, 0.9, &d), -1);
    assert_int_equal(d.errors, 2);
    assert_null(p.mean);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_subspace),
        cmocka_unit_test(test_full_fraction_is_exact),
        cmocka_unit_test(test_signs_and_determinism),
        cmocka_unit_test(test_truncate_matches_fraction_fit),
        cmocka_unit_test(test_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
