/* motion_diff.h — compares two motions by joint positions (golden-motion checks).
 *
 * Text comparison of BVH is useless (Euler branches, rounding); what matters is
 * where the body is.  Both motions go through forward kinematics and, per frame
 * and joint, the distance between the two global positions is measured in
 * centimetres; for a joint with an End Site in both skeletons, the End Site's
 * distance counts too (the larger of the two), so a rotation of a leaf joint
 * (head, toes) is not invisible.
 *
 * Skeletons must have the same joint names (order may differ; joints are
 * reported in the first skeleton's order).  Frame counts and rates may differ:
 * the common frame range is compared and the mismatch counts as a difference. */
#ifndef MC_MOTION_DIFF_H
#define MC_MOTION_DIFF_H

#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

#define MDIFF_DEFAULT_TOL_CM 1.0

typedef struct {
    char name[SKEL_NAME_MAX];
    double max_cm, mean_cm; /* over the compared frames */
    int max_frame;          /* frame of max_cm (0-based) */
} mdiff_joint;

typedef struct {
    double tol_cm;
    int frames_a, frames_b, frames_compared;
    double fps_a, fps_b;
    int njoints;
    mdiff_joint *joints;  /* [njoints], first skeleton's order */
    double max_cm;        /* over all joints and frames */
    double mean_cm;       /* over all joints and frames */
    int max_joint, max_frame;
    int first_frame;      /* first frame with a joint over tolerance, -1 when none */
    int first_joint;      /* first such joint of that frame (index into joints), -1 when none */
    int frames_differ;    /* frame count or rate differ */
    int differs;          /* over tolerance anywhere, or frames_differ */
} mdiff_result;

/* Length with a unit: "1cm", "5mm", "0.01m", "2.5 cm"; a bare number is cm.
 * Returns 0 and *cm, or -1 (negative, non-finite, unknown unit, junk). */
int mdiff_parse_length(const char *text, double *cm);

/* Compares motion a (skeleton sa, named name_a in messages) against b.
 * Errors (-1, one diagnostic): joint names differ (the first mismatch is
 * named), a motion without frames, out of memory.  On success the caller
 * frees r with mdiff_free. */
int mdiff_compare(const char *name_a, const skeleton *sa, const motion *ma, const char *name_b, const skeleton *sb,
                  const motion *mb, double tol_cm, mdiff_result *r, diag_sink *d);
void mdiff_free(mdiff_result *r);

/* Human-readable report: summary, first frame/joint over tolerance, per-joint table. */
void mdiff_print_text(FILE *out, const mdiff_result *r);
/* The same figures as one JSON object (fixed member order). */
void mdiff_print_json(FILE *out, const mdiff_result *r);

#endif
