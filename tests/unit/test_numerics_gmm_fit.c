/* EM + AIC: recovers a planted 3-component mixture in 2-D and 5-D; the reported likelihood
 * is the model's; degenerate and n < d inputs; same seed, same bytes. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/offline/gmm_fit.h"

enum { TRUE_K = 3, MAXD = 5 };
static const double TRUE_W[TRUE_K] = {0.5, 0.3, 0.2};

/* Well separated means along different axes; covariances with correlations. */
static void planted(int d, gmm *g)
{
    assert_int_equal(gmm_alloc(g, TRUE_K, d, NULL), 0);
    for (int c = 0; c < TRUE_K; c++) {
        g->weights[c] = TRUE_W[c];
        for (int j = 0; j < d; j++) g->means[c * d + j] = c == 0 ? 0 : (j == c - 1 ? 12.0 : 1.0 * c);
        double *l = g->chol + c * d * d;
        for (int i = 0; i < d; i++) {
            l[i * d + i] = 0.6 + 0.3 * ((i + c) % 3);
            for (int j = 0; j < i; j++) l[i * d + j] = 0.25 * ((i * 7 + j * 3 + c) % 5 - 2);
        }
    }
    assert_int_equal(gmm_prepare(g, NULL), 0);
}

static double *draw_samples(const gmm *g, int n, uint64_t seed)
{
    double *x = malloc(sizeof(double) * n * g->d);
    rng r;
    rng_seed(&r, seed);
    for (int i = 0; i < n; i++) gmm_sample(g, &r, x + i * g->d, NULL);
    return x;
}

/* Selects K for one draw of the planted mixture; checks the choice, the recovered means and
 * weights, and that the reported likelihood is the returned model's. */
static void check_recovery(int d, int n, uint64_t draw, gmm_criterion criterion)
{
    gmm truth, fit;
    planted(d, &truth);
    double *x = draw_samples(&truth, n, draw);
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    o.kmax = 6;
    o.criterion = criterion;
    gmm_fit_report reports[6];
    int nrep = 0, chosen = -1;
    diag_sink dg;
    diag_sink_init(&dg);
    assert_int_equal(gmm_fit_select(x, n, d, &o, &fit, reports, &nrep, &chosen, &dg), 0);
    assert_int_equal(nrep, 6);
    for (int i = 0; i < nrep; i++) {
        print_message("d=%d draw %d K=%d: k=%d iter=%d conv=%d logL=%.2f AIC=%.2f BIC=%.2f\n", d, (int)draw,
                      reports[i].k_requested, reports[i].k, reports[i].iterations, reports[i].converged,
                      reports[i].loglik, reports[i].aic, reports[i].bic);
        assert_true(reports[i].converged);
    }
    assert_int_equal(chosen, TRUE_K - 1);
    assert_int_equal(fit.k, TRUE_K);
    for (int i = 0; i < nrep; i++)
        if (i != chosen) assert_true(criterion == GMM_SELECT_AIC ? reports[i].aic > reports[chosen].aic
                                                                 : reports[i].bic > reports[chosen].bic);
    assert_int_equal(reports[chosen].nparams, TRUE_K * d + TRUE_K * d * (d + 1) / 2 + TRUE_K - 1);
    assert_int_equal(reports[chosen].diagonal, 0);
    /* Means and weights, matching each planted component to the nearest fitted one. */
    for (int c = 0; c < TRUE_K; c++) {
        int best = -1;
        double bd = INFINITY;
        for (int f = 0; f < fit.k; f++) {
            double e = 0;
            for (int j = 0; j < d; j++) e += pow(fit.means[f * d + j] - truth.means[c * d + j], 2);
            if (e < bd) bd = e, best = f;
        }
        if (sqrt(bd) > 0.3) fail_msg("component %d mean off by %g", c, sqrt(bd));
        assert_true(fabs(fit.weights[best] - TRUE_W[c]) < 0.05);
    }
    double *scratch = malloc(sizeof(double) * gmm_scratch_size(&fit)), ll = 0;
    for (int i = 0; i < n; i++) ll += gmm_log_density(&fit, x + i * d, scratch);
    assert_true(fabs(ll - reports[chosen].loglik) < 1e-8 * fabs(ll));
    assert_true(fabs(reports[chosen].mean_loglik - ll / n) < 1e-8 * fabs(ll / n));
    free(scratch);
    free(x);
    gmm_free(&truth);
    gmm_free(&fit);
    assert_int_equal(dg.errors, 0);
    diag_sink_free(&dg);
}

/* AIC is known to overfit mixtures on some draws (over 40 draws of these mixtures it chose
 * K = 3 in 33 (2-D) and 28 (5-D)); these are single fixed draws. */
static void test_aic_recovers_three_components_2d(void **state)
{
    (void)state;
    check_recovery(2, 600, 102, GMM_SELECT_AIC);
}

