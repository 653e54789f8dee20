/* sidecar.h — OUT.json, what `motionc synth` says about the motion it wrote.
 *
 * Beside every synthesised OUT.bvh the runtime writes OUT.json: which frames
 * each elementary action occupies and where it came from, the primitives it
 * was made of, its keyframe labels and attach/detach events with their frames,
 * and for every constraint of the IR the target, the value the motion achieves
 * and the error.  `motionc eval/render/diff` read it back.  jansson is used
 * only inside sidecar.c (and ir.c).
 *
 * Units: positions cm in BVH/model space (Y up), angles degrees (facing about
 * +Y from +Z toward +X, as in ir.h), frames are 0-based BVH frame indices at
 * the model's fps; frame ranges are inclusive [first, last].
 *
 * ---------------------------------------------------------------- JSON format
 * {
 *   "format": "motionc-sidecar",          exactly this
 *   "version": 1,
 *   "ir": "plan.json",                    the IR file (or "" when built in code)
 *   "model": {"file": "default.model", "fps": 30, "joints": 23},
 *   "seed": 1,
 *   "frames": 412,                        frames in the BVH
 *   "actions": [
 *     {
 *       "index": 0,                       the IR action index
 *       "action": "walk", "hand": "none",
 *       "source": {"file": "cell.wi", "line": 1, "column": 1, "text": "walk to the rack."},
 *                                         present when the IR had one
 *       "composition": "reach/retrieve pickRight mirrored to the left hand; IK ...",
 *                                         present when parts were composed: what was
 *                                         captured, what was built and how
 *       "frames": [0, 180],
 *       "primitives": [
 *         {"name": "walk_beginLeftStance", "frames": [0, 24], "origin": "captured",
 *          "variant": "mirrored",         optional: "mirrored" (the other hand's
 *                                         primitive in a mirror) | "symmetric" (one
 *                                         arm's motion mirrored onto the other)
 *          "loglik": -12.5}               origin: "captured" (decoded from the
 *                                         model) | "composed" (built procedurally:
 *                                         holds, pushes, turns; loglik 0);
 *                                         loglik: the GMM log density of its latent
 *       ],
 *       "labels": [{"label": "contact", "frame": 40}],
 *       "events": [{"event": "attach", "label": "contact", "joint": "Hand_R",
 *                   "object": "11", "frame": 40}]      "object" optional
 *       "constraints": [
 *         {"index": 0, "type": "trajectory", "joint": "Hips", "frame": 180,
 *          "target": [115.8, null, 210],  null: unconstrained component
 *          "achieved": [115.2, 91.3, 209.1],
 *          "error_cm": 1.1,               distance over the constrained components
 *          "target_facing_deg": 90, "achieved_facing_deg": 87.5,
 *          "facing_error_deg": 2.5},      the three facing members only with an end facing
 *         {"index": 1, "type": "keyframe", "joint": "Hand_R", "label": "contact",
 *          "frame": 40, "target": [...], "achieved": [...], "error_cm": 0.4}
 *       ]
 *     }
 *   ]
 * }
 * An action's frames follow the previous action's; a primitive's range
 * starts at the join frame it shares with the previous primitive (the two are
 * one instant), so consecutive primitive ranges overlap by one frame.
 * Trajectory constraints report the hips' floor point at the action's last
 * frame against the path's last point; keyframes the joint at the label's frame.
 * Members appear in the order shown, 2-space indentation; numbers are rounded
 * to 1e-3 (so the same motion gives the same bytes).  No timing goes into the
 * file: it would break byte-identical reruns. */
#ifndef MC_SIDECAR_H
#define MC_SIDECAR_H

#include <stddef.h>
#include <stdint.h>

#include "runtime/core/diag.h"
#include "runtime/core/geom.h"
#include "runtime/synth/ir.h"

#define SIDECAR_FORMAT_NAME "motionc-sidecar"
#define SIDECAR_VERSION 1
#define SIDECAR_NAME_MAX 64
#define SIDECAR_MAX_FILE_BYTES (64u << 20)

