/* asf.h — Acclaim ASF skeletons and AMC motions (CMU, HDM05 conventions).
 *
 * The ASF is turned into the same skeleton type as BVH: one joint for the root
 * and one per bone, parents before children; a bone's joint sits at the bone's
 * start, its offset is the parent bone's direction * length, and its End Site
 * (for leaf bones) is its own.  Lengths are converted to centimetres using the
 * ASF's ":units length" (Acclaim: length unit = 1/length inches) unless an
 * explicit scale is given.  An AMC frame's local rotation of a bone is
 * C * M(dof) * C^-1, with C from the bone's "axis". */
#ifndef MC_ASF_H
#define MC_ASF_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

typedef struct {
    skeleton skel;         /* in centimetres (skel.unit_cm == 1) */
    double cm_per_unit;    /* the ASF length unit in centimetres */
    int angles_in_degrees; /* from ":units angle" */
    /* per joint: the bone's axis rotation C, and dof layout as AMC lists it */
    quat *axis;            /* [njoints] */
    int *ndof;             /* [njoints] */
    unsigned char (*dof)[6]; /* [njoints][6] skel_channel values in AMC order */
} asf_skeleton;

/* cm_per_unit_override <= 0: use the ASF's own units. */
int asf_read_file(const char *path, double cm_per_unit_override, asf_skeleton *a, diag_sink *d);
void asf_free(asf_skeleton *a);

/* Reads an AMC motion for a skeleton; fps is the capture rate (AMC does not say it). */
int amc_read_file(const char *path, const asf_skeleton *a, double fps, motion *m, diag_sink *d);

#endif
