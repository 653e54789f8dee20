/* Cubic B-spline basis: polynomial reproduction, sparse grid vs dense basis, error curve. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bspline.h"

static double cubic(int k, double t)
{
    static const double c[3][4] = {{1.5, -2.0, 0.7, 3.1}, {-0.2, 4.0, -6.5, 2.25}, {10.0, 0.0, 0.0, -1.0}};
    return c[k][0] + t * (c[k][1] + t * (c[k][2] + t * c[k][3]));
}

/* Any cubic lies in the span of every cubic spline basis, so the least-squares fit is exact. */
static void test_reproduces_cubics(void **state)
{
    (void)state;
    const int dims = 3, nframes = 61;
    const double domains[2][2] = {{0.0, 1.0}, {-0.5, 2.5}};
    for (int dom = 0; dom < 2; dom++) {
        double t0 = domains[dom][0], t1 = domains[dom][1];
        for (int n = 4; n <= 40; n++) {
            diag_sink d;
            diag_sink_init(&d);
            bspline *b = bspline_create(n, t0, t1, &d);
            assert_non_null(b);
            bspline_grid g;
            assert_int_equal(bspline_grid_init_uniform(&g, b, nframes, &d), 0);
            double *y = malloc(sizeof(double) * nframes * dims), *fit = malloc(sizeof(double) * nframes * dims);
            double *coeffs = malloc(sizeof(double) * n * dims);
            for (int s = 0; s < nframes; s++)
                for (int k = 0; k < dims; k++) y[s * dims + k] = cubic(k, t0 + (t1 - t0) * s / (nframes - 1));
            assert_int_equal(bspline_grid_fit(&g, y, dims, coeffs, &d), 0);
            bspline_grid_eval(&g, coeffs, dims, fit);
            for (int i = 0; i < nframes * dims; i++)
                if (fabs(fit[i] - y[i]) > 1e-9) fail_msg("n=%d sample %d: %.17g vs %.17g", n, i, fit[i], y[i]);
            /* Between the grid times as well, through the general evaluator. */
            for (int s = 0; s <= 97; s++) {
                double t = t0 + (t1 - t0) * s / 97.0, out[3];
                bspline_eval(b, coeffs, dims, t, out);
                for (int k = 0; k < dims; k++) assert_true(fabs(out[k] - cubic(k, t)) < 1e-9);
            }
            free(y);
            free(fit);
            free(coeffs);
            bspline_grid_free(&g);
            bspline_destroy(b);
            assert_int_equal(d.errors, 0);
            diag_sink_free(&d);
        }
    }
}

/* The sparse grid equals GSL's full basis; the basis is a partition of unity; clamped ends. */
static void test_grid_matches_dense_basis(void **state)
{
    (void)state;
    const int n = 9, ns = 7;
    const double times[7] = {0.0, 0.13, 1.0 / 6.0, 0.5, 0.71, 0.999, 1.0}; /* 1/6 is a knot */
    bspline *b = bspline_create(n, 0.0, 1.0, NULL);
    assert_non_null(b);
    bspline_grid g;
    assert_int_equal(bspline_grid_init(&g, b, times, ns, NULL), 0);
    double dense[7 * 9], full[9];
    bspline_grid_dense(&g, dense);
    for (int s = 0; s < ns; s++) {
        bspline_basis(b, times[s], full);
        double sum = 0;
        for (int i = 0; i < n; i++) {
            assert_true(fabs(dense[s * n + i] - full[i]) < 1e-15);
            sum += full[i];
        }
        assert_true(fabs(sum - 1.0) < 1e-14);
    }
    assert_true(fabs(dense[0] - 1.0) < 1e-15);
    assert_true(fabs(dense[(ns - 1) * n + n - 1] - 1.0) < 1e-15);
    bspline_grid_free(&g);
    bspline_destroy(b);
}

static double rms_error(int n, int nframes)
{
    bspline *b = bspline_create(n, 0.0, 1.0, NULL);
    bspline_grid g;
    assert_int_equal(bspline_grid_init_uniform(&g, b, nframes, NULL), 0);
    double *y = malloc(sizeof(double) * nframes), *fit = malloc(sizeof(double) * nframes);
    double *coeffs = malloc(sizeof(double) * n);
    for (int s = 0; s < nframes; s++) {
        double t = (double)s / (nframes - 1);
        y[s] = sin(9.0 * t) + exp(-20.0 * (t - 0.4) * (t - 0.4));
    }
    assert_int_equal(bspline_grid_fit(&g, y, 1, coeffs, NULL), 0);
    bspline_grid_eval(&g, coeffs, 1, fit);
    double e = 0;
    for (int s = 0; s < nframes; s++) e += (fit[s] - y[s]) * (fit[s] - y[s]);
    free(y);
    free(fit);
    free(coeffs);
    bspline_grid_free(&g);
    bspline_destroy(b);
    return sqrt(e / nframes);
}

/* Bases with 1, 2, 4, 8, 16, 32 knot intervals are nested, so the error must shrink. */
static void test_error_decreases_with_n(void **state)
{
    (void)state;
    const int ns[6] = {4, 5, 7, 11, 19, 35};
    double prev = INFINITY;
    for (int i = 0; i < 6; i++) {
        double e = rms_error(ns[i], 120);
        if (!(e < prev)) fail_msg("n=%d: error %g not below %g", ns[i], e, prev);
        prev = e;
    }
    assert_true(prev < 1e-4);
    /* Non-nested neighbours still improve overall. */
    assert_true(rms_error(24, 120) < rms_error(12, 120));
}

static void test_rejects_bad_input(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    char msg[256];
    assert_null(bspline_create(3, 0.0, 1.0, &d));
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "at least 4"));
    assert_null(bspline_create(6, 1.0, 1.0, &d));
    assert_int_equal(d.errors, 2);

    /* 5 times cannot determine 8 coefficients; evaluation still works. */
    bspline *b = bspline_create(8, 0.0, 1.0, &d);
    bspline_grid g;
    assert_int_equal(bspline_grid_init_uniform(&g, b, 5, &d), 0);
    assert_null(g.gram_chol);
    double y[5] = {0}, coeffs[8];
    assert_int_equal(bspline_grid_fit(&g, y, 1, coeffs, &d), -1);
    assert_int_equal(d.errors, 3);
    bspline_grid_free(&g);
    /* Enough times, but all in one knot interval. */
    const double clustered[10] = {0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1};
    assert_int_equal(bspline_grid_init(&g, b, clustered, 10, &d), 0);
    assert_int_equal(bspline_grid_fit(&g, clustered, 1, coeffs, &d), -1);
    bspline_grid_free(&g);
    bspline_destroy(b);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reproduces_cubics),
        cmocka_unit_test(test_grid_matches_dense_basis),
        cmocka_unit_test(test_error_decreases_with_n),
        cmocka_unit_test(test_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
