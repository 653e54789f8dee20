/* turn.h — a procedural turn and short move on the spot (stepping).
 *
 * The capture has no step-in-place turn, and its shortest walk step is about
 * 30 cm, so "turn left 90°" or "step 20 cm to the left" is composed from a
 * standing pose.  The motion — a turn by angle about the vertical through the
 * hips' floor point and a floor displacement (dx, dz) of that point — is
 * split into n = max(ceil(|angle| / max_step_deg), ceil(|(dx, dz)| /
 * max_step_cm)) equal steps (at least one unless both are 0).  Each lasts
 * step_s, or |(dx, dz)| / n / (25 cm/s) if that is longer, so that a moving
 * step swings the feet no harder than a captured walk does (one step of
 * 20 cm takes 0.8 s).  Step k + 1 takes the body's floor transform after
 * step k, turns it by delta = angle / n about the hips' vertical axis where
 * step k left them and shifts it by (dx, dz) / n: after p steps (p
 * fractional in between) a point x is at pivot + p (dx, 0, dz) / n +
 * R(p delta) (x - pivot).
 *
 * In a step the leading foot swings first, then the other foot follows; each
 * swing takes 45% of the step, centred on its half, the rest is double
 * support.  The leading foot is the one on the side of the move when it goes
 * sideways (in the start pose's frame) by 2 cm or more, so that the legs
 * never cross; otherwise the one on the side of the turn (the left for a
 * positive, counter-clockwise angle); a move straight forward or back
 * without a turn leads with the left, as a turn by 0 would.  A swinging foot
 * moves from its placement after k steps to the one after k + 1 along the
 * floor transform's path with a smootherstep progress, lifted by
 * lift_cm * 64 s^3 (1-s)^3 (peak lift_cm at mid swing, zero velocity and
 * acceleration at lift-off and landing); its orientation turns with it.  The
 * stance foot keeps its placement, within the IK's precision (under 0.05 cm
 * on the Bandai-Namco stance).
 *
 * The whole body above the legs (the root's transform) follows the floor
 * transform; its progress, in steps, is a piecewise quintic through the step
 * boundaries: constant speed (one step per step) on the inner steps, eased
 * from and to rest on the first and last (zero velocity and acceleration
 * there; a single step is a smootherstep), so it is C2 over the whole motion
 * and never stops between steps.  The hips lower where the spread feet would
 * otherwise stretch a leg more than 0.1 cm past its start length (hip to
 * ankle): on each step by the least peak, times a shape that eases in over
 * the first 30% of the step and out over the last (smootherstep, so C2, and
 * 0 at the step boundaries, where the feet are together), that covers every
 * frame — a few mm on a turn, about 2 cm on a 20 cm step, 3.2 cm on 22.5 cm.
 * Spine and Chest (half each) turn the upper body along the same profile run
 * faster so that it ends 0.1 s before the hips': the shoulders lead while
 * turning (with the defaults at most about 7° for 30°, 10° for 90°, 12° for
 * 180°, largest towards the end) and are back in line at rest (no lead for
 * turns shorter than 0.2 s, nor on a move without a turn).
 *
 * Legs are solved per frame by ik_solve_pose (chain UpperLeg, LowerLeg, Foot
 * of each side, foot position and orientation targets, the rig's joint
 * limits) starting from — and regularised towards — the start pose's leg
 * rotations, so each frame's legs depend only on that frame's targets: the
 * first and last frames reproduce the start pose (the last turned by exactly
 * angle about the hips' axis, then shifted by (dx, dz)) and the motion has
 * no path-dependent drift.  Rotations keep the quaternion hemisphere of the
 * previous frame. */
#ifndef MC_TURN_H
#define MC_TURN_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/ik.h"

typedef struct {
    double max_step_deg; /* largest turn per step, (0, 90]; default 45 */
    double step_s;       /* duration of one step (both feet), seconds, > 0; default 0.5 */
    double lift_cm;      /* swing foot clearance, [0, 30]; default 5 */
    double max_step_cm;  /* largest floor shift per step, (0, 50]; default 25 */
} turn_options;

void turn_options_default(turn_options *o);

/* Frames a turn by angle_rad at fps has: round(n * step_s * fps) + 1, at
 * least 2 (frame 0 is the start pose; a turn by 0 holds it for 2 frames).
 * o may be NULL (defaults).  -1 for a non-finite angle, fps <= 0, invalid
 * options or more than a million frames. */
int turn_nframes(double angle_rad, double fps, const turn_options *o);

/* Frames of a turn by angle_rad with a floor displacement (dx, dz), cm in
 * model space (Y up), of the hips' floor point: round(n * T * fps) + 1, at
 * least 2, with n the steps above and T = max(step_s, |(dx, dz)| / n /
 * (25 cm/s)).  -1 as turn_nframes, or for a non-finite dx or dz.
 * turn_nframes(a, ...) is turn_move_nframes(a, 0, 0, ...). */
int turn_move_nframes(double angle_rad, double dx, double dz, double fps, const turn_options *o);

/* Composes the turn into out (caller-owned: exactly turn_nframes() frames of
 * rig->skel's joints; out->fps is set).  trans0/rot0 hold the start pose's
 * local translations and rotations (the root's are global).  contact_left and
 * contact_right (each may be NULL, nframes entries) receive 1 on the frames
 * where that foot is planted.  The skeleton needs Hips and the Bandai-Namco
 * legs (UpperLeg_X, LowerLeg_X, Foot_X); Spine and Chest are optional.
 * Returns 0, or -1 with a diagnostic (invalid input, checked before out is
 * written; an IK failure or a step too long for the legs' reach, which leave
 * out partly written). */
int turn_compose(const ik_rig *rig, const vec3 *trans0, const quat *rot0, double angle_rad, double fps,
                 const turn_options *o, motion *out, unsigned char *contact_left, unsigned char *contact_right,
                 diag_sink *d);

/* As turn_compose, with the hips' floor point also moving by (dx, dz) over
 * the motion (out has turn_move_nframes() frames); turn_compose is this with
 * dx = dz = 0.  The last frame is the start pose turned by angle_rad about
 * the hips' vertical axis, then shifted by (dx, dz). */
int turn_compose_move(const ik_rig *rig, const vec3 *trans0, const quat *rot0, double angle_rad, double dx, double dz,
                      double fps, const turn_options *o, motion *out, unsigned char *contact_left,
                      unsigned char *contact_right, diag_sink *d);

#endif
