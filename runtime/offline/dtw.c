#include "runtime/offline/dtw.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { STEP_DIAG, STEP_REF, STEP_SAMPLE }; /* predecessor is (i-1,j-1), (i-1,j), (i,j-1) */

int dtw_default_band(int nref, int nsample)
{
    int longer = nref > nsample ? nref : nsample;
    return (longer + 3) / 4;
}

static int min_band(int nref, int nsample)
{
    if (nref == 1) return nsample; /* one row must hold every sample frame */
    double slope = nref > 1 ? (double)(nsample - 1) / (nref - 1) : nsample;
    if (slope < 1) slope = 1;
    return (int)ceil((slope + 1) / 2);
}

static double frame_dist(const double *a, const double *b, int dims, const double *w)
{
    double s = 0;
    if (w) {
        for (int k = 0; k < dims; k++) s += w[k] * (a[k] - b[k]) * (a[k] - b[k]);
    } else {
        for (int k = 0; k < dims; k++) s += (a[k] - b[k]) * (a[k] - b[k]);
    }
    return s;
}

void dtw_result_free(dtw_result *res)
{
    free(res->ref);
    free(res->sample);
    memset(res, 0, sizeof *res);
}

int dtw_align(const double *ref, int nref, const double *sample, int nsample, int dims, const dtw_options *o,
              dtw_result *res, diag_sink *d)
{
    memset(res, 0, sizeof *res);
    if (nref < 1 || nsample < 1 || dims < 1)
        return diag_error(d, NULL, 0, 0, "DTW of %d against %d frames of dimension %d", nref, nsample, dims);
    const double *w = o ? o->weights : NULL;
    if (w)
        for (int k = 0; k < dims; k++)
            if (!(w[k] >= 0) || !isfinite(w[k]))
                return diag_error(d, NULL, 0, 0, "DTW weight of dimension %d is %g", k, w[k]);
    int band = o && o->band > 0 ? o->band : dtw_default_band(nref, nsample);
    if (band < min_band(nref, nsample)) band = min_band(nref, nsample);
    if (band > nsample) band = nsample; /* already the whole matrix */

    /* Row i holds sample frames lo[i] .. lo[i] + width(i) - 1; steps[] packs the rows. */
    int *lo = malloc((size_t)nref * sizeof *lo), *hi = malloc((size_t)nref * sizeof *hi);
    size_t *offset = malloc(((size_t)nref + 1) * sizeof *offset);
    double *prev = malloc((2 * (size_t)band + 3) * sizeof *prev), *cur = malloc((2 * (size_t)band + 3) * sizeof *cur);
    unsigned char *steps = NULL;
    int rc = -1;
    if (!lo || !hi || !offset || !prev || !cur) goto oom;
    double slope = nref > 1 ? (double)(nsample - 1) / (nref - 1) : 0;
    offset[0] = 0;
    for (int i = 0; i < nref; i++) {
        double c = i == nref - 1 ? nsample - 1 : i * slope;
        int l = (int)ceil(c - band), h = (int)floor(c + band);
        lo[i] = l < 0 ? 0 : l;
        hi[i] = h > nsample - 1 ? nsample - 1 : h;
        offset[i + 1] = offset[i] + (size_t)(hi[i] - lo[i] + 1);
    }
    steps = malloc(offset[nref]);
    if (!steps) goto oom;

    for (int i = 0; i < nref; i++) {
        const double *ri = ref + (size_t)i * dims;
        unsigned char *row = steps + offset[i];
        for (int j = lo[i]; j <= hi[i]; j++) {
            double best = INFINITY;
            unsigned char step = STEP_DIAG;
            if (i == 0 && j == 0) {
                best = 0;
            } else {
                if (i > 0 && j > 0 && j - 1 >= lo[i - 1] && j - 1 <= hi[i - 1]) best = prev[j - 1 - lo[i - 1]];
                if (i > 0 && j >= lo[i - 1] && j <= hi[i - 1] && prev[j - lo[i - 1]] < best) {
                    best = prev[j - lo[i - 1]];
                    step = STEP_REF;
                }
                if (j > lo[i] && cur[j - 1 - lo[i]] < best) {
                    best = cur[j - 1 - lo[i]];
                    step = STEP_SAMPLE;
                }
            }
            cur[j - lo[i]] = best + frame_dist(ri, sample + (size_t)j * dims, dims, w);
            row[j - lo[i]] = step;
        }
        double *t = prev;
        prev = cur;
        cur = t;
    }
    res->cost = prev[hi[nref - 1] - lo[nref - 1]];
    res->band = band;

    /* Backtrack from the end, then reverse. */
    res->ref = malloc(((size_t)nref + nsample) * sizeof *res->ref);
    res->sample = malloc(((size_t)nref + nsample) * sizeof *res->sample);
    if (!res->ref || !res->sample) goto oom;
    int i = nref - 1, j = nsample - 1, len = 0;
    for (;;) {
        res->ref[len] = i;
        res->sample[len] = j;
        len++;
        if (i == 0 && j == 0) break;
        unsigned char step = steps[offset[i] + (size_t)(j - lo[i])];
        if (step != STEP_SAMPLE) i--;
        if (step != STEP_REF) j--;
    }
    for (int a = 0, b = len - 1; a < b; a++, b--) {
        int t = res->ref[a];
        res->ref[a] = res->ref[b];
        res->ref[b] = t;
        t = res->sample[a];
        res->sample[a] = res->sample[b];
        res->sample[b] = t;
    }
    res->length = len;
    rc = 0;
    goto done;
oom:
    dtw_result_free(res);
    diag_error(d, NULL, 0, 0, "out of memory aligning %d against %d frames", nref, nsample);
done:
    free(lo);
    free(hi);
    free(offset);
    free(prev);
    free(cur);
    free(steps);
    return rc;
}

