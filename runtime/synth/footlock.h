/* footlock.h — planted feet do not slide.
 *
 * A plant is an interval of frames on which a foot is on the ground, from
 * given contact labels (the primitives' annotations) or detected from the
 * ankle's height and horizontal speed.  On a plant the ankle's horizontal
 * position is pinned at its mean over the plant (its height follows the
 * unedited motion, so the heel still strikes and rolls) by analytic two-bone
 * leg IK (hip-knee-ankle, law of cosines,
 * the knee kept in the leg's current plane so it bends as a hinge); the pin
 * ramps in and out over blend frames with a smootherstep weight, so nothing
 * pops.  Where a pinned ankle is beyond the leg's reach the pelvis (the hips'
 * parent joint of the legs) is lowered, smoothly over the same window.  Only
 * rotations change on the legs, so bone lengths stay exact; the feet keep
 * their unedited global orientation. */
#ifndef MC_FOOTLOCK_H
#define MC_FOOTLOCK_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

typedef struct {
    int hip, knee, ankle; /* UpperLeg, LowerLeg, Foot */
    int toe;              /* Toes or -1: points where the knee faces when the leg is straight */
} footlock_leg;

typedef enum { FOOTLOCK_LEFT, FOOTLOCK_RIGHT } footlock_side;

typedef struct {
    double height_cm;   /* detection: ankle within this of its lowest height in the clip (default 3) */
    double speed_cm_s;  /* ... and horizontally slower than this (default 30) */
    int min_frames;     /* plants shorter than this are dropped, gaps shorter are filled (default 3) */
    int blend_frames;   /* ramp of the pin on either side of a plant (default 6) */
} footlock_options;

typedef struct {
    int plants;             /* over all legs */
    double max_pin_cm;      /* largest move of an ankle onto its pin */
    double max_error_cm;    /* largest distance of a pinned ankle (weight 1) from its pin */
    double max_hips_drop_cm;
} footlock_report;

void footlock_options_default(footlock_options *o);

/* The Bandai-Namco legs: UpperLeg_X, LowerLeg_X, Foot_X, Toes_X. */
int footlock_leg_find(const skeleton *s, footlock_side side, footlock_leg *leg, diag_sink *d);

/* contact[f] = 1 where the leg's ankle is planted (height and speed test),
 * cleaned by min_frames; nframes entries. */
int footlock_detect(const skeleton *s, const motion *m, const footlock_leg *leg, const footlock_options *o,
                    unsigned char *contact, diag_sink *d);

/* Pins every leg on its contact frames (contact[i] has nframes entries for
 * legs[i]); edits m in place.  The legs must share their hip joints' parent. */
int footlock_apply(const skeleton *s, motion *m, const footlock_leg *legs, int nlegs,
                   const unsigned char *const *contact, const footlock_options *o, footlock_report *report,
                   diag_sink *d);

#endif
