#include "tests/support/testrig.h"

#include "runtime/core/bvh.h"
#include "tests/support/testutil.h"

void test_rig_load(test_rig *fx, const char *rel)
{
    diag_sink_init(&fx->d);
    assert_int_equal(bvh_read_file(test_mocap_path(rel), &fx->s, &fx->m, &fx->d), 0);
    /* frame 0 of a Bandai-Namco clip: relaxed standing, arms hanging */
    assert_int_equal(ik_rig_init(&fx->rig, &fx->s, motion_trans(&fx->m, 0), motion_rot(&fx->m, 0), &fx->d), 0);
}

void test_rig_unload(test_rig *fx)
{
    ik_rig_free(&fx->rig);
    motion_free(&fx->m);
    skel_free(&fx->s);
    diag_sink_free(&fx->d);
}

int test_rig_joint(const test_rig *fx, const char *name)
{
    int j = skel_find(&fx->s, name);
    assert_true(j >= 0);
    return j;
}
