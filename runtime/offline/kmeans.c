#include "runtime/offline/kmeans.h"

#include <stdlib.h>
#include <string.h>

#include "runtime/offline/linalg.h"

static double dist2(const double *a, const double *b, int d)
{
    double s = 0;
    for (int j = 0; j < d; j++) s += (a[j] - b[j]) * (a[j] - b[j]);
    return s;
}

/* k-means++: each new centre is a point drawn with probability proportional to its squared
 * distance from the nearest centre so far; near[] keeps those distances. */
static void seed_centers(const double *x, int n, int d, int k, rng *r, double *centers, double *near)
{
    int first = (int)rng_below(r, (uint64_t)n);
    memcpy(centers, x + (size_t)first * d, (size_t)d * sizeof *centers);
    for (int i = 0; i < n; i++) near[i] = dist2(x + (size_t)i * d, centers, d);
    for (int c = 1; c < k; c++) {
        double total = 0;
        for (int i = 0; i < n; i++) total += near[i];
        int pick = -1;
        if (total > 0) {
            double u = rng_uniform(r) * total, acc = 0;
            for (int i = 0; i < n; i++) {
                if (near[i] == 0) continue;
                pick = i; /* the last candidate absorbs rounding of the running sum */
                acc += near[i];
                if (u < acc) break;
            }
        } else {
            pick = (int)rng_below(r, (uint64_t)n); /* all points coincide with centres */
        }
        double *cc = centers + (size_t)c * d;
        memcpy(cc, x + (size_t)pick * d, (size_t)d * sizeof *cc);
        for (int i = 0; i < n; i++) {
            double e = dist2(x + (size_t)i * d, cc, d);
            if (e < near[i]) near[i] = e;
        }
    }
}

typedef struct {
    double *near;  /* [n] squared distance to the assigned centre */
    double *xnorm; /* [n] |x_i|^2 */
    double *dots;  /* [n * k] x_i . c */
    double *cnorm; /* [k] |c|^2 */
    int *count;    /* [k] points per cluster */
} kmeans_work;

/* Nearest centre for every point; returns how many assignments changed.  Distances expand as
 * |x|^2 - 2 x.c + |c|^2 so the n × k dot products are one matrix product. */
static int assign_points(const double *x, int n, int d, int k, const double *centers, int *assign, kmeans_work *w)
{
    linalg_mul_abt(n, k, d, x, centers, w->dots);
    for (int c = 0; c < k; c++) {
        double s = 0;
        for (int j = 0; j < d; j++) s += centers[(size_t)c * d + j] * centers[(size_t)c * d + j];
        w->cnorm[c] = s;
    }
    int changed = 0;
    memset(w->count, 0, (size_t)k * sizeof *w->count);
    for (int i = 0; i < n; i++) {
        const double *dots = w->dots + (size_t)i * k;
        int best = 0;
        double bd = w->cnorm[0] - 2 * dots[0];
        for (int c = 1; c < k; c++) {
            double e = w->cnorm[c] - 2 * dots[c];
            if (e < bd) {
                bd = e;
                best = c;
            }
        }
        if (assign[i] != best) changed++;
        assign[i] = best;
        bd += w->xnorm[i];
        w->near[i] = bd > 0 ? bd : 0;
        w->count[best]++;
    }
    return changed;
}

/* Moves the farthest points of multi-point clusters into empty ones; returns how many moved. */
static int fill_empty(const double *x, int n, int d, int k, double *centers, int *assign, double *near, int *count)
{
    int moved = 0;
    for (int c = 0; c < k; c++) {
        if (count[c]) continue;
        int far = -1;
        for (int i = 0; i < n; i++)
            if (count[assign[i]] > 1 && (far < 0 || near[i] > near[far])) far = i;
        if (far < 0) break; /* n < k cannot happen: validated */
        count[assign[far]]--;
        assign[far] = c;
        count[c] = 1;
        near[far] = 0;
        memcpy(centers + (size_t)c * d, x + (size_t)far * d, (size_t)d * sizeof *centers);
        moved++;
    }
    return moved;
}

static void update_centers(const double *x, int n, int d, int k, const int *assign, const int *count, double *centers)
{
    memset(centers, 0, (size_t)k * d * sizeof *centers);
    for (int i = 0; i < n; i++) {
        double *c = centers + (size_t)assign[i] * d;
        const double *xi = x + (size_t)i * d;
        for (int j = 0; j < d; j++) c[j] += xi[j];
    }
    for (int c = 0; c < k; c++)
        for (int j = 0; j < d; j++) centers[(size_t)c * d + j] /= count[c];
}

int kmeans_fit(const double *data, int n, int d, int k, int max_iter, rng *r, double *centers, int *assign,
               kmeans_report *report, diag_sink *dg)
{
    if (d < 1 || k < 1 || k > n)
        return diag_error(dg, NULL, 0, 0, "k-means with k = %d on %d points of dimension %d", k, n, d);
    kmeans_work w;
    w.near = malloc((size_t)n * sizeof *w.near);
    w.xnorm = malloc((size_t)n * sizeof *w.xnorm);
    w.dots = malloc((size_t)n * k * sizeof *w.dots);
    w.cnorm = malloc((size_t)k * sizeof *w.cnorm);
    w.count = malloc((size_t)k * sizeof *w.count);
    int rc = 0;
    if (!w.near || !w.xnorm || !w.dots || !w.cnorm || !w.count) {
        rc = diag_error(dg, NULL, 0, 0, "out of memory for k-means on %d points", n);
        goto done;
    }
    for (int i = 0; i < n; i++) {
        double s = 0;
        for (int j = 0; j < d; j++) s += data[(size_t)i * d + j] * data[(size_t)i * d + j];
        w.xnorm[i] = s;
    }
    seed_centers(data, n, d, k, r, centers, w.near);
    for (int i = 0; i < n; i++) assign[i] = -1;
    kmeans_report rep = {0, 0, 0};
    while (rep.iterations < (max_iter > 1 ? max_iter : 1)) { /* at least one */
        int changed = assign_points(data, n, d, k, centers, assign, &w);
        changed += fill_empty(data, n, d, k, centers, assign, w.near, w.count);
        if (!changed) {
            rep.converged = 1;
            break;
        }
        update_centers(data, n, d, k, assign, w.count, centers);
        rep.iterations++;
    }
    for (int i = 0; i < n; i++) rep.inertia += dist2(data + (size_t)i * d, centers + (size_t)assign[i] * d, d);
    if (report) *report = rep;
done:
    free(w.near);
    free(w.xnorm);
    free(w.dots);
    free(w.cnorm);
    free(w.count);
    return rc;
}