typedef enum { SIDECAR_CAPTURED, SIDECAR_COMPOSED } sidecar_origin;

typedef struct {
    char name[SIDECAR_NAME_MAX]; /* model primitive, e.g. "walk_leftStance" */
    int first, last;
    sidecar_origin origin;
    char variant[16];            /* "" as captured, "mirrored", "symmetric" */
    double loglik;
} sidecar_prim;

typedef struct {
    char label[SIDECAR_NAME_MAX];
    int frame;
} sidecar_label;

typedef struct {
    ir_event_kind kind;
    char label[SIDECAR_NAME_MAX];
    char joint[SIDECAR_NAME_MAX];
    char *object; /* NULL when absent */
    int frame;
} sidecar_event;

typedef struct {
    int index; /* within the IR action's constraints */
    ir_constraint_kind kind;
    char joint[SIDECAR_NAME_MAX];
    char label[SIDECAR_NAME_MAX]; /* keyframes; "" for trajectories */
    int frame;
    vec3 target;
    unsigned mask; /* IR_AXIS_* of the constrained target components */
    vec3 achieved;
    double error_cm;
    int has_facing;
    double target_facing_deg, achieved_facing_deg, facing_error_deg;
} sidecar_constraint;

typedef struct {
    int index;
    ir_action_kind kind;
    ir_hand hand;
    int has_source;
    char *source_file, *source_text; /* NULL when absent */
    char *composition;               /* how a composed action was made; NULL for captured ones */
    int source_line, source_col;
    int first, last;
    sidecar_prim *prims;
    size_t nprims, prims_cap;
    sidecar_label *labels;
    size_t nlabels, labels_cap;
    sidecar_event *events;
    size_t nevents, events_cap;
    sidecar_constraint *constraints;
    size_t nconstraints, constraints_cap;
} sidecar_action;

typedef struct {
    char *ir_name;    /* never NULL after init ("" when unknown) */
    char *model_file; /* never NULL after init */
    double fps;
    int njoints;
    uint64_t seed;
    int nframes;
    sidecar_action *actions;
    size_t nactions, actions_cap;
} sidecar;

void sidecar_init(sidecar *s);
void sidecar_free(sidecar *s);
/* Setters copy strings; every function returns NULL / -1 only on allocation failure. */
int sidecar_set_names(sidecar *s, const char *ir_name, const char *model_file);
/* A new action filled from the IR action (index, kind, hand, source). */
sidecar_action *sidecar_add_action(sidecar *s, int index, const ir_action *a);
sidecar_prim *sidecar_add_prim(sidecar_action *a, const char *name, int first, int last, sidecar_origin origin,
                               double loglik);
sidecar_label *sidecar_add_label(sidecar_action *a, const char *label, int frame);
sidecar_event *sidecar_add_event(sidecar_action *a, ir_event_kind kind, const char *label, const char *joint,
                                 const char *object, int frame);
sidecar_constraint *sidecar_add_constraint(sidecar_action *a);
/* Appends "; text" (or text) to the action's composition. */
int sidecar_add_composition(sidecar_action *a, const char *text);

/* Writes the format above; "-" = stdout, otherwise atomically.  0 or -1. */
int sidecar_write_file(const sidecar *s, const char *path, diag_sink *d);
/* The text sidecar_write_file writes (malloc'd, NUL-terminated), or NULL. */
char *sidecar_dumps(const sidecar *s);
/* Reads a sidecar; syntax errors name the file, line and column, structural
 * ones the file and the JSON path ("out.json: error: actions[0]: "frames":
 * expected [first, last]").  On failure *out is empty (zeroed). */
int sidecar_parse(const char *name, const char *text, size_t len, sidecar *out, diag_sink *d);
int sidecar_read_file(const char *path, sidecar *out, diag_sink *d);

/* The sidecar's action covering a frame, or NULL. */
const sidecar_action *sidecar_action_at(const sidecar *s, int frame);

#endif
