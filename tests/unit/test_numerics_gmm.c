/* Runtime GMM: density against the textbook formula, gradient against finite differences,
 * sample statistics against the parameters, validation of loaded factors. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/gmm.h"

enum { K = 3, D = 3 };
static const double TWO_PI = 6.283185307179586477;

static const double WEIGHTS[K] = {0.5, 0.3, 0.2};
static const double MEANS[K][D] = {{0, 0, 0}, {4, -1, 2}, {-3, 3, 1}};
static const double FACTORS[K][D * D] = {
    {1.0, 0, 0, 0.5, 0.8, 0, -0.3, 0.2, 0.6},
    {0.4, 0, 0, 0.0, 1.5, 0, 0.1, -0.7, 0.9},
    {2.0, 0, 0, 1.2, 0.5, 0, 0.0, 0.3, 0.3},
};

static void make_model(gmm *g)
{
    assert_int_equal(gmm_alloc(g, K, D, NULL), 0);
    memcpy(g->weights, WEIGHTS, sizeof WEIGHTS);
    memcpy(g->means, MEANS, sizeof MEANS);
    memcpy(g->chol, FACTORS, sizeof FACTORS);
    assert_int_equal(gmm_prepare(g, NULL), 0);
}

static void covariance(int c, double s[D][D])
{
    const double *l = FACTORS[c];
    for (int i = 0; i < D; i++)
        for (int j = 0; j < D; j++) {
            s[i][j] = 0;
            for (int m = 0; m < D; m++) s[i][j] += l[i * D + m] * l[j * D + m];
        }
}

/* (x-mu)^T S^-1 (x-mu) and det S through the adjugate: independent of the module's solves. */
static double mahalanobis2(int c, const double *x, double *det)
{
    double s[D][D], adj[D][D];
    covariance(c, s);
    for (int i = 0; i < D; i++)
        for (int j = 0; j < D; j++) {
            int r0 = (j + 1) % D, r1 = (j + 2) % D, c0 = (i + 1) % D, c1 = (i + 2) % D;
            adj[i][j] = s[r0][c0] * s[r1][c1] - s[r0][c1] * s[r1][c0];
        }
    *det = s[0][0] * adj[0][0] + s[0][1] * adj[1][0] + s[0][2] * adj[2][0];
    double v[D], q = 0;
    for (int i = 0; i < D; i++) v[i] = x[i] - MEANS[c][i];
    for (int i = 0; i < D; i++)
        for (int j = 0; j < D; j++) q += v[i] * adj[i][j] * v[j] / *det;
    return q;
}

static double direct_density(const double *x)
{
    double p = 0;
    for (int c = 0; c < K; c++) {
        double det, q = mahalanobis2(c, x, &det);
        p += WEIGHTS[c] * exp(-0.5 * q) / sqrt(pow(TWO_PI, D) * det);
    }
    return p;
}

static void test_density_matches_formula(void **state)
{
    (void)state;
    gmm g;
    make_model(&g);
    double *scratch = malloc(gmm_scratch_size(&g) * sizeof *scratch);
    rng r;
    rng_seed(&r, 1);
    for (int t = 0; t < 200; t++) {
        double x[D];
        for (int i = 0; i < D; i++) x[i] = 3.0 * rng_normal(&r);
        double expect = log(direct_density(x)), got = gmm_log_density(&g, x, scratch);
        if (fabs(got - expect) > 1e-10 * (1 + fabs(expect))) fail_msg("log p = %.15g, direct %.15g", got, expect);
        for (int c = 0; c < K; c++) {
            double res[D], det, m2 = 0;
            gmm_residual(&g, c, x, res);
            for (int i = 0; i < D; i++) m2 += res[i] * res[i];
            assert_true(fabs(m2 - mahalanobis2(c, x, &det)) < 1e-9 * (1 + m2));
        }
    }
    /* Far in the tail the direct sum underflows; log-sum-exp stays exact. */
    double far[D] = {400, 0, 0};
    double lp = gmm_log_density(&g, far, scratch);
    assert_true(isfinite(lp) && lp < -1e4);
    double best = -INFINITY;
    for (int c = 0; c < K; c++) {
        double det, q = mahalanobis2(c, far, &det);
        double term = log(WEIGHTS[c]) - 0.5 * q - 0.5 * log(pow(TWO_PI, D) * det);
        if (term > best) best = term;
    }
    assert_true(fabs(lp - best) < 1e-6 * fabs(best));
    free(scratch);
    gmm_free(&g);
}

static void test_gradient_matches_finite_differences(void **state)
{
    (void)state;
    gmm g;
    make_model(&g);
    double *scratch = malloc(gmm_scratch_size(&g) * sizeof *scratch);
    rng r;
    rng_seed(&r, 2);
    for (int t = 0; t < 100; t++) {
        double x[D], grad[D];
        for (int i = 0; i < D; i++) x[i] = 3.0 * rng_normal(&r);
        double lp = gmm_log_density_grad(&g, x, grad, scratch);
        assert_true(fabs(lp - gmm_log_density(&g, x, scratch)) < 1e-12 * (1 + fabs(lp)));
        for (int i = 0; i < D; i++) {
            const double h = 1e-5;
            double xp[D], xm[D];
            memcpy(xp, x, sizeof x);
            memcpy(xm, x, sizeof x);
            xp[i] += h;
            xm[i] -= h;
            double fd = (gmm_log_density(&g, xp, scratch) - gmm_log_density(&g, xm, scratch)) / (2 * h);
            if (fabs(fd - grad[i]) > 1e-6 * (1 + fabs(fd))) fail_msg("d/dx%d: %.10g vs fd %.10g", i, grad[i], fd);
        }
    }
    free(scratch);
    gmm_free(&g);
}

