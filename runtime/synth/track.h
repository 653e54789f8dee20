/* track.h — effector tracks: where a hand or the head must be, frame by frame.
 *
 * Composed actions say what an effector does as segments on the output
 * timeline: hold a point (a grasp), move along a line (an approach, a push
 * into a hole), keep a place relative to the body (a carried object), look at
 * a point (the head).  Between segments the effector either returns to the
 * free motion — the synthesised primitives — through smootherstep windows
 * (blend_out after a segment, blend_in before the next), or, when the gap
 * is no longer than those two windows together, goes straight from the one
 * segment's target to the next one's (smootherstep in target space: zero
 * velocity and acceleration change at both ends).  track_targets turns a
 * set of tracks into the per-frame IK targets of ik_edit_frames. */
#ifndef MC_TRACK_H
#define MC_TRACK_H

#include "runtime/core/diag.h"
#include "runtime/synth/ik.h"

typedef enum {
    TRACK_POINT, /* a: a world point */
    TRACK_LINE,  /* a to b, eased over the segment's frames */
    TRACK_BODY,  /* a: offset in the body frame (x left, y up from the floor point, z forward) */
    TRACK_AIM    /* a: the world point the track's axis looks at */
} track_kind;

typedef struct {
    int first, last; /* output frames, inclusive */
    track_kind kind;
    vec3 a, b;
    int has_direction;
    vec3 direction;  /* unit, global: where the track's axis points (a hand's wrist to fingers) */
    int blend_in, blend_out;
    int guide;       /* a way between targets, not a target: its frames need not land exactly */
} track_seg;

typedef struct {
    int joint;
    ik_chain chain;  /* the joints the IK may move */
    int top;         /* the chain's topmost joint: only it and joints below move this track's target */
    vec3 axis;       /* the joint's local axis for TRACK_AIM and directions */
    track_seg *segs; /* in frame order, not overlapping */
    int nsegs, cap;
} track;

/* The body frame of a pose: hips floor point and facing (radians, ir.h's convention). */
typedef struct {
    vec3 origin;
    double facing;
} track_body;
typedef track_body (*track_body_fn)(const void *user, const vec3 *gpos, const quat *grot);

typedef struct {
    track *tracks;
    int ntracks;
    track_body_fn body;
    const void *body_user;
} track_set;

/* Appends a segment after the track's last one (first > previous last); -1 otherwise or out of memory. */
int track_add(track *t, const track_seg *seg, diag_sink *d);
/* The track's last segment, or NULL. */
track_seg *track_last(track *t);
void track_free(track *t);

/* The frames the set touches (windows included); *last < *first when none. */
void track_span(const track_set *s, int *first, int *last);

/* ik_frame_targets_fn over a track_set (user): one target per track with
 * weight on frame f; *full when a segment other than a carried pose (BODY)
 * or a guide covers f (the frames whose targets must be met exactly). */
int track_targets(void *user, int f, const vec3 *gpos, const quat *grot, ik_chain *chain, ik_target *targets,
                  int *full, diag_sink *d);

#endif