void dtw_warp_function(const dtw_result *res, int nref, double *warp)
{
    /* The path visits reference frames in order, each at least once: average every run. */
    int p = 0;
    for (int i = 0; i < nref; i++) {
        double sum = 0;
        int count = 0;
        for (; p < res->length && res->ref[p] == i; p++, count++) sum += res->sample[p];
        warp[i] = count ? sum / count : (i > 0 ? warp[i - 1] : 0);
    }
}

void dtw_warp_floor_rate(double *warp, int n, double share)
{
    if (n < 2) return;
    double floor_inc = share * (warp[n - 1] - warp[0]) / (n - 1), deficit = 0, excess = 0;
    for (int i = 1; i < n; i++) {
        double inc = warp[i] - warp[i - 1];
        if (inc < floor_inc) deficit += floor_inc - inc;
        else excess += inc - floor_inc;
    }
    if (deficit <= 0 || excess <= 0) return;
    /* the runs below the floor are raised to it and the time they gain is
     * taken from the others in proportion to what they have above it */
    double keep = 1 - deficit / excess, before = warp[0];
    for (int i = 1; i < n - 1; i++) {
        double inc = warp[i] - before;
        before = warp[i];
        warp[i] = warp[i - 1] + (inc < floor_inc ? floor_inc : floor_inc + (inc - floor_inc) * keep);
    }
}

int dtw_z_transform(const double *warp, int n, double *z, diag_sink *d)
{
    if (n < 1) return diag_error(d, NULL, 0, 0, "Z-transform of an empty warping function");
    z[0] = warp[0];
    for (int i = 1; i < n; i++) {
        double inc = warp[i] - warp[i - 1];
        if (!(inc > 0) || !isfinite(inc))
            return diag_error(d, NULL, 0, 0, "warping function does not increase at frame %d (%g -> %g)", i,
                              warp[i - 1], warp[i]);
        z[i] = log(inc);
    }
    return 0;
}

void dtw_z_inverse(const double *z, int n, double *warp)
{
    if (n < 1) return;
    warp[0] = z[0];
    for (int i = 1; i < n; i++) warp[i] = warp[i - 1] + exp(z[i]);
}
