/* retarget.h — resampling and retargeting of motions.
 *
 * Retargeting transfers global joint rotations through a joint-name map, after
 * aligning the two rest poses bone by bone (so a Maya-style rest pose with bones
 * along local X and a T-pose map onto each other), and scales the root
 * translation by the ratio of leg lengths. */
#ifndef MC_RETARGET_H
#define MC_RETARGET_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

typedef struct {
    int count;
    char (*src)[SKEL_NAME_MAX];
    char (*dst)[SKEL_NAME_MAX];
} joint_map;

/* Text format: one "SOURCE_JOINT TARGET_JOINT" pair per line, '#' comments. */
int joint_map_read_file(const char *path, joint_map *map, diag_sink *d);
int joint_map_parse(const char *name, const char *text, joint_map *map, diag_sink *d);
void joint_map_free(joint_map *map);

/* Resamples to fps (slerp for rotations, linear for translations). */
int motion_resample(const motion *in, double fps, motion *out);

/* Retargets src (skeleton + motion) onto dst_skel.  Every map entry must name
 * joints of both skeletons; the result has dst_skel's joints and src's frames. */
int retarget_motion(const skeleton *src_skel, const motion *src, const skeleton *dst_skel,
                    const joint_map *map, motion *out, diag_sink *d);

#endif
