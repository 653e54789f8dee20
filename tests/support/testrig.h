/* testrig.h — a real Bandai-Namco clip with an IK rig on its first frame (a
 * relaxed stance), shared by the tests of the IK and of stepping (test_ik,
 * test_turn). */
#ifndef MC_TESTRIG_H
#define MC_TESTRIG_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/ik.h"

typedef struct {
    skeleton s;
    motion m;
    ik_rig rig;
    diag_sink d;
} test_rig;

/* Reads the clip (path under MOCAP_DIR) and builds the rig on frame 0; fails the test on error. */
void test_rig_load(test_rig *fx, const char *rel);
void test_rig_unload(test_rig *fx);
/* The joint's index; fails the test when the skeleton lacks it. */
int test_rig_joint(const test_rig *fx, const char *name);

#endif
