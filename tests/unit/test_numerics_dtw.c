/* Banded DTW: recovers a planted smooth warp; identity and weights; Z-transform round trip. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/offline/dtw.h"

enum { DIMS = 3 };
static const double TWO_PI = 6.283185307179586477;

/* A curve with no repeated poses: u in [0, 1]. */
static void curve(double u, double *out)
{
    out[0] = sin(TWO_PI * 1.3 * u);
    out[1] = cos(TWO_PI * 0.7 * u) * (1 + u);
    out[2] = 2.0 * u;
}

/* Sample time s -> reference time v(s), smooth and strictly increasing (v' >= 1 - 2 pi a). */
static double v_of(double s, double a) { return s + a * sin(TWO_PI * s); }

/* The reference time u's sample time: v^-1(u) by bisection. */
static double v_inverse(double u, double a)
{
    double lo = 0, hi = 1;
    for (int it = 0; it < 80; it++) {
        double mid = 0.5 * (lo + hi);
        if (v_of(mid, a) < u) lo = mid;
        else hi = mid;
    }
    return 0.5 * (lo + hi);
}

static void check_planted_warp(int nref, int nsample, double a)
{
    double *ref = malloc(sizeof(double) * nref * DIMS), *smp = malloc(sizeof(double) * nsample * DIMS);
    for (int i = 0; i < nref; i++) curve((double)i / (nref - 1), ref + i * DIMS);
    /* y(t) = x(v(t)): the sample replays the reference on a warped clock. */
    for (int j = 0; j < nsample; j++) curve(v_of((double)j / (nsample - 1), a), smp + j * DIMS);
    dtw_result res;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(dtw_align(ref, nref, smp, nsample, DIMS, NULL, &res, &d), 0);
    assert_int_equal(res.ref[0], 0);
    assert_int_equal(res.sample[0], 0);
    assert_int_equal(res.ref[res.length - 1], nref - 1);
    assert_int_equal(res.sample[res.length - 1], nsample - 1);
    for (int p = 1; p < res.length; p++) {
        int di = res.ref[p] - res.ref[p - 1], dj = res.sample[p] - res.sample[p - 1];
        assert_true((di == 0 || di == 1) && (dj == 0 || dj == 1) && di + dj > 0);
    }
    double *w = malloc(sizeof(double) * nref), worst = 0;
    dtw_warp_function(&res, nref, w);
    for (int i = 0; i < nref; i++) {
        double truth = v_inverse((double)i / (nref - 1), a) * (nsample - 1);
        if (fabs(w[i] - truth) > worst) worst = fabs(w[i] - truth);
        if (i > 0) assert_true(w[i] >= w[i - 1]);
    }
    print_message("%d vs %d frames, a=%.2f: band %d, max warp error %.3f frames\n", nref, nsample, a, res.band, worst);
    assert_true(worst <= 1.0);
    free(w);
    free(ref);
    free(smp);
    dtw_result_free(&res);
    diag_sink_free(&d);
}

static void test_recovers_planted_warp(void **state)
{
    (void)state;
    check_planted_warp(120, 150, 0.08);
    check_planted_warp(150, 100, 0.10);
    check_planted_warp(90, 90, 0.12);
}

/* A band narrower than the planted deviation cannot follow it: the band matters. */
static void test_narrow_band_limits_the_path(void **state)
{
    (void)state;
    enum { NR = 100, NS = 100 };
    double ref[NR * DIMS], smp[NS * DIMS];
    for (int i = 0; i < NR; i++) curve((double)i / (NR - 1), ref + i * DIMS);
    for (int j = 0; j < NS; j++) curve(v_of((double)j / (NS - 1), 0.12), smp + j * DIMS);
    dtw_options o = {2, NULL};
    dtw_result narrow, wide;
    assert_int_equal(dtw_align(ref, NR, smp, NS, DIMS, &o, &narrow, NULL), 0);
    assert_int_equal(narrow.band, 2);
    for (int p = 0; p < narrow.length; p++) assert_true(abs(narrow.sample[p] - narrow.ref[p]) <= 2);
    assert_int_equal(dtw_align(ref, NR, smp, NS, DIMS, NULL, &wide, NULL), 0);
    assert_true(wide.cost < narrow.cost);
    dtw_result_free(&narrow);
    dtw_result_free(&wide);
}

