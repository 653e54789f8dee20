/* bench_numerics — timings of the statistical-model building blocks on synthetic data.
 *
 * EM model selection (K = 1..8) on 2000 × 40 samples of a planted 5-component mixture,
 * the same on unstructured Gaussian data (EM's slow case), B-spline fitting and
 * decoding, banded DTW, and the cluster tree.  Figures only. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "runtime/core/bspline.h"
#include "runtime/core/cluster_tree.h"
#include "runtime/offline/cluster_tree_build.h"
#include "runtime/offline/dtw.h"
#include "runtime/offline/gmm_fit.h"
#include "tests/bench/benchutil.h"

/* CPU time too: on a shared machine wall time mostly measures the neighbours. */
static double cpu_now(void) { return bench_clock_s(CLOCK_PROCESS_CPUTIME_ID); }

static void bench_em(const char *label, const double *x, int n, int d)
{
    gmm_fit_options o;
    gmm_fit_default_options(&o);
    gmm_fit_report rep[8];
    int nrep, chosen;
    gmm g;
    diag_sink dg;
    diag_sink_init(&dg);
    double t = bench_wall_s(), cpu = cpu_now();
    if (gmm_fit_select(x, n, d, &o, &g, rep, &nrep, &chosen, &dg)) {
        diag_print(&dg, stderr);
        exit(1);
    }
    t = bench_wall_s() - t;
    cpu = cpu_now() - cpu;
    int iters = 0;
    for (int i = 0; i < nrep; i++) iters += rep[i].iterations;
    printf("em_select %-12s %dx%d K=1..%d: %.3f s wall, %.3f s CPU, %d EM iterations, chosen K=%d (AIC %.1f, BIC %.1f)\n",
           label, n, d, nrep, t, cpu, iters, rep[chosen].k, rep[chosen].aic, rep[chosen].bic);
    for (int i = 0; i < nrep; i++)
        printf("  K=%d iter=%3d conv=%d mean logL=%.4f AIC=%.1f BIC=%.1f\n", rep[i].k, rep[i].iterations,
               rep[i].converged, rep[i].mean_loglik, rep[i].aic, rep[i].bic);
    gmm_free(&g);
    diag_sink_free(&dg);
}

int main(void)
{
    enum { N = 2000, D = 40, K = 5 };
    rng r;
    rng_seed(&r, 2024);
    double *x = malloc(sizeof(double) * N * D);
    gmm truth;
    gmm_alloc(&truth, K, D, NULL);
    for (int c = 0; c < K; c++) {
        truth.weights[c] = 1.0 / K;
        for (int j = 0; j < D; j++) truth.means[c * D + j] = 4.0 * rng_normal(&r);
        for (int i = 0; i < D; i++) {
            truth.chol[(c * D + i) * D + i] = 0.5 + rng_uniform(&r);
            for (int j = 0; j < i; j++) truth.chol[(c * D + i) * D + j] = 0.1 * rng_normal(&r);
        }
    }
    gmm_prepare(&truth, NULL);
    for (int i = 0; i < N; i++) gmm_sample(&truth, &r, x + i * D, NULL);
    bench_em("mixture(5)", x, N, D);
    for (int i = 0; i < N * D; i++) x[i] = rng_normal(&r);
    bench_em("gaussian", x, N, D);

    /* B-spline: 100 clips of 120 frames × 80 dims, 20 basis functions. */
    enum { F = 120, DIMS = 80, NB = 20, CLIPS = 100 };
    bspline *b = bspline_create(NB, 0.0, 1.0, NULL);
    bspline_grid grid;
    bspline_grid_init_uniform(&grid, b, F, NULL);
    double *y = malloc(sizeof(double) * F * DIMS), *coeffs = malloc(sizeof(double) * NB * DIMS);
    for (int i = 0; i < F * DIMS; i++) y[i] = rng_normal(&r);
    double t = bench_wall_s();
    for (int c = 0; c < CLIPS; c++) bspline_grid_fit(&grid, y, DIMS, coeffs, NULL);
    double t_fit = bench_wall_s() - t;
    t = bench_wall_s();
    for (int c = 0; c < CLIPS; c++) bspline_grid_eval(&grid, coeffs, DIMS, y);
    double t_eval = bench_wall_s() - t;
    printf("bspline %d clips of %dx%d, n=%d: fit %.2f ms, decode %.2f ms (%.1f ns/frame)\n", CLIPS, F, DIMS, NB,
           1e3 * t_fit, 1e3 * t_eval, 1e9 * t_eval / (CLIPS * F));
    bspline_grid_free(&grid);
    bspline_destroy(b);

    /* DTW: 150 vs 180 frames of 60 dims, 20 alignments. */
    enum { NR = 150, NS = 180, DD = 60 };
    double *ref = malloc(sizeof(double) * NR * DD), *smp = malloc(sizeof(double) * NS * DD);
    for (int i = 0; i < NR * DD; i++) ref[i] = rng_normal(&r);
    for (int i = 0; i < NS * DD; i++) smp[i] = rng_normal(&r);
    dtw_result res;
    t = bench_wall_s();
    for (int c = 0; c < 20; c++) {
        dtw_align(ref, NR, smp, NS, DD, NULL, &res, NULL);
        dtw_result_free(&res);
    }
    printf("dtw %dx%d frames of %d dims (default band): %.2f ms per alignment\n", NR, NS, DD, 1e3 * (bench_wall_s() - t) / 20);

    /* Cluster tree from the mixture fitted on the 40-D data. */
    cluster_tree tree;
    cluster_tree_options to;
    cluster_tree_default_options(&to);
    t = bench_wall_s();
    cluster_tree_build_from_gmm(&tree, &truth, &to, &r, NULL);
    printf("cluster tree: %d samples, %d nodes, built in %.2f ms\n", tree.nsamples, tree.nnodes, 1e3 * (bench_wall_s() - t));
    cluster_tree_free(&tree);

    gmm_free(&truth);
    free(x);
    free(y);
    free(coeffs);
    free(ref);
    free(smp);
    return 0;
}
