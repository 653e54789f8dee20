/* skeleton.h — skeletons, motions and forward kinematics.
 *
 * Joints are stored parents before children (joint 0 is the root), as in the
 * file they came from.  A motion stores, per frame and joint, the local
 * translation (the rest offset for joints without position channels) and the
 * local rotation as a unit quaternion.  Units are whatever the source used
 * (skeleton.unit_cm says how many centimetres one unit is); the up axis is Y. */
#ifndef MC_SKELETON_H
#define MC_SKELETON_H

#include <stddef.h>

#include "runtime/core/geom.h"

#define SKEL_NAME_MAX 64
#define SKEL_MAX_JOINTS 512
#define SKEL_MAX_DEPTH 64

typedef enum { CHAN_XPOS, CHAN_YPOS, CHAN_ZPOS, CHAN_XROT, CHAN_YROT, CHAN_ZROT } skel_channel;

typedef struct {
    char name[SKEL_NAME_MAX];
    int parent;                 /* -1 for the root; always < own index */
    vec3 offset;                /* rest offset from the parent */
    int nchannels;              /* 0..6, any order */
    unsigned char channels[6];  /* skel_channel values, in file order */
    int has_end_site;
    vec3 end_site;              /* End Site offset, when has_end_site */
} skel_joint;

typedef struct {
    int njoints;
    skel_joint *joints;
    double unit_cm; /* centimetres per unit (1 for Bandai-Namco BVH) */
} skeleton;

typedef struct {
    int nframes, njoints;
    double fps;
    vec3 *trans; /* [nframes * njoints] local translation */
    quat *rot;   /* [nframes * njoints] local rotation */
} motion;

/* ---- skeleton */
int skel_init(skeleton *s, int njoints);      /* zeroed joints; -1 on allocation failure */
void skel_free(skeleton *s);
int skel_copy(skeleton *dst, const skeleton *src);
int skel_find(const skeleton *s, const char *name); /* index or -1 */
int skel_channel_count(const skeleton *s);          /* values per BVH frame */
/* The Euler order of a joint's rotation channels, completed with the axes it
 * lacks when it has only 1 or 2 (so Euler conversions work); ZXY with none. */
euler_order skel_rotation_order(const skel_joint *j);

/* ---- motion */
int motion_init(motion *m, int nframes, int njoints, double fps); /* identity rotations, zero trans */
void motion_free(motion *m);
int motion_copy(motion *dst, const motion *src);
static inline vec3 *motion_trans(const motion *m, int frame) { return m->trans + (size_t)frame * m->njoints; }
static inline quat *motion_rot(const motion *m, int frame) { return m->rot + (size_t)frame * m->njoints; }
/* Sets every frame's translation of joints without position channels to their rest offset. */
void motion_apply_rest_offsets(motion *m, const skeleton *s);

/* ---- forward kinematics (caller-owned buffers of njoints entries; either output may be NULL) */
void fk_pose(const skeleton *s, const vec3 *trans, const quat *rot, vec3 *gpos, quat *grot);
void fk_frame(const skeleton *s, const motion *m, int frame, vec3 *gpos, quat *grot);
/* Global positions for frames [first, first+count): gpos holds count * njoints entries. */
void fk_range(const skeleton *s, const motion *m, int first, int count, vec3 *gpos);
/* Global position of a joint's End Site (or the joint itself without one). */
vec3 fk_end_site(const skeleton *s, int joint, const vec3 *gpos, const quat *grot);

#endif
