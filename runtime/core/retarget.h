/* retarget.h — resampling and retargeting of motions.
 *
 * Retargeting transfers global joint rotations through a joint-name map:
 *     G_dst(t) = G_src(t) * A_j,   A_j = G_src_ref^-1 * G_dst_ref,
 * i.e. the world-space rotation that takes a source bone from its reference
 * pose to frame t takes the mapped target bone from its reference pose to
 * frame t.  Both reference poses are the same physical pose:
 *   - source: its rest pose, which must be a standing pose (ASF rest, CMU BVH
 *     T-pose; checked, so a Maya-style rest such as Bandai-Namco's is refused);
 *   - target: a pose of the target (its rest pose, or frame 0 of a target
 *     motion) re-posed top-down to match the source: each mapped target joint
 *     turns by the rotation that best aligns (Horn's least squares) its
 *     directions to its nearest mapped descendants with the source's.
 *     Zero-length links (CMU's zero-offset joints) are looked through; a
 *     branching joint whose source branches leave in one direction (ASF: neck
 *     and clavicles start at the thorax's end) also uses the next level.
 *     Branching joints (pelvis: spine + both hips) are thus fully determined
 *     and world facing carries over; chain joints (one direction) get the
 *     shortest swing, which keeps the twist the target pose had about the bone.
 *     Joint orients baked into the rotation channels (Maya-style skeletons,
 *     whose rest pose says nothing about twist) are only known from target
 *     data, hence retarget_motion_ref: with it the output's local rotations
 *     follow the target data's own conventions and can be mixed with it.
 * Unmapped target joints keep their reference local rotation (they follow their
 * parent).  The target joint mapped to the source root takes the root path,
 * scaled by the ratio of leg lengths (root height over the lowest foot joint in
 * the reference pose, legs straight); then the whole path is shifted up or
 * down so that the target's lowest foot point over the clip is as high as the
 * target's feet are in the reference frame (0 for the rest pose): whatever the
 * proportions, the feet neither sink nor float.  Foot joints are the mapped
 * joints in the lowest quarter of the legs in the source rest pose. */
#ifndef MC_RETARGET_H
#define MC_RETARGET_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

#define JOINT_MAP_MAX_BYTES ((size_t)1 << 20)

typedef struct {
    int count;
    char (*src)[SKEL_NAME_MAX];
    char (*dst)[SKEL_NAME_MAX];
    int *line;  /* [count] line of each pair in the map text, for diagnostics */
    char *name; /* the map text's name (file) used in diagnostics */
    int nhinges;
    char (*hinge)[SKEL_NAME_MAX]; /* [nhinges] target joints declared hinges */
    int *hinge_line;              /* [nhinges] their lines */
} joint_map;

/* Text format: one "SOURCE_JOINT TARGET_JOINT" pair per line, '#' starts a
 * comment, blank lines are ignored.  Each joint appears at most once per side.
 * A line "hinge: T1 T2 ..." declares target joints hinges (elbows, knees):
 * each must be mapped, below a mapped joint whose bone ends at it alone.  A
 * hinge's limb is rolled about its bones until it bends about the axis the
 * source bends it about, and when the hinge's bone ends at a joint with none
 * mapped below it (a hand), that joint's roll moves into the hinge's bone
 * (forearms turn, wrists do not); see retarget.c.
 * On failure the map is left empty (joint_map_free on it is harmless). */
int joint_map_read_file(const char *path, joint_map *map, diag_sink *d);
int joint_map_parse(const char *name, const char *text, joint_map *map, diag_sink *d);
void joint_map_free(joint_map *map);

/* Resamples to fps (slerp for rotations, linear for translations): frame i is
 * at time i / fps, frame count floor(duration * fps) + 1; frames at times the
 * input has are copied exactly.  Rates are compared to 10 ppm, the precision
 * of BVH frame times (0.0333333 s is 30 fps).  Deterministic.  -1 for a bad
 * rate, more than 10^7 frames, or on allocation failure. */
int motion_resample(const motion *in, double fps, motion *out);

/* Retargets src (skeleton + motion) onto dst_skel, using dst_skel's rest pose
 * as the target's reference (right for skeletons whose rotations are relative
 * to their rest pose; see retarget_motion_ref otherwise).  Every map entry must
 * name joints of both skeletons, map the source root, and respect both
 * hierarchies; the result has dst_skel's joints and src's frames and rate. */
int retarget_motion(const skeleton *src_skel, const motion *src, const skeleton *dst_skel,
                    const joint_map *map, motion *out, diag_sink *d);
/* The same with the target's reference taken from frame 0 of dst_ref, a motion
 * of dst_skel (best a standing frame, e.g. of the BVH dst_skel was read from). */
int retarget_motion_ref(const skeleton *src_skel, const motion *src, const skeleton *dst_skel,
                        const motion *dst_ref, const joint_map *map, motion *out, diag_sink *d);

#endif
