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
#define MDIFF_SPAN_NAME_MAX 256

typedef struct {
    char name[SKEL_NAME_MAX];
    double max_cm, mean_cm; /* over the compared frames */
    int max_frame;          /* frame of max_cm (0-based) */
} mdiff_joint;

/* A named frame range of a motion (an action, or a keyframe label with
 * first == last), for comparing timing; spans are matched by position. */
typedef struct {
    char name[MDIFF_SPAN_NAME_MAX];
    int first, last;
} mdiff_span;

typedef struct {
    mdiff_span a, b;
    int present_a, present_b; /* 0 when one list is shorter */
    int differs;              /* names differ, missing, or a boundary moved more than frame_tol */
} mdiff_span_diff;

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
    int differs;          /* over tolerance anywhere, frames_differ, or timing_differs */
    /* timing (mdiff_compare_timing; nspans = 0 without it) */
    int has_timing, frame_tol, timing_differs;
    int nspans;
    mdiff_span_diff *spans;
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
/* Adds the timing comparison of two span lists to a result of mdiff_compare
 * (boundaries may move up to frame_tol frames).  -1 only when out of memory. */
int mdiff_compare_timing(mdiff_result *r, const mdiff_span *a, int na, const mdiff_span *b, int nb, int frame_tol);
void mdiff_free(mdiff_result *r);

/* Human-readable report: summary, first frame/joint over tolerance, per-joint
 * table, and the spans whose timing differs. */
void mdiff_print_text(FILE *out, const mdiff_result *r);
/* The same figures as one JSON object (fixed member order). */
void mdiff_print_json(FILE *out, const mdiff_result *r);

#endif