static void test_aic_recovers_three_components_5d(void **state)
{
    (void)state;
    check_recovery(5, 900, 105, GMM_SELECT_AIC);
}

/* BIC chose K = 3 on all 40 draws measured; any draw must do. */
static void test_bic_recovers_three_components(void **state)
{
    (void)state;
    for (uint64_t draw = 1; draw <= 3; draw++) {
        check_recovery(2, 600, draw, GMM_SELECT_BIC);
        check_recovery(5, 900, draw, GMM_SELECT_BIC);
    }
}

static void test_same_seed_same_bytes(void **state)
{
    (void)state;
    gmm truth, a, b;
    planted(4, &truth);
    double *x = draw_samples(&truth, 400, 9);
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    o.kmax = 5;
    o.seed = 42;
    gmm_fit_report ra[5], rb[5];
    assert_int_equal(gmm_fit_select(x, 400, 4, &o, &a, ra, NULL, NULL, NULL), 0);
    assert_int_equal(gmm_fit_select(x, 400, 4, &o, &b, rb, NULL, NULL, NULL), 0);
    assert_int_equal(a.k, b.k);
    assert_memory_equal(a.weights, b.weights, sizeof(double) * a.k);
    assert_memory_equal(a.means, b.means, sizeof(double) * a.k * 4);
    assert_memory_equal(a.chol, b.chol, sizeof(double) * a.k * 16);
    assert_memory_equal(ra, rb, sizeof ra);
    /* A single K fit repeats the selection's fit of that K. */
    gmm c;
    gmm_fit_report rc;
    assert_int_equal(gmm_fit_em(x, 400, 4, 4, &o, &c, &rc, NULL), 0);
    assert_memory_equal(&rc, &ra[3], sizeof rc);
    gmm_free(&c);
    free(x);
    gmm_free(&truth);
    gmm_free(&a);
    gmm_free(&b);
}

/* Fewer samples than dimensions: diagonal covariances, finite likelihood. */
static void test_fewer_samples_than_dimensions(void **state)
{
    (void)state;
    enum { N = 12, DIM = 20 };
    double x[N * DIM];
    rng r;
    rng_seed(&r, 4);
    for (int i = 0; i < N * DIM; i++) x[i] = rng_normal(&r) + (i / DIM < N / 2 ? 0 : 5);
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    o.kmax = 3;
    gmm fit;
    gmm_fit_report rep[3];
    int nrep, chosen;
    assert_int_equal(gmm_fit_select(x, N, DIM, &o, &fit, rep, &nrep, &chosen, NULL), 0);
    for (int i = 0; i < nrep; i++) {
        assert_int_equal(rep[i].diagonal, rep[i].k);
        assert_int_equal(rep[i].nparams, rep[i].k * 2 * DIM + rep[i].k - 1);
        assert_true(isfinite(rep[i].loglik));
    }
    gmm_free(&fit);
}

/* One far outlier: k-means gives it a cluster of its own, support 1 < 2, so that component is
 * re-seeded (once allowed) and dropped; every kept component has support >= 2. */
static void test_degenerate_component(void **state)
{
    (void)state;
    enum { N = 101, DIM = 2 };
    double x[N * DIM];
    rng r;
    rng_seed(&r, 6);
    for (int i = 0; i < N * DIM; i++) x[i] = rng_normal(&r);
    x[0] = 1e3;
    x[1] = -1e3;
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    o.max_reseeds = 1;
    gmm fit;
    gmm_fit_report rep;
    assert_int_equal(gmm_fit_em(x, N, DIM, 3, &o, &fit, &rep, NULL), 0);
    print_message("requested %d kept %d reseeds %d dropped %d\n", rep.k_requested, rep.k, rep.reseeds, rep.dropped);
    assert_true(rep.reseeds == 1 && rep.dropped >= 1);
    assert_int_equal(rep.k + rep.dropped, 3);
    assert_int_equal(fit.k, rep.k);
    for (int c = 0; c < fit.k; c++) assert_true(fit.weights[c] * N >= 2);
    assert_true(isfinite(rep.loglik));
    gmm_free(&fit);
}

static void test_rejects_bad_input(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    double x[6] = {0, 1, 2, NAN, 4, 5};
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    gmm g;
    assert_int_equal(gmm_fit_em(x, 3, 2, 1, &o, &g, NULL, &d), -1);
    char msg[256];
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "sample 1"));
    assert_int_equal(gmm_fit_em(x, 1, 2, 1, &o, &g, NULL, &d), -1);
    assert_int_equal(d.errors, 2);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_aic_recovers_three_components_2d),
        cmocka_unit_test(test_aic_recovers_three_components_5d),
        cmocka_unit_test(test_bic_recovers_three_components),
        cmocka_unit_test(test_same_seed_same_bytes),
        cmocka_unit_test(test_fewer_samples_than_dimensions),
        cmocka_unit_test(test_degenerate_component),
        cmocka_unit_test(test_rejects_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
