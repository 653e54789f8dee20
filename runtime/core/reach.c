#include "runtime/core/reach.h"

#include <math.h>
#include <stddef.h>

reach_envelope reach_envelope_default(void)
{
    reach_envelope e = {
        .shoulder_offset_m = 0.10,
        .min_forward_m = -0.15,
        .nlevels = 8,
        .height_m = {0.00, 0.30, 0.60, 0.90, 1.20, 1.50, 1.70, 1.80},
        .radius_m = {0.40, 0.55, 0.62, 0.66, 0.62, 0.52, 0.35, 0.15},
    };
    return e;
}

const char *reach_envelope_invalid(const reach_envelope *e)
{
    if (e->nlevels < 2 || e->nlevels > REACH_MAX_LEVELS) return "needs 2 to 16 height levels";
    if (!isfinite(e->shoulder_offset_m) || e->shoulder_offset_m < 0) return "shoulder offset must be >= 0";
    if (!isfinite(e->min_forward_m) || e->min_forward_m > 0) return "min_forward_m must be <= 0";
    for (int i = 0; i < e->nlevels; i++) {
        if (!isfinite(e->height_m[i]) || !isfinite(e->radius_m[i]) || e->radius_m[i] < 0)
            return "levels need finite heights and radii >= 0";
        if (i > 0 && e->height_m[i] <= e->height_m[i - 1]) return "level heights must increase";
    }
    return NULL;
}

reach_result reach_test(const reach_envelope *e, reach_hand hand, double forward_m, double left_m, double up_m)
{
    double shoulder_left = hand == REACH_LEFT ? e->shoulder_offset_m : -e->shoulder_offset_m;
    reach_result r = {REACH_INSIDE, hypot(forward_m, left_m - shoulder_left), 0};
    int n = e->nlevels;
    if (up_m < e->height_m[0]) {
        r.verdict = REACH_TOO_LOW;
        r.limit_m = e->height_m[0];
        return r;
    }
    if (up_m > e->height_m[n - 1]) {
        r.verdict = REACH_TOO_HIGH;
        r.limit_m = e->height_m[n - 1];
        return r;
    }
    if (forward_m < e->min_forward_m) {
        r.verdict = REACH_BEHIND;
        r.limit_m = -e->min_forward_m;
        return r;
    }
    int i = 0;
    while (i < n - 2 && up_m > e->height_m[i + 1]) i++;
    double t = (up_m - e->height_m[i]) / (e->height_m[i + 1] - e->height_m[i]);
    r.limit_m = e->radius_m[i] + t * (e->radius_m[i + 1] - e->radius_m[i]);
    if (r.distance_m > r.limit_m) r.verdict = REACH_TOO_FAR;
    return r;
}
