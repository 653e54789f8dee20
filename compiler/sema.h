/* sema.h — semantic analysis: a parsed plan against the scene knowledge base.
 *
 * sema_analyze resolves every noun phrase to a KB object or place, follows the
 * worker through the plan (where they stand and face, what each hand holds,
 * where every object is, which holes are taken) and turns each instruction
 * into steps with concrete geometry in the floor-plan frame (metres, z up);
 * lower.h turns the steps into the IR.  It reports, at the offending phrase:
 *
 *  - unknown names, with "did you mean" (edit distance over the scene's names,
 *    aliases, place names and "colour type" phrases); ambiguous phrases, with
 *    every candidate and its KB id;
 *  - impossible plans: placing, carrying, inserting what no hand holds, picking
 *    into a full hand, picking what is already held or cannot be grasped,
 *    one-hand picks of objects that need both hands, a tool that is not held
 *    or is no tool, no free hole or surface space, a scene header that names
 *    another scene;
 *  - notes for implicit walks: an instruction whose hand target is outside the
 *    reach envelope from where the worker stands first walks to the best place
 *    of the object (or of what it rests on): "walking to 'workbench' first";
 *  - warnings for hand targets still outside the envelope (naming the
 *    instruction), and for walks whose straight path crosses an obstacle.
 *
 * Noun phrases ("[the] [adjectives…] noun [identifier]") resolve, in order, by
 * exact name (the words joined by spaces, case-insensitive), place name,
 * alias, then type: objects whose type, name or alias is the noun and whose
 * colour or name words match every other word; relative adjectives (small,
 * large, big, little, light, heavy and their -er/-est forms) then keep the
 * extreme candidate by bounding-box volume or mass.  A quoted name is matched
 * exactly (object, then place).  "it" and "them" are what the hands hold: "it"
 * one object, "them" one or two (place and carry handle each).
 *
 * The two-hand rule: an object needs both hands when its mass exceeds
 * SEMA_ONE_HAND_MAX_KG (what one hand may lift repeatedly at work) or its
 * longest horizontal edge exceeds SEMA_ONE_HAND_MAX_SPAN_M (too wide to hold in
 * one hand against the body); an object with only a two-hand grip also takes
 * both.  Without "with … hand", picks use both hands for such objects, else
 * the free right hand, else the free left hand.
 *
 * Picking takes along everything resting on the object (a bin's parts).
 * Placing puts the object upright on the target's first surface at the free
 * spot nearest the worker (2 cm grid, keeping clear of what already stands
 * there); inserting and screwing use the target's first free hole (insert
 * prefers plain holes and sockets, screw needs a threaded hole), seating the
 * part along the hole axis up to its depth.
 *
 * Error recovery: after an instruction fails, the phrases and objects it would
 * have changed are marked uncertain, so the next instructions do not report
 * the same fault again ("no hand holds it" after a failed pick). */
#ifndef MC_SEMA_H
#define MC_SEMA_H

#include <stddef.h>

#include "grammar/ast.h"
#include "kb/kb.h"
#include "runtime/core/diag.h"
#include "runtime/core/geom.h"
#include "runtime/core/reach.h"
#include "runtime/synth/ir.h"

#define SEMA_ONE_HAND_MAX_KG 5.0
#define SEMA_ONE_HAND_MAX_SPAN_M 0.45
#define SEMA_MAX_VIA 16
#define SEMA_MAX_PATH (SEMA_MAX_VIA + 2)
#define SEMA_MAX_KEYS 4
#define SEMA_MAX_EVENTS 4

/* Defaults of the composed actions' geometry. */
#define SEMA_TURN_DEFAULT_DEG 90.0     /* "turn left" without an angle */
#define SEMA_SIDESTEP_MAX_M 2.0        /* longer side steps are walks */
#define SEMA_TRANSFER_FORWARD_M 0.35   /* hands meet this far in front of the body… */
#define SEMA_TRANSFER_HEIGHT_M 1.0     /* …at this height */
#define SEMA_BODY_RADIUS_M 0.15        /* obstacles are widened by this for walks */

typedef struct {
    kb_hand hand;        /* KB_HAND_LEFT or KB_HAND_RIGHT */
    const char *label;   /* IR_LABEL_START_CONTACT or IR_LABEL_CONTACT */
    vec3 position;       /* floor plan */
    int has_approach;
    vec3 approach;       /* floor plan, unit: the hand moves along it into the target */
} sema_keyframe;

typedef struct {
    ir_event_kind kind;
    const char *label;
    kb_hand hand;        /* KB_HAND_LEFT or KB_HAND_RIGHT */
    int object;          /* index into sema_plan.objects */
} sema_event;

/* One elementary action.  Indices refer to sema_plan.objects (-1 = none). */
typedef struct {
    ir_action_kind kind;
    ir_hand hand;
    const ast_instr *instr; /* the instruction carried out (for an implicit walk:
                               the one that needed it); points into the AST */
    int implicit;           /* an implicit walk */
    int object, target, tool;
    vec3 path[SEMA_MAX_PATH]; /* walk/carry/sidestep/turn: floor points (z = 0),
                                 path[0] = where the step starts */
    int npath;
    int has_end_facing;
    double end_facing_deg;  /* floor-plan degrees (CCW from +x) */
    sema_keyframe keys[SEMA_MAX_KEYS];
    int nkeys;
    sema_event events[SEMA_MAX_EVENTS];
    int nevents;
    double angle_deg;       /* turn: positive = left */
    double distance_m;      /* sidestep */
    ir_side direction;      /* sidestep */
    double duration_s;      /* wait */
    double turns;           /* screw; 0 = not given (the runtime's default) */
    int has_look_at;
    vec3 look_at;           /* look_at: floor plan */
} sema_step;

typedef struct {
    kb_scene scene;
    kb_object *objects;     /* the scene's objects as they stand at the start */
    size_t nobjects;
    sema_step *steps;
    size_t nsteps, steps_cap;
} sema_plan;

typedef struct {
    /* Where the hands reach: reach_envelope_default() until a model supplies
     * its own (validated with reach_envelope_invalid). */
    reach_envelope envelope;
    /* The parser dropped instructions (syntax errors): what the hands hold is
     * uncertain from the start, so errors that depend on it are not reported. */
    int incomplete;
} sema_options;

/* Default options (the default skeleton's envelope). */
sema_options sema_options_default(void);

/* Analyses a parsed plan against an open KB.  Every problem is reported to d;
 * returns 0 when no error was reported, else -1.  *out holds the steps of every
 * instruction that was understood (its instr pointers point into ast, which
 * must outlive it); free it with sema_plan_free. */
int sema_analyze(const ast_plan *ast, kb *k, const sema_options *opt, sema_plan *out, diag_sink *d);
void sema_plan_free(sema_plan *p);

/* An instruction as written, whitespace runs as single spaces, optionally
 * without its closing '.'; shortened with "..." to fit size (>= 4). */
const char *sema_instruction_text(const ast_plan *ast, const ast_instr *in, int with_period, char *buf, size_t size);

#endif
