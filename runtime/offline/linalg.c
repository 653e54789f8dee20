#include "runtime/offline/linalg.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <cblas.h>
#include <lapacke.h>

/* OpenBLAS runs single-threaded: the matrices here are small (threads only add spinning,
 * 2x slower on a loaded 2-core machine), and results must not depend on the thread count. */
static pthread_once_t threads_once = PTHREAD_ONCE_INIT;
static void set_single_thread(void) { openblas_set_num_threads(1); }
static void single_thread(void) { pthread_once(&threads_once, set_single_thread); }

int linalg_svd_thin(int m, int n, double *a, double *s, double *u, double *vt, diag_sink *d)
{
    single_thread();
    if (m < 1 || n < 1) return diag_error(d, NULL, 0, 0, "SVD of an empty %d x %d matrix", m, n);
    int r = m < n ? m : n;
    double *u_buf = u ? u : malloc((size_t)m * r * sizeof *u_buf);
    if (!u_buf) return diag_error(d, NULL, 0, 0, "out of memory for the SVD of a %d x %d matrix", m, n);
    lapack_int info = LAPACKE_dgesdd(LAPACK_ROW_MAJOR, 'S', m, n, a, n, s, u_buf, r, vt, n);
    if (u_buf != u) free(u_buf);
    if (info < 0) return diag_error(d, NULL, 0, 0, "SVD of a %d x %d matrix: invalid input (argument %d)", m, n, (int)-info);
    if (info > 0) return diag_error(d, NULL, 0, 0, "SVD of a %d x %d matrix did not converge", m, n);
    return 0;
}

int linalg_sym_eigen(int n, double *a, double *w, double *z, diag_sink *d)
{
    single_thread();
    if (n < 1) return diag_error(d, NULL, 0, 0, "eigen-decomposition of an empty matrix");
    lapack_int found = 0;
    lapack_int *support = malloc(2 * (size_t)n * sizeof *support);
    if (!support) return diag_error(d, NULL, 0, 0, "out of memory for the eigen-decomposition of a %d x %d matrix", n, n);
    lapack_int info = LAPACKE_dsyevr(LAPACK_ROW_MAJOR, 'V', 'A', 'L', n, a, n, 0.0, 0.0, 0, 0, 0.0, &found, w, z, n,
                                     support);
    free(support);
    if (info != 0 || found != n)
        return diag_error(d, NULL, 0, 0, "eigen-decomposition of a %d x %d symmetric matrix failed", n, n);
    return 0;
}

static void copy_lower(int n, const double *a, double *l, double jitter)
{
    for (int i = 0; i < n; i++) {
        for (int j = 0; j <= i; j++) l[(size_t)i * n + j] = a[(size_t)i * n + j];
        for (int j = i + 1; j < n; j++) l[(size_t)i * n + j] = 0;
        l[(size_t)i * n + i] += jitter;
    }
}

int linalg_cholesky(int n, const double *a, double *l, double *jitter, diag_sink *d)
{
    single_thread();
    if (jitter) *jitter = 0;
    if (n < 1) return diag_error(d, NULL, 0, 0, "Cholesky factor of an empty matrix");
    double mean_diag = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++)
            if (!isfinite(a[(size_t)i * n + j]))
                return diag_error(d, NULL, 0, 0, "Cholesky factor of a matrix with non-finite entry (%d, %d)", i, j);
    for (int i = 0; i < n; i++) mean_diag += fabs(a[(size_t)i * n + i]);
    mean_diag /= n;
    double scale = mean_diag > 0 ? mean_diag : 1.0;
    for (int attempt = 0; attempt <= 11; attempt++) {
        double add = attempt == 0 ? 0 : 1e-12 * scale * pow(10.0, attempt - 1); /* up to 1e-2 */
        copy_lower(n, a, l, add);
        if (LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'L', n, l, n) == 0) {
            /* dpotrf leaves the strict upper triangle as it found it: zero already. */
            if (jitter) *jitter = add;
            return 0;
        }
    }
    return diag_error(d, NULL, 0, 0, "%d x %d matrix is not positive definite, even with jitter %g", n, n,
                      1e-2 * scale);
}

void linalg_solve_lower(int n, const double *l, int transpose, double *x)
{
    single_thread();
    cblas_dtrsv(CblasRowMajor, CblasLower, transpose ? CblasTrans : CblasNoTrans, CblasNonUnit, n, l, n, x, 1);
}

void linalg_solve_lower_rows(int nrows, int n, const double *l, double *x)
{
    single_thread();
    /* Row i of X L^-T is L^-1 x_i. */
    cblas_dtrsm(CblasRowMajor, CblasRight, CblasLower, CblasTrans, CblasNonUnit, nrows, n, 1.0, l, n, x, n);
}

void linalg_mul_abt(int m, int n, int k, const double *a, const double *b, double *c)
{
    single_thread();
    cblas_dgemm(CblasRowMajor, CblasNoTrans, CblasTrans, m, n, k, 1.0, a, k, b, k, 0.0, c, n);
}

void linalg_gram(int nrows, int n, const double *x, double *c)
{
    single_thread();
    cblas_dsyrk(CblasRowMajor, CblasLower, CblasTrans, n, nrows, 1.0, x, n, 0.0, c, n);
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) c[(size_t)i * n + j] = c[(size_t)j * n + i];
}
