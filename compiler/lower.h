/* lower.h — the analysed plan (sema.h) as IR (runtime/synth/ir.h).
 *
 * Every step becomes one elementary action carrying its instruction's source
 * (file, line, column, text):
 *   walk, carry, sidestep, turn -> a trajectory on Hips through the floor
 *       points (floor plan metres -> model cm, Y up: (x, z, -y) * 100) with the
 *       end facing (floor-plan degrees CCW from +x -> model degrees about +Y
 *       from +Z: + 90, normalised to (-180, 180]); turns keep their angle,
 *       side steps their direction and distance;
 *   pick, place, insert, screw, transfer -> keyframe constraints on Hand_L /
 *       Hand_R at the grasp points, surface spots and holes (with the approach
 *       direction), and attach/detach events at the keyframe labels;
 *   look_at -> the point looked at; wait -> its duration; screw -> its turns.
 * Objects are referred to by KB id (as text) and name.  The result is
 * checked with ir_validate. */
#ifndef MC_LOWER_H
#define MC_LOWER_H

#include "compiler/sema.h"
#include "grammar/ast.h"
#include "runtime/core/diag.h"
#include "runtime/synth/ir.h"

/* Builds *out (initialised here; free with ir_free, also on failure).  0 or -1. */
int lower_plan(const sema_plan *sp, const ast_plan *ast, ir_plan *out, diag_sink *d);

#endif
