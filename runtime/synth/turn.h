/* turn.h — a procedural turn in place (stepping on the spot).
 *
 * The capture has no step-in-place turn, so "turn left 90°" is composed from
 * a standing pose.  The turn is split into n = ceil(|angle| / max_step_deg)
 * equal steps of delta = angle / n, each lasting step_s.  In a step the foot
 * on the side of the turn (the left for a positive, counter-clockwise angle)
 * swings first, then the other foot follows; each swing takes 45% of the
 * step, centred on its half, the rest is double support.  A swinging foot
 * moves from its placement to that placement rotated by delta about the
 * vertical axis through the hips' floor point, along that arc with a
 * smootherstep progress, lifted by lift_cm * 64 s^3 (1-s)^3 (peak lift_cm at
 * mid swing, zero velocity and acceleration at lift-off and landing); its
 * orientation turns with it.  The stance foot keeps its placement, within
 * the IK's precision (under 0.05 cm on the Bandai-Namco stance).
 *
 * The whole body above the legs (the root's transform) turns about the same
 * axis.  Its yaw, in units of delta, is a piecewise quintic through the step
 * boundaries: constant speed (one delta per step) on the inner steps, eased
 * from and to rest on the first and last (zero velocity and acceleration
 * there; a single step is a smootherstep), so it is C2 over the whole turn
 * and never stops between steps.  Spine and Chest (half each) turn the
 * upper body along the same profile run faster so that it ends 0.1 s before
 * the hips': the shoulders lead while turning (with the defaults at most
 * about 7° for 30°, 10° for 90°, 12° for 180°, largest towards the end) and
 * are back in line at rest (no lead for turns shorter than 0.2 s).
 *
 * Legs are solved per frame by ik_solve_pose (chain UpperLeg, LowerLeg, Foot
 * of each side, foot position and orientation targets, the rig's joint
 * limits) starting from — and regularised towards — the start pose's leg
 * rotations, so each frame's legs depend only on that frame's targets: the
 * first and last frames reproduce the start pose (the last rotated by exactly
 * angle about the hips' axis) and the motion has no path-dependent drift.
 * Rotations keep the quaternion hemisphere of the previous frame. */
#ifndef MC_TURN_H
#define MC_TURN_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/ik.h"

typedef struct {
    double max_step_deg; /* largest turn per step, (0, 90]; default 45 */
    double step_s;       /* duration of one step (both feet), seconds, > 0; default 0.5 */
    double lift_cm;      /* swing foot clearance, [0, 30]; default 5 */
} turn_options;

void turn_options_default(turn_options *o);

/* Frames a turn by angle_rad at fps has: round(n * step_s * fps) + 1, at
 * least 2 (frame 0 is the start pose; a turn by 0 holds it for 2 frames).
 * o may be NULL (defaults).  -1 for a non-finite angle, fps <= 0, invalid
 * options or more than a million frames. */
int turn_nframes(double angle_rad, double fps, const turn_options *o);

/* Composes the turn into out (caller-owned: exactly turn_nframes() frames of
 * rig->skel's joints; out->fps is set).  trans0/rot0 hold the start pose's
 * local translations and rotations (the root's are global).  contact_left and
 * contact_right (each may be NULL, nframes entries) receive 1 on the frames
 * where that foot is planted.  The skeleton needs Hips and the Bandai-Namco
 * legs (UpperLeg_X, LowerLeg_X, Foot_X); Spine and Chest are optional.
 * Returns 0, or -1 with a diagnostic (invalid input, checked before out is
 * written; an IK failure, which leaves out partly written). */
int turn_compose(const ik_rig *rig, const vec3 *trans0, const quat *rot0, double angle_rad, double fps,
                 const turn_options *o, motion *out, unsigned char *contact_left, unsigned char *contact_right,
                 diag_sink *d);

#endif
