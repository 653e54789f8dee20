/* dtw.h — exact dynamic time warping inside a Sakoe-Chiba band, the warping
 * function it implies, and the Z-transform that keeps warping functions monotone
 * through FPCA (seed 2.1.1.3 and 2.1.2.1; Min & Chai).
 *
 * Sequences are frames × dims, row-major.  The frame distance is the (weighted)
 * squared Euclidean distance; the path cost is the sum along the path with steps
 * (1,1), (1,0), (0,1), ties preferring the diagonal.  The band follows the
 * diagonal from (0, 0) to (nref-1, nsample-1): reference frame i may match sample
 * frames j with |j - i (nsample-1)/(nref-1)| <= band.  The default half-width is a
 * quarter of the longer sequence — room for local timing differences of a quarter
 * clip on top of the overall speed ratio, which the sloped band already absorbs;
 * any band is widened to the minimum that keeps the band connected,
 * ceil((slope + 1) / 2) with slope = max((nsample-1)/(nref-1), 1).
 * Time O(nref · band · dims); memory O(nref · band) bytes plus O(band) doubles. */
#ifndef MC_DTW_H
#define MC_DTW_H

#include "runtime/core/diag.h"

typedef struct {
    int band;              /* half-width in sample frames; <= 0 = the default */
    const double *weights; /* [dims] non-negative per-dimension weights, or NULL for all 1 */
} dtw_options;

typedef struct {
    double cost;           /* accumulated frame distance along the path */
    int band;              /* half-width actually used */
    int length;            /* path pairs */
    int *ref, *sample;     /* [length] frame pairs from (0, 0) to (nref-1, nsample-1) */
} dtw_result;

int dtw_default_band(int nref, int nsample);
/* Aligns sample to ref; o may be NULL (defaults).  res is allocated here (dtw_result_free). */
int dtw_align(const double *ref, int nref, const double *sample, int nsample, int dims, const dtw_options *o,
              dtw_result *res, diag_sink *d);
void dtw_result_free(dtw_result *res);

/* Warping function w[nref]: for each reference frame, the mean of the sample frames the
 * path matches to it.  Monotone non-decreasing, w[0] >= 0, w[nref-1] <= nsample-1. */
void dtw_warp_function(const dtw_result *res, int nref, double *warp);
/* Bounds a non-decreasing warp's rate from below while keeping both ends:
 * every increment becomes at least share times the mean increment (share in
 * (0, 1)), the increments below that raised to it and the others shortened
 * in proportion to what they have above it; the warp is then strictly
 * increasing, as the Z-transform needs.  DTW leaves flat runs, most at a
 * clip's ends, where its path is pinned to the matrix's corners and hugs its
 * edges, matching runs of reference frames to one sample frame.  Decoded, a
 * run packs much canonical motion into one frame: with a floor of 5 % the
 * primitives' last frames jumped at up to twice the captured speed. */
void dtw_warp_floor_rate(double *warp, int n, double share);
/* Z-transform of a strictly increasing warp: z[0] = w[0], z[i] = log(w[i] - w[i-1]).
 * Fails (naming the frame) when an increment is not positive. */
int dtw_z_transform(const double *warp, int n, double *z, diag_sink *d);
/* Inverse: w[0] = z[0], w[i] = w[i-1] + exp(z[i]); strictly increasing for any finite z. */
void dtw_z_inverse(const double *z, int n, double *warp);

#endif
