/* synth.h — the synthesis runtime: constraint IR plan → motion on the model
 * skeleton (D2.2.3 section 2.2, with the lessons of 3.3–3.6).
 *
 * A validate-then-run job.  synth_check resolves and checks everything the
 * run needs (the plan itself, joints in the model skeleton, a primitive set in
 * the model for every action) and reports every problem; synth_plan only runs
 * plans that pass it.
 *
 * Graph walk (Algorithm 2).  Actions are synthesised in order, each starting
 * where the previous one ended.  An action's primitives are the model's
 * primitives of its action name ("walk"; "pickRight" for pick with the right
 * hand, ...); the walk starts at a start primitive of that set (or, if the model
 * has none, at any primitive of it), follows the model's graph edges and ends
 * at an end primitive when the action is complete.
 *   - Trajectory actions (walk, carry): the hips' floor path is cut into steps
 *     of the model's median step length; for each step every successor the
 *     graph offers (standard step, turn step, sidestep, end step — end steps
 *     once the rest of the path fits one) gets an initial guess against the
 *     step constraint — the hips' floor point and facing at the step's end:
 *     the point a median step further along the path and the path's direction
 *     there (the path's end and end facing for the last step) — the options
 *     whose guess is within 8 (-ln p units) of the best are refined by LM and
 *     the cheapest is kept.  The last T = synth_options.window steps are then
 *     optimised together (chained positions and facings, analytic Jacobian,
 *     naturalness per step; the seams inside the window are left to the
 *     blending) with the path's end point and end facing.  A path shorter
 *     than a captured step (45 cm), and what the steps leave of a path's end
 *     (over 3 cm or 5 degrees), is stepped on the spot (turn.h).
 *   - Hand tasks (pick, place, insert, screw): a captured reach, a composed
 *     middle phase (grasp, push along the approach, screw turns) and a
 *     captured retrieve, from the model action whose reach serves the hand
 *     best — as captured, mirrored for the other hand (mirror.h) or made
 *     symmetric for both hands; candidates nearest by reach envelope are
 *     optimised and the one whose contact comes nearest the target wins.  The
 *     reach's contact label is optimised onto the hand's first target (a
 *     keyframe's time_s pulls it there through the temporal latent: residual
 *     in frames over SYNTH_SIGMA_TIME_FRAMES); the retrieve is optimised to
 *     bring the hips back to where the worker stood.  After the last action
 *     and the foot locking the hands follow IK tracks (track.h; joint limits;
 *     approach, targets at start_contact/contact/end_contact, smootherstep
 *     windows to and from the captured motion; a keyframe direction is an aim
 *     of the hand's bone).  Targets still missed by more than
 *     SYNTH_KEY_WARN_CM are warnings.  Attach/detach events get the frames of
 *     their labels.  compose.c documents the phases and the timing table.
 *   - transfer and look_at are composed over a held pose (both hands meet;
 *     neck and head aim, turning back over what follows); turn is stepping
 *     in place (turn.h); carry is the walk with the holding hands kept where
 *     the body held them, an object in both hands in front of the body
 *     during every action until it is placed.
 *   - sidestep: the same path following with the model's walk_sidestepLeft /
 *     walk_sidestepRight steps toward a point params.distance_cm to that side
 *     (or the hips path's end), the facing held on every step.
 *   - wait holds the last pose (a composed primitive "hold").
 *   Actions whose primitives the model lacks (walks, sidesteps, any reach)
 *   are refused by synth_check with "the model has no primitive for ACTION".
 *   The sidecar says per action what was captured and what composed
 *   ("composition"; primitives' origin and variant).
 *
 * Latent optimisation per primitive (equation (2)).  Residuals, all in cm or
 * cm-equivalents so one unit means the same everywhere:
 *   constraint    (achieved - target) / sigma: SYNTH_SIGMA_STEP_CM for step
 *                 targets, SYNTH_SIGMA_END_CM for the path's end, SYNTH_SIGMA_KEY_CM
 *                 for keyframes (looser: IK editing takes the rest, so the
 *                 latent need not leave the data's range for the last cm);
 *                 facing errors count SYNTH_FACING_CM_PER_RAD cm per radian;
 *   naturalness   the whitened residual L_c^-1 (s - mu_c) of the GMM component
 *                 c dominant at the initial guess, weight SYNTH_W_NATURAL: its
 *                 half squared norm is -ln N_c(s) up to a constant, so with
 *                 weight 1 the objective is eq. (2) with constraint errors
 *                 treated as Gaussian with the given sigmas;
 *   seam          continuity with the previous primitive: per joint the
 *                 difference of the local rotations at the join and of their
 *                 per-frame change (velocity), as quaternion differences scaled
 *                 by 2 x the joint's bone length (a rotation of angle a moves
 *                 the bone's end by about length x a), plus the hips' height;
 *                 sigmas SYNTH_SIGMA_SEAM_CM and SYNTH_SIGMA_SEAM_VEL_CM.
 * The initial guess is the best of a cluster-tree beam search (beam
 * candidates per level) and of seeded GMM samples; Levenberg–Marquardt (the
 * solver shim) then runs with every latent coordinate bounded to the GMM's
 * range (component means +- SYNTH_LATENT_BOUND_SD standard deviations).
 * Jacobians are analytic where the map is linear in s (the hips' floor
 * displacement of a step, the seam rotations and the naturalness term: the
 * back projection is linear in the spatial latent for a fixed warp); the seam
 * term, affine in s, reaches the solver compressed to nspatial residuals
 * (Cholesky factor of its normal matrix, same minimiser).  The facing's
 * gradient is the linear map times a numeric derivative over the few frame
 * parameters it depends on; keyframe joints use numeric differentiation.
 *
 * Facing is the body's (hips' and shoulders' left-right axis turned forward,
 * as training normalised it, so a primitive's first frame faces +Z in its own
 * frame); a step turns the state to the body facing of its last frame.
 *
 * Seams.  Each primitive is placed so that its first frame's hips floor point
 * is the previous primitive's last and its heading continues the previous
 * one; the shared join frame appears once, and the remaining pose and velocity
 * mismatch is removed by an offset that decays smoothly over
 * SYNTH_SEAM_BLEND_FRAMES, or longer where the mismatch is large, so that no
 * joint turns faster than SYNTH_SEAM_DEG_PER_FRAME for it (a forearm turned
 * over at the end of one action and not at the start of the next unwinds over
 * the reach, not in a third of a second); position and velocity continuous at
 * the join.
 *
 * Feet: after the last action footlock.h pins each foot where the
 * primitives' contact/liftoff labels say it is down (height and speed
 * detection on primitives without foot labels).  Output at the model's frame rate.  Deterministic:
 * the same plan, model and seed give the same motion and sidecar. */
