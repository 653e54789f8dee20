/* mirror.h — mirroring poses across the body's sagittal plane.
 *
 * The capture has right-hand reaches only; a left-hand reach is the
 * right-hand one seen in a mirror.  Reflecting a pose across the vertical
 * plane P through the body's facing maps each joint's global rotation G_j to
 * the mirror joint m(j) (Hand_L <-> Hand_R, Spine <-> Spine) as
 *     G'_m(j) = P G_j P C_j
 * where P G P is the rotation seen in the mirror (a proper rotation) and C_j a
 * constant that maps the joint's local axes onto its mirror joint's: local
 * frames need not be mirror images of each other (Bandai-Namco's rest pose is
 * Maya-style, bones along local X with the signs differing by side).  C_j is
 * measured on a symmetric reference pose R (a relaxed stance), where the
 * mirror must give R back: C_j = (P R_j P)^-1 R_m(j).  Bone vectors then
 * mirror exactly whenever the skeleton's offsets do. */
#ifndef MC_MIRROR_H
#define MC_MIRROR_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

typedef struct {
    const skeleton *skel;  /* borrowed */
    int *joint;            /* [njoints] the mirror joint of each joint */
    quat *corr;            /* [njoints] C_j */
    double facing;         /* the reference pose's (radians) */
} mirror_map;

/* Pairs the joints by name (suffixes _L/_R, l/r prefixes, Left/Right inside
 * the name; unpaired joints are their own mirror) and measures C_j on the
 * reference pose (the local rotations of one frame) facing
 * `facing` radians (about +Y from +Z toward +X).  -1 when a joint's mirror
 * has another parent than its parent's mirror. */
int mirror_init(mirror_map *m, const skeleton *s, const quat *ref_rot, double facing, diag_sink *d);
void mirror_free(mirror_map *m);

/* The local rotations of the pose rot mirrored across the vertical plane
 * through facing `facing` (root included; in and out may not alias).
 * Translations: the caller reflects the root's. */
void mirror_pose(const mirror_map *m, double facing, const quat *rot, quat *out);

/* A world point reflected across the vertical plane through `origin` facing `facing`. */
vec3 mirror_point(vec3 p, vec3 origin, double facing);

/* Replaces the joints of one side's arm subtree — the descendants of
 * `side_root` (e.g. Shoulder_L) and itself — by the mirror image of the other
 * side's relative to their parent (the chest): local rotations mirrored
 * across the sagittal plane of the reference pose, where the mirror map was
 * measured, so the copy hangs from the chest as the other side does however
 * the body faces, leans or twists.  A symmetric two-handed reach from a
 * one-handed one.  rot: local rotations of one pose, changed in place. */
void mirror_copy_side(const mirror_map *m, int side_root, quat *rot);

#endif
