/* Mirroring on real Bandai-Namco poses: a mirrored arm moves as the other one
 * did (its joint coordinates match, up to the skeleton's own asymmetry),
 * mirroring twice gives the pose back, and a side copied for a two-handed
 * reach hangs from the chest as the other side does, however the chest leans. */
#include "tests/support/testrig.h"
#include "tests/support/testutil.h"

#include <string.h>

#include "runtime/synth/mirror.h"

#define STAND "bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh"

static const char *const arm_pairs[][2] = {
    {"Shoulder_R", "Shoulder_L"}, {"UpperArm_R", "UpperArm_L"}, {"LowerArm_R", "LowerArm_L"}, {"Hand_R", "Hand_L"}};

/* The rig and its mirror map, loaded once for all tests. */
typedef struct {
    test_rig rig;
    mirror_map mm;
} mirror_fixture;

static int setup(void **state)
{
    static mirror_fixture mf;
    test_rig_load(&mf.rig, STAND);
    if (mirror_init(&mf.mm, &mf.rig.s, motion_rot(&mf.rig.m, 0), 0, &mf.rig.d) != 0) return -1;
    *state = &mf;
    return 0;
}

static int teardown(void **state)
{
    mirror_fixture *mf = *state;
    mirror_free(&mf->mm);
    test_rig_unload(&mf->rig);
    return 0;
}

static void test_mirror_pose_matches_the_other_side(void **state)
{
    const mirror_fixture *mf = *state;
    const test_rig *fx = &mf->rig;
    quat once[SKEL_MAX_JOINTS], twice[SKEL_MAX_JOINTS];
    double worst = 0, back = 0;
    for (int f = 0; f < fx->m.nframes; f += 5) {
        const quat *rot = motion_rot(&fx->m, f);
        mirror_pose(&mf->mm, 0, rot, once);
        mirror_pose(&mf->mm, 0, once, twice);
        for (int j = 0; j < fx->s.njoints; j++) back = fmax(back, quat_angle_between(twice[j], rot[j]));
        for (int p = 0; p < 4; p++) {
            int r = test_rig_joint(fx, arm_pairs[p][0]), l = test_rig_joint(fx, arm_pairs[p][1]);
            vec3 a = ik_joint_coords(&fx->rig, r, rot[r]), b = ik_joint_coords(&fx->rig, l, once[l]);
            worst = fmax(worst, vec3_dist(a, b) / GEOM_DEG);
        }
    }
    printf("mirrored right arm reads as the left within %.2f deg; twice mirrored within %.2g rad\n", worst, back);
    assert_true(worst < 10.0); /* the rig's reference stance is not exactly symmetric */
    assert_true(back < 1e-9);
}

/* The pose of frame f with the chest turned about an axis of its own. */
static void lean_chest(const test_rig *fx, int f, double angle, quat *rot)
{
    memcpy(rot, motion_rot(&fx->m, f), sizeof(quat) * (size_t)fx->s.njoints);
    int chest = test_rig_joint(fx, "Chest");
    rot[chest] = quat_normalize(quat_mul(rot[chest], quat_from_axis_angle(vec3_make(0.3, 1, 0.5), angle)));
}

static void test_copied_side_hangs_from_the_chest(void **state)
{
    const mirror_fixture *mf = *state;
    const test_rig *fx = &mf->rig;
    int shoulder_l = test_rig_joint(fx, "Shoulder_L");
    double worst = 0;
    for (int f = 0; f < fx->m.nframes; f += 7) {
        quat upright[SKEL_MAX_JOINTS], leaning[SKEL_MAX_JOINTS];
        lean_chest(fx, f, 0, upright);
        lean_chest(fx, f, 0.6, leaning);
        mirror_copy_side(&mf->mm, shoulder_l, upright);
        mirror_copy_side(&mf->mm, shoulder_l, leaning);
        /* the copied side's local rotations do not depend on how the chest is turned */
        for (int p = 0; p < 4; p++) {
            int l = test_rig_joint(fx, arm_pairs[p][1]);
            worst = fmax(worst, quat_angle_between(upright[l], leaning[l]));
        }
        /* and on the upright chest they mirror the other side's */
        for (int p = 0; p < 4; p++) {
            int r = test_rig_joint(fx, arm_pairs[p][0]), l = test_rig_joint(fx, arm_pairs[p][1]);
            vec3 a = ik_joint_coords(&fx->rig, r, upright[r]), b = ik_joint_coords(&fx->rig, l, upright[l]);
            if (vec3_dist(a, b) / GEOM_DEG > 10.0)
                fail_msg("frame %d: %s copied as %s differs by %.1f deg", f, arm_pairs[p][0], arm_pairs[p][1],
                         vec3_dist(a, b) / GEOM_DEG);
        }
    }
    printf("copied arm under a chest turned 0.6 rad: local rotations within %.2g rad\n", worst);
    assert_true(worst < 1e-9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mirror_pose_matches_the_other_side),
        cmocka_unit_test(test_copied_side_hangs_from_the_chest),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
