/* linalg.h — dense linear algebra for offline training (the one module that uses
 * LAPACKE and OpenBLAS).
 *
 * Conventions: every matrix is row-major and tightly packed, an m × n matrix A
 * holding A[i][j] at a[i * n + j].  Symmetric inputs are read from their lower
 * triangle; triangular factors are lower (L) with the strict upper triangle
 * zeroed, so they can be used as full matrices.  OpenBLAS is switched to one thread
 * on first use: results are deterministic for a given machine and OpenBLAS build. */
#ifndef MC_LINALG_H
#define MC_LINALG_H

#include "runtime/core/diag.h"

/* Thin SVD A = U diag(s) V^T with r = min(m, n): a (m × n) is destroyed; s[r] descending;
 * u is m × r (may be NULL when only V is wanted); vt is r × n (rows = right singular vectors). */
int linalg_svd_thin(int m, int n, double *a, double *s, double *u, double *vt, diag_sink *d);

/* Symmetric eigen-decomposition A = Z diag(w) Z^T: w[n] ascending; z is n × n with the
 * eigenvectors as columns (z[i * n + j] = component i of vector j).  a is destroyed. */
int linalg_sym_eigen(int n, double *a, double *w, double *z, diag_sink *d);

/* Cholesky A = L L^T of a symmetric positive (semi)definite matrix: l (n × n) receives L.
 * When A is not numerically positive definite, jitter*I is added with jitter growing from
 * 1e-12 × mean diagonal by factors of 10 (at most 1e-2 × mean diagonal); *jitter (may be NULL)
 * reports what was added, 0 normally.  Fails only for non-finite input or hopeless matrices. */
int linalg_cholesky(int n, const double *a, double *l, double *jitter, diag_sink *d);

/* Solves L x = b (transpose = 0) or L^T x = b (transpose = 1) in place, L lower n × n. */
void linalg_solve_lower(int n, const double *l, int transpose, double *x);
/* Solves L y_i = x_i for every row x_i of X (nrows × n) in place, i.e. X <- X L^-T. */
void linalg_solve_lower_rows(int nrows, int n, const double *l, double *x);
/* C = A B^T: A is m × k, B is n × k, C is m × n (e.g. all dot products of two row sets). */
void linalg_mul_abt(int m, int n, int k, const double *a, const double *b, double *c);
/* Gram matrix C = X^T X (n × n, both triangles filled) of X (nrows × n). */
void linalg_gram(int nrows, int n, const double *x, double *c);

#endif