static void test_sampling_statistics(void **state)
{
    (void)state;
    gmm g;
    make_model(&g);
    enum { NS = 60000 };
    double sum[K][D] = {{0}}, sq[K][D][D] = {{{0}}};
    int count[K] = {0};
    rng r;
    rng_seed(&r, 77);
    for (int t = 0; t < NS; t++) {
        double x[D];
        int c;
        gmm_sample(&g, &r, x, &c);
        count[c]++;
        for (int i = 0; i < D; i++) {
            sum[c][i] += x[i];
            for (int j = 0; j < D; j++) sq[c][i][j] += (x[i] - MEANS[c][i]) * (x[j] - MEANS[c][j]);
        }
    }
    for (int c = 0; c < K; c++) {
        double expect = WEIGHTS[c] * NS, sd = sqrt(NS * WEIGHTS[c] * (1 - WEIGHTS[c]));
        assert_true(fabs(count[c] - expect) < 4 * sd);
        double s[D][D];
        covariance(c, s);
        for (int i = 0; i < D; i++) {
            double mean = sum[c][i] / count[c];
            assert_true(fabs(mean - MEANS[c][i]) < 4 * sqrt(s[i][i] / count[c]));
            for (int j = 0; j < D; j++) {
                double cov = sq[c][i][j] / count[c];
                double tol = 4 * sqrt((s[i][i] * s[j][j] + s[i][j] * s[i][j]) / count[c]);
                if (fabs(cov - s[i][j]) > tol) fail_msg("component %d cov(%d,%d) %g vs %g", c, i, j, cov, s[i][j]);
            }
        }
    }
    /* Same seed, same bytes. */
    double a[D], b[D];
    rng r1, r2;
    rng_seed(&r1, 9);
    rng_seed(&r2, 9);
    for (int t = 0; t < 100; t++) {
        gmm_sample(&g, &r1, a, NULL);
        gmm_sample(&g, &r2, b, NULL);
        assert_memory_equal(a, b, sizeof a);
    }
    gmm_free(&g);
}

/* Typical-region sampling: every draw's whitened radius is within sqrt(d) of its
 * component, the components keep their weights, and the draws are symmetric
 * about the mean (its mean stays the component mean). */
static void test_sampling_typical_region(void **state)
{
    (void)state;
    gmm g;
    make_model(&g);
    rng r;
    rng_seed(&r, 5);
    enum { NS = 20000 };
    int count[K] = {0};
    double sum[K][D] = {{0}}, max_r2 = 0;
    for (int t = 0; t < NS; t++) {
        double x[D], z[D];
        int c;
        gmm_sample_typical(&g, &r, x, &c);
        count[c]++;
        gmm_residual(&g, c, x, z);
        double r2 = 0;
        for (int i = 0; i < D; i++) {
            r2 += z[i] * z[i];
            sum[c][i] += x[i];
        }
        if (r2 > max_r2) max_r2 = r2;
    }
    assert_true(max_r2 <= D * (1 + 1e-9));
    assert_true(max_r2 > 0.9 * D); /* the region is filled, not shrunk */
    for (int c = 0; c < K; c++) {
        double expect = WEIGHTS[c] * NS, sd = sqrt(NS * WEIGHTS[c] * (1 - WEIGHTS[c]));
        assert_true(fabs(count[c] - expect) < 4 * sd);
        double s[D][D];
        covariance(c, s);
        for (int i = 0; i < D; i++)
            assert_true(fabs(sum[c][i] / count[c] - MEANS[c][i]) < 4 * sqrt(s[i][i] / count[c]));
    }
    gmm_free(&g);
}

static void test_prepare_rejects_bad_parameters(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    gmm g;
    make_model(&g);
    char msg[256];
    g.weights[1] = 0.4; /* sum 1.1 */
    assert_int_equal(gmm_prepare(&g, &d), -1);
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "sum"));
    g.weights[1] = 0.3;
    g.chol[2 * D * D + 1] = 0.1; /* upper triangle */
    assert_int_equal(gmm_prepare(&g, &d), -1);
    g.chol[2 * D * D + 1] = 0;
    g.chol[1 * D * D + 4] = -1.5; /* negative diagonal */
    assert_int_equal(gmm_prepare(&g, &d), -1);
    g.chol[1 * D * D + 4] = 1.5;
    g.means[3] = NAN;
    assert_int_equal(gmm_prepare(&g, &d), -1);
    g.means[3] = 4;
    assert_int_equal(gmm_prepare(&g, &d), 0);
    assert_int_equal(d.errors, 4);
    gmm_free(&g);
    assert_int_equal(gmm_alloc(&g, 0, 3, &d), -1);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_density_matches_formula),
        cmocka_unit_test(test_gradient_matches_finite_differences),
        cmocka_unit_test(test_sampling_statistics),
        cmocka_unit_test(test_sampling_typical_region),
        cmocka_unit_test(test_prepare_rejects_bad_parameters),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
