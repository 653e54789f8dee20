#include "runtime/offline/pca.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/offline/linalg.h"

static void fix_sign(double *v, int d)
{
    int big = 0;
    for (int i = 1; i < d; i++)
        if (fabs(v[i]) > fabs(v[big])) big = i;
    if (v[big] < 0)
        for (int i = 0; i < d; i++) v[i] = -v[i];
}

int pca_fit(pca_model *p, const double *data, int n, int d, double min_fraction, diag_sink *dg)
{
    memset(p, 0, sizeof *p);
    if (n < 1 || d < 1) return diag_error(dg, NULL, 0, 0, "PCA of %d samples of dimension %d", n, d);
    if (!(min_fraction > 0 && min_fraction <= 1))
        return diag_error(dg, NULL, 0, 0, "PCA variance fraction %g is outside (0, 1]", min_fraction);
    int r = n < d ? n : d;
    double *centred = malloc((size_t)n * d * sizeof *centred);
    double *s = malloc((size_t)r * sizeof *s);
    double *vt = malloc((size_t)r * d * sizeof *vt);
    p->mean = calloc((size_t)d, sizeof *p->mean);
    p->variance = malloc((size_t)r * sizeof *p->variance);
    int rc = -1;
    if (!centred || !s || !vt || !p->mean || !p->variance) {
        diag_error(dg, NULL, 0, 0, "out of memory for the PCA of %d x %d data", n, d);
        goto done;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < d; j++) p->mean[j] += data[(size_t)i * d + j];
    for (int j = 0; j < d; j++) p->mean[j] /= n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < d; j++) centred[(size_t)i * d + j] = data[(size_t)i * d + j] - p->mean[j];
    if (linalg_svd_thin(n, d, centred, s, NULL, vt, dg)) goto done;

    double divisor = n > 1 ? n - 1 : 1;
    for (int k = 0; k < r; k++) {
        p->variance[k] = s[k] * s[k] / divisor;
        p->total_variance += p->variance[k];
    }
    int keep = 1;
    double kept = p->variance[0];
    while (keep < r && kept < min_fraction * p->total_variance) kept += p->variance[keep++];
    p->dim = d;
    p->rank = r;
    p->ncomp = keep;
    p->explained = p->total_variance > 0 ? kept / p->total_variance : 1.0;
    p->components = malloc((size_t)keep * d * sizeof *p->components);
    if (!p->components) {
        diag_error(dg, NULL, 0, 0, "out of memory for the PCA of %d x %d data", n, d);
        goto done;
    }
    memcpy(p->components, vt, (size_t)keep * d * sizeof *vt);
    for (int k = 0; k < keep; k++) fix_sign(p->components + (size_t)k * d, d);
    rc = 0;
done:
    free(centred);
    free(s);
    free(vt);
    if (rc) pca_free(p);
    return rc;
}

void pca_truncate(pca_model *p, int ncomp)
{
    if (ncomp < 1 || ncomp >= p->ncomp) return;
    double kept = 0;
    for (int k = 0; k < ncomp; k++) kept += p->variance[k];
    p->ncomp = ncomp;
    p->explained = p->total_variance > 0 ? kept / p->total_variance : 1.0;
}

void pca_free(pca_model *p)
{
    free(p->mean);
    free(p->components);
    free(p->variance);
    memset(p, 0, sizeof *p);
}

void pca_project(const pca_model *p, const double *x, double *z)
{
    for (int k = 0; k < p->ncomp; k++) {
        const double *c = p->components + (size_t)k * p->dim;
        double acc = 0;
        for (int j = 0; j < p->dim; j++) acc += c[j] * (x[j] - p->mean[j]);
        z[k] = acc;
    }
}

void pca_back_project(const pca_model *p, const double *z, double *x)
{
    memcpy(x, p->mean, (size_t)p->dim * sizeof *x);
    for (int k = 0; k < p->ncomp; k++) {
        const double *c = p->components + (size_t)k * p->dim;
        for (int j = 0; j < p->dim; j++) x[j] += z[k] * c[j];
    }
}
