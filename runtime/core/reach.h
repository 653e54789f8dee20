/* reach.h — where a standing worker's hands can reach.
 *
 * The compiler warns when a hand target lies outside this envelope (the seed's
 * lesson 3.5: constraints outside the reach of the training data give bad
 * motion).  A trained model will supply its own envelope, measured from the
 * captured reaches; until then reach_envelope_default describes the default
 * skeleton.
 *
 * The envelope is given in the worker's stance frame, metres: origin on the
 * floor between the feet, forward along the facing, left, and up.  For each
 * hand, a target is inside when
 *   - its height lies within [height_m[0], height_m[nlevels-1]],
 *   - its horizontal distance from that hand's shoulder axis (the vertical
 *     line shoulder_offset_m to that side of the origin) is at most the radius
 *     interpolated linearly between the levels around its height, and
 *   - it is not further than -min_forward_m behind the frontal plane. */
#ifndef MC_REACH_H
#define MC_REACH_H

#define REACH_MAX_LEVELS 16

typedef enum { REACH_LEFT, REACH_RIGHT } reach_hand;

typedef struct {
    double shoulder_offset_m;           /* lateral offset of each shoulder axis */
    double min_forward_m;               /* <= 0: how far behind the body a hand still reaches */
    int nlevels;                        /* 2 .. REACH_MAX_LEVELS */
    double height_m[REACH_MAX_LEVELS];  /* increasing */
    double radius_m[REACH_MAX_LEVELS];  /* >= 0 */
} reach_envelope;

typedef enum { REACH_INSIDE, REACH_TOO_LOW, REACH_TOO_HIGH, REACH_TOO_FAR, REACH_BEHIND } reach_verdict;

typedef struct {
    reach_verdict verdict;
    double distance_m; /* horizontal distance from the shoulder axis */
    double limit_m;    /* the bound that was exceeded (height, radius or -min_forward_m) */
} reach_result;

/* The default skeleton's envelope (Bandai-Namco, hips 0.91 m, shoulders 1.29 m
 * high and 0.10 m off the midline, shoulder to wrist 0.47 m).  Radii add the
 * trunk's lean and, low down, bending and squatting to the arm:
 *   height  0.00 0.30 0.60 0.90 1.20 1.50 1.70 1.80 m
 *   radius  0.40 0.55 0.62 0.66 0.62 0.52 0.35 0.15 m
 * Hands reach 0.15 m behind the frontal plane (beside the body). */
reach_envelope reach_envelope_default(void);

/* NULL when the envelope is well-formed, else a static description of the fault
 * (for envelopes a model supplies). */
const char *reach_envelope_invalid(const reach_envelope *e);

/* Tests a target given in the stance frame (forward, left, up; metres). */
reach_result reach_test(const reach_envelope *e, reach_hand hand, double forward_m, double left_m, double up_m);

#endif
