/* LAPACKE/OpenBLAS wrappers: factorisations reconstruct their input; row-major conventions. */
#include "tests/support/testutil.h"

#include <math.h>
#include <string.h>

#include "runtime/core/rng.h"
#include "runtime/offline/linalg.h"

static void random_matrix(rng *r, int m, int n, double *a)
{
    for (int i = 0; i < m * n; i++) a[i] = rng_normal(r);
}

static void check_svd(int m, int n)
{
    rng r;
    rng_seed(&r, (uint64_t)(m * 100 + n));
    int k = m < n ? m : n;
    double a[64], work[64], s[8], u[64], vt[64];
    random_matrix(&r, m, n, a);
    memcpy(work, a, sizeof(double) * m * n);
    assert_int_equal(linalg_svd_thin(m, n, work, s, u, vt, NULL), 0);
    for (int i = 1; i < k; i++) assert_true(s[i - 1] >= s[i]);
    for (int i = 0; i < m; i++)
        for (int j = 0; j < n; j++) {
            double acc = 0;
            for (int c = 0; c < k; c++) acc += u[i * k + c] * s[c] * vt[c * n + j];
            assert_true(fabs(acc - a[i * n + j]) < 1e-12);
        }
    for (int p = 0; p < k; p++)
        for (int q = 0; q < k; q++) {
            double uu = 0, vv = 0;
            for (int i = 0; i < m; i++) uu += u[i * k + p] * u[i * k + q];
            for (int j = 0; j < n; j++) vv += vt[p * n + j] * vt[q * n + j];
            assert_true(fabs(uu - (p == q)) < 1e-12 && fabs(vv - (p == q)) < 1e-12);
        }
    /* Without U: same singular values and V. */
    double s2[8], vt2[64];
    memcpy(work, a, sizeof(double) * m * n);
    assert_int_equal(linalg_svd_thin(m, n, work, s2, NULL, vt2, NULL), 0);
    assert_memory_equal(s, s2, sizeof(double) * k);
}

static void test_svd(void **state)
{
    (void)state;
    check_svd(7, 4);
    check_svd(4, 7);
    check_svd(5, 5);
}

static void test_sym_eigen(void **state)
{
    (void)state;
    const int n = 6;
    rng r;
    rng_seed(&r, 5);
    double b[36], a[36], work[36], w[6], z[36];
    random_matrix(&r, n, n, b);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) a[i * n + j] = b[i * n + j] + b[j * n + i];
    memcpy(work, a, sizeof a);
    assert_int_equal(linalg_sym_eigen(n, work, w, z, NULL), 0);
    for (int i = 1; i < n; i++) assert_true(w[i - 1] <= w[i]);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double acc = 0;
            for (int c = 0; c < n; c++) acc += z[i * n + c] * w[c] * z[j * n + c];
            assert_true(fabs(acc - a[i * n + j]) < 1e-12);
        }
}

static void test_cholesky(void **state)
{
    (void)state;
    const int n = 5;
    rng r;
    rng_seed(&r, 11);
    double b[25], a[25], l[25], jitter;
    random_matrix(&r, n, n, b);
    linalg_gram(n, n, b, a); /* B^T B: SPD */
    for (int i = 0; i < n; i++) a[i * n + i] += 0.1;
    assert_int_equal(linalg_cholesky(n, a, l, &jitter, NULL), 0);
    assert_true(jitter == 0);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            if (j > i) assert_true(l[i * n + j] == 0);
            double acc = 0;
            for (int c = 0; c < n; c++) acc += l[i * n + c] * l[j * n + c];
            assert_true(fabs(acc - a[i * n + j]) < 1e-12);
        }
    /* Triangular solves against the factor. */
    double x[5] = {1, -2, 3, 0.5, 4}, y[5];
    memcpy(y, x, sizeof x);
    linalg_solve_lower(n, l, 0, y);
    for (int i = 0; i < n; i++) {
        double acc = 0;
        for (int c = 0; c <= i; c++) acc += l[i * n + c] * y[c];
        assert_true(fabs(acc - x[i]) < 1e-12);
    }
    memcpy(y, x, sizeof x);
    linalg_solve_lower(n, l, 1, y);
    for (int i = 0; i < n; i++) {
        double acc = 0;
        for (int c = i; c < n; c++) acc += l[c * n + i] * y[c];
        assert_true(fabs(acc - x[i]) < 1e-12);
    }
    double rows[15], solved[15];
    random_matrix(&r, 3, n, rows);
    memcpy(solved, rows, sizeof rows);
    linalg_solve_lower_rows(3, n, l, solved);
    for (int k = 0; k < 3; k++) {
        memcpy(y, rows + k * n, sizeof y);
        linalg_solve_lower(n, l, 0, y);
        for (int i = 0; i < n; i++) assert_true(fabs(y[i] - solved[k * n + i]) < 1e-12);
    }
}

static void test_cholesky_jitter_and_failure(void **state)
{
    (void)state;
    /* Rank one: positive semidefinite, needs jitter. */
    double v[3] = {1, 2, 3}, a[9], l[9], jitter;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) a[i * 3 + j] = v[i] * v[j];
    assert_int_equal(linalg_cholesky(3, a, l, &jitter, NULL), 0);
    assert_true(jitter > 0 && jitter < 1e-3);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double acc = 0;
            for (int c = 0; c < 3; c++) acc += l[i * 3 + c] * l[j * 3 + c];
            assert_true(fabs(acc - a[i * 3 + j] - (i == j ? jitter : 0)) < 1e-9);
        }
    diag_sink d;
    diag_sink_init(&d);
    double indefinite[4] = {1, 0, 0, -1};
    assert_int_equal(linalg_cholesky(2, indefinite, l, &jitter, &d), -1);
    double bad[4] = {1, 0, NAN, 1};
    assert_int_equal(linalg_cholesky(2, bad, l, &jitter, &d), -1);
    char msg[256];
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "not positive definite"));
    assert_int_equal(d.errors, 2);
    diag_sink_free(&d);
}

static void test_gram(void **state)
{
    (void)state;
    rng r;
    rng_seed(&r, 3);
    double x[28], c[16];
    random_matrix(&r, 7, 4, x);
    linalg_gram(7, 4, x, c);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double acc = 0;
            for (int k = 0; k < 7; k++) acc += x[k * 4 + i] * x[k * 4 + j];
            assert_true(fabs(acc - c[i * 4 + j]) < 1e-12);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_svd),
        cmocka_unit_test(test_sym_eigen),
        cmocka_unit_test(test_cholesky),
        cmocka_unit_test(test_cholesky_jitter_and_failure),
        cmocka_unit_test(test_gram),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