static void test_identity_and_weights(void **state)
{
    (void)state;
    enum { N = 40 };
    double x[N * DIMS], y[N * DIMS];
    for (int i = 0; i < N; i++) curve((double)i / (N - 1), x + i * DIMS);
    dtw_result res;
    assert_int_equal(dtw_align(x, N, x, N, DIMS, NULL, &res, NULL), 0);
    assert_true(res.cost == 0);
    assert_int_equal(res.length, N);
    for (int p = 0; p < N; p++) assert_true(res.ref[p] == p && res.sample[p] == p);
    dtw_result_free(&res);
    /* Garbage in a zero-weight dimension does not move the path. */
    memcpy(y, x, sizeof x);
    for (int i = 0; i < N; i++) y[i * DIMS + 1] = (i * 37 % 11) - 5.0;
    const double weights[DIMS] = {1, 0, 1};
    dtw_options o = {0, weights};
    assert_int_equal(dtw_align(x, N, y, N, DIMS, &o, &res, NULL), 0);
    assert_true(res.cost == 0 && res.length == N);
    dtw_result_free(&res);
    /* One reference frame matches every sample frame. */
    assert_int_equal(dtw_align(x, 1, x, N, DIMS, NULL, &res, NULL), 0);
    assert_int_equal(res.length, N);
    double w;
    dtw_warp_function(&res, 1, &w);
    assert_true(fabs(w - (N - 1) / 2.0) < 1e-12);
    dtw_result_free(&res);
    diag_sink d;
    diag_sink_init(&d);
    const double bad[DIMS] = {1, -1, 1};
    o.weights = bad;
    assert_int_equal(dtw_align(x, N, y, N, DIMS, &o, &res, &d), -1);
    assert_int_equal(d.errors, 1);
    diag_sink_free(&d);
}

static void test_z_transform_round_trip(void **state)
{
    (void)state;
    /* A DTW-like warp with flat steps: every increment raised to at least half
     * the mean after the rate floor, ends kept, the rest only shortened, then
     * the round trip. */
    enum { N = 50 };
    double w[N], z[N], back[N];
    for (int i = 0; i < N; i++) w[i] = floor(i * 1.3 / 2.0) * 2.0;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(dtw_z_transform(w, N, z, &d), -1);
    char msg[256];
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "does not increase at frame"));
    double w0 = w[0], wn = w[N - 1], orig[N];
    memcpy(orig, w, sizeof w);
    dtw_warp_floor_rate(w, N, 0.5);
    double mean = (wn - w0) / (N - 1);
    assert_true(w[0] == w0 && fabs(w[N - 1] - wn) < 1e-12);
    for (int i = 1; i < N; i++) {
        double inc = w[i] - w[i - 1], was = orig[i] - orig[i - 1];
        assert_true(inc >= 0.5 * mean * (1 - 1e-12));
        if (was > 0.5 * mean) assert_true(inc <= was + 1e-12 && inc >= 0.5 * mean); /* shortened, not below the floor */
    }
    /* a warp already above the floor is left as it is */
    double lin[N], kept[N];
    for (int i = 0; i < N; i++) lin[i] = kept[i] = 3.0 * i + sin(i);
    dtw_warp_floor_rate(lin, N, 0.5);
    for (int i = 0; i < N; i++) assert_true(lin[i] == kept[i]);
    assert_int_equal(dtw_z_transform(w, N, z, &d), 0);
    dtw_z_inverse(z, N, back);
    for (int i = 0; i < N; i++) assert_true(fabs(back[i] - w[i]) < 1e-11);
    /* Any z decodes to an increasing warp (what FPCA of z relies on). */
    for (int i = 0; i < N; i++) z[i] = 3.0 * sin(i * 0.9);
    dtw_z_inverse(z, N, back);
    for (int i = 1; i < N; i++) assert_true(back[i] > back[i - 1]);
    assert_int_equal(d.errors, 1);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_planted_warp),
        cmocka_unit_test(test_narrow_band_limits_the_path),
        cmocka_unit_test(test_identity_and_weights),
        cmocka_unit_test(test_z_transform_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