#ifndef MC_SYNTH_H
#define MC_SYNTH_H

#include <stdint.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/ir.h"
#include "runtime/synth/model.h"
#include "runtime/synth/sidecar.h"

#define SYNTH_DEFAULT_SEED 1u
#define SYNTH_SIGMA_STEP_CM 4.0
#define SYNTH_SIGMA_END_CM 0.5
#define SYNTH_SIGMA_KEY_CM 2.0
#define SYNTH_SIGMA_TIME_FRAMES 0.25
#define SYNTH_FACING_CM_PER_RAD 60.0
#define SYNTH_W_NATURAL 1.0
#define SYNTH_SIGMA_SEAM_CM 4.0
#define SYNTH_SIGMA_SEAM_VEL_CM 1.0
#define SYNTH_LATENT_BOUND_SD 3.0
#define SYNTH_SEAM_BLEND_FRAMES 10
#define SYNTH_SEAM_DEG_PER_FRAME 6.0
#define SYNTH_SEAM_CM_PER_FRAME 3.0
/* keyframes missed by more than this after IK editing are reported as warnings */
#define SYNTH_KEY_WARN_CM 2.0

typedef struct {
    uint64_t seed;      /* SYNTH_DEFAULT_SEED */
    int beam;           /* cluster-tree candidates kept per level: 4 */
    int samples;        /* seeded GMM samples tried beside the tree: 8 */
    int window;         /* T, steps optimised together at a path's end: 3 */
    int max_iterations; /* Levenberg–Marquardt iterations per solve: 50 */
    int ik;             /* IK editing of keyframe residuals: 1 */
    int footlock;       /* foot locking: 1 */
} synth_options;

void synth_options_default(synth_options *o);

/* What the run measured (not written to the sidecar: timing is not deterministic). */
typedef struct {
    int nframes;
    int nprims;                 /* primitives decoded */
    double seconds;             /* the whole synthesis */
    double prim_seconds_mean;   /* the whole synthesis over the primitives decoded */
    double prim_seconds_max;    /* the slowest primitive: its search, optimisation and decoding */
    int solver_failures;        /* solves that fell back to the initial guess */
} synth_stats;

/* Resolves the plan's joints in the model skeleton and checks the plan and that
 * the model can synthesise every action.  Reports every error; 0 or -1. */
int synth_check(const motion_model *m, ir_plan *plan, diag_sink *d);

/* Runs a plan that passed synth_check (it is checked again).  *out receives a
 * fresh motion (model skeleton, model fps), *sc a fresh sidecar naming
 * model_file; stats may be NULL.  On failure both are empty.  0 or -1. */
int synth_plan(const motion_model *m, const char *model_file, ir_plan *plan, const synth_options *o, motion *out,
               sidecar *sc, synth_stats *stats, diag_sink *d);

#endif
