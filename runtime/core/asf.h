/* asf.h — Acclaim ASF skeletons and AMC motions (CMU, HDM05 conventions).
 *
 * The ASF is turned into the same skeleton type as BVH: one joint for the root
 * and one per bone, parents before children (depth-first through ":hierarchy",
 * children in the order listed); a bone's joint sits at the bone's start, its
 * offset is the parent bone's direction * length (zero below the root), and
 * its End Site (for leaf bones) is its own.  Lengths are converted to
 * centimetres using the ASF's ":units length" (Acclaim: length unit =
 * 1/length inches, so cm_per_unit = 2.54/length) unless an explicit scale is
 * given.
 *
 * Rotations: in "axis a b c XYZ" a, b, c are the angles about x, y and z, and
 * XYZ (like a dof list) is the order they are applied in: x first, so the
 * matrix is Rz*Ry*Rx.  An AMC frame's local rotation of a bone is
 * C * M(dof) * C^-1, with C from the bone's "axis"; the root's C comes from
 * "orientation" in the root "axis" order and M from the rotation channels of
 * the root "order".  AMC root translations are absolute; the ASF root
 * "position" is the rest offset and fills absent channels.  AMC ":DEGREES" /
 * ":RADIANS" override the ASF's ":units angle".  Checked against the heights
 * hdm05/SOURCE.md lists for all 61 HDM05 clips (tests/unit/test_asf.c).
 *
 * Channel layout given to the skeleton (it only matters for BVH export, the
 * rotation itself is general): the root gets Xposition Yposition Zposition
 * Zrotation Yrotation Xrotation, bones with a dof Zrotation Yrotation
 * Xrotation (= Acclaim XYZ), bones without a dof none.
 *
 * Supported: bone dofs rx ry rz in any order and subset, root channels tx ty tz
 * rx ry rz; bone translation/length dofs (tx ty tz l) are refused.  Input is
 * bytes (comments may hold Latin-1); keywords are case-insensitive.
 * Malformed input yields exactly one diagnostic "file:line:col: error: ..."
 * and -1; memory is bounded by the limits below. */
#ifndef MC_ASF_H
#define MC_ASF_H

#include <stddef.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

#define ASF_MAX_FILE_BYTES ((size_t)16 << 20)
#define AMC_MAX_FILE_BYTES ((size_t)1 << 30)
/* frames * joints kept by one AMC (each costs 56 bytes): 2^25 is 1.1 M frames
 * of a 31-joint skeleton, 2.5 h at 120 fps. */
#define AMC_MAX_FRAME_JOINTS ((size_t)1 << 25)

typedef struct {
    skeleton skel;         /* in centimetres (skel.unit_cm == 1) */
    double cm_per_unit;    /* the ASF length unit in centimetres */
    int angles_in_degrees; /* from ":units angle" */
    /* per joint: the bone's axis rotation C, and dof layout as AMC lists it */
    quat *axis;            /* [njoints] */
    int *ndof;             /* [njoints] */
    unsigned char (*dof)[6]; /* [njoints][6] skel_channel values in AMC order */
} asf_skeleton;

/* cm_per_unit_override <= 0: use the ASF's own units.  On failure *a is
 * zeroed (asf_free on it is harmless). */
int asf_parse(const char *name, const char *text, size_t len, double cm_per_unit_override,
              asf_skeleton *a, diag_sink *d);
int asf_read_file(const char *path, double cm_per_unit_override, asf_skeleton *a, diag_sink *d);
void asf_free(asf_skeleton *a);

/* Reads an AMC motion for a skeleton; fps is the capture rate (AMC does not
 * say it).  Frames must be numbered consecutively and list every bone that
 * has a dof exactly once.  Translations are in centimetres.  On failure *m is
 * zeroed. */
int amc_parse(const char *name, const char *text, size_t len, const asf_skeleton *a, double fps,
              motion *m, diag_sink *d);
int amc_read_file(const char *path, const asf_skeleton *a, double fps, motion *m, diag_sink *d);

#endif
