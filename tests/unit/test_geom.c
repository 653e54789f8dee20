/* Quaternion, Euler and forward-kinematics checks against known answers. */
#include "tests/support/testutil.h"

#include "runtime/core/geom.h"
#include "runtime/core/skeleton.h"

static void assert_vec3_near(vec3 a, vec3 b, double tol)
{
    if (vec3_dist(a, b) > tol)
        fail_msg("(%g %g %g) != (%g %g %g)", a.x, a.y, a.z, b.x, b.y, b.z);
}

static void test_rotate_known(void **state)
{
    (void)state;
    quat qz = quat_from_axis_angle(vec3_make(0, 0, 1), GEOM_PI / 2);
    assert_vec3_near(quat_rotate(qz, vec3_make(1, 0, 0)), vec3_make(0, 1, 0), 1e-12);
    quat qx = quat_from_axis_angle(vec3_make(1, 0, 0), GEOM_PI / 2);
    assert_vec3_near(quat_rotate(qx, vec3_make(0, 1, 0)), vec3_make(0, 0, 1), 1e-12);
    /* qz*qx applies qx first: y -> z -> z */
    assert_vec3_near(quat_rotate(quat_mul(qz, qx), vec3_make(0, 1, 0)), vec3_make(0, 0, 1), 1e-12);
    /* qx*qz: x -> y -> z */
    assert_vec3_near(quat_rotate(quat_mul(qx, qz), vec3_make(1, 0, 0)), vec3_make(0, 0, 1), 1e-12);
}

static void test_matrix_roundtrip(void **state)
{
    (void)state;
    for (int i = 0; i < 200; i++) {
        quat q = quat_normalize(quat_make(sin(i * 1.3), cos(i * 0.7), sin(i * 2.1 + 1), cos(i * 0.31 + 2)));
        quat r = quat_hemisphere(mat3_to_quat(quat_to_mat3(q)), q);
        assert_true(fabs(q.w - r.w) + fabs(q.x - r.x) + fabs(q.y - r.y) + fabs(q.z - r.z) < 1e-9);
        vec3 v = vec3_make(0.3, -1.2, 2.0);
        assert_vec3_near(mat3_apply(quat_to_mat3(q), v), quat_rotate(q, v), 1e-12);
    }
}

/* Each order composes single-axis rotations as named: ZXY = Rz * Rx * Ry. */
static void test_euler_composition(void **state)
{
    (void)state;
    vec3 ang = vec3_make(0.3, -0.5, 1.1);
    quat rx = quat_from_axis_angle(vec3_make(1, 0, 0), ang.x);
    quat ry = quat_from_axis_angle(vec3_make(0, 1, 0), ang.y);
    quat rz = quat_from_axis_angle(vec3_make(0, 0, 1), ang.z);
    quat expect[6] = {quat_mul(quat_mul(rx, ry), rz), quat_mul(quat_mul(rx, rz), ry),
                      quat_mul(quat_mul(ry, rx), rz), quat_mul(quat_mul(ry, rz), rx),
                      quat_mul(quat_mul(rz, rx), ry), quat_mul(quat_mul(rz, ry), rx)};
    for (int o = 0; o < 6; o++)
        assert_true(quat_angle_between(quat_from_euler(ang, (euler_order)o), expect[o]) < 1e-12);
}

/* All six orders: to Euler and back, and across orders through quaternions. */
static void test_euler_roundtrip_all_orders(void **state)
{
    (void)state;
    for (int i = 0; i < 500; i++) {
        vec3 ang = vec3_make(fmod(i * 0.37, 6.0) - 3.0, fmod(i * 0.23, 3.0) - 1.5, fmod(i * 0.71, 6.2) - 3.1);
        for (int o = 0; o < 6; o++) {
            quat q = quat_from_euler(ang, (euler_order)o);
            for (int p = 0; p < 6; p++) {
                vec3 e = quat_to_euler(q, (euler_order)p);
                quat back = quat_from_euler(e, (euler_order)p);
                if (quat_angle_between(q, back) > 1e-9)
                    fail_msg("order %d -> %d at (%g %g %g)", o, p, ang.x, ang.y, ang.z);
            }
            /* middle angle in range: same angles come back */
            int ax[3];
            euler_axes((euler_order)o, ax);
            if (fabs(vec3_get(ang, ax[1])) < 1.5) {
                vec3 e = quat_to_euler(q, (euler_order)o);
                assert_vec3_near(e, ang, 1e-9);
            }
        }
    }
}

static void test_euler_gimbal(void **state)
{
    (void)state;
    for (int o = 0; o < 6; o++) {
        int ax[3];
        euler_axes((euler_order)o, ax);
        vec3 ang = vec3_zero();
        ang = vec3_set(ang, ax[0], 0.4);
        ang = vec3_set(ang, ax[1], GEOM_PI / 2);
        ang = vec3_set(ang, ax[2], -0.2);
        quat q = quat_from_euler(ang, (euler_order)o);
        quat back = quat_from_euler(quat_to_euler(q, (euler_order)o), (euler_order)o);
        assert_true(quat_angle_between(q, back) < 1e-6);
    }
    assert_int_equal(euler_order_of(2, 0), EULER_ZXY);
    assert_int_equal(euler_order_of(0, 2), EULER_XZY);
    assert_int_equal(euler_order_of(1, 0), EULER_YXZ);
    assert_int_equal(euler_order_of(2, 1), EULER_ZYX);
}

static void test_slerp_log_exp(void **state)
{
    (void)state;
    quat a = quat_from_axis_angle(vec3_make(0, 1, 0), 0.2);
    quat b = quat_from_axis_angle(vec3_make(0, 1, 0), 1.4);
    quat h = quat_slerp(a, b, 0.5);
    assert_true(quat_angle_between(h, quat_from_axis_angle(vec3_make(0, 1, 0), 0.8)) < 1e-12);
    /* slerp takes the short way even when b is on the other hemisphere */
    h = quat_slerp(a, quat_neg(b), 0.5);
    assert_true(quat_angle_between(h, quat_from_axis_angle(vec3_make(0, 1, 0), 0.8)) < 1e-12);
    vec3 l = quat_log(b);
    assert_vec3_near(l, vec3_make(0, 0.7, 0), 1e-12);
    assert_true(quat_angle_between(quat_exp(l), b) < 1e-12);
    assert_true(quat_dot(quat_hemisphere(quat_neg(a), a), a) > 0);
    quat between = quat_between(vec3_make(1, 0, 0), vec3_make(0, 0, -2));
    assert_vec3_near(quat_rotate(between, vec3_make(1, 0, 0)), vec3_make(0, 0, -1), 1e-12);
    between = quat_between(vec3_make(1, 0, 0), vec3_make(-1, 0, 0));
    assert_vec3_near(quat_rotate(between, vec3_make(1, 0, 0)), vec3_make(-1, 0, 0), 1e-12);
}

/* A three-joint arm: shoulder at (0,10,0), upper arm 3 along x, forearm 2 along x. */
/* Swing-twist: the twist about an axis, and the swing that is left turns the axis without twisting it. */
static void test_twist_about_axis(void **state)
{
    (void)state;
    vec3 axis = vec3_norm(vec3_make(1, -2, 0.5));
    quat twist = quat_from_axis_angle(axis, 0.9), swing = quat_from_axis_angle(vec3_cross(axis, vec3_make(0, 0, 1)), 0.6);
    quat q = quat_mul(swing, twist);
    quat t = quat_twist(q, axis);
    assert_true(quat_angle_between(t, twist) < 1e-12);
    assert_true(quat_angle_between(quat_twist(quat_neg(q), axis), twist) < 1e-12);
    assert_true(quat_angle_between(quat_twist(swing, axis), quat_identity()) < 1e-12);
    /* the signed twist angle, whichever sign the quaternion has and whichever way it turns */
    assert_true(fabs(quat_twist_angle(q, axis) - 0.9) < 1e-12);
    assert_true(fabs(quat_twist_angle(quat_neg(q), axis) - 0.9) < 1e-12);
    assert_true(fabs(quat_twist_angle(quat_mul(swing, quat_from_axis_angle(axis, -2.5)), axis) + 2.5) < 1e-12);
    assert_true(fabs(quat_twist_angle(q, vec3_scale(axis, -1)) + 0.9) < 1e-12);
    /* half a turn about an axis across the given one: no twist is defined */
    quat flip = quat_from_axis_angle(vec3_cross(axis, vec3_make(0, 1, 0)), GEOM_PI);
    assert_true(quat_angle_between(quat_twist(flip, axis), quat_identity()) < 1e-9);
}

static void test_fk_arm(void **state)
{
    (void)state;
    skeleton s;
    assert_int_equal(skel_init(&s, 3), 0);
    s.joints[0].parent = -1;
    s.joints[1].parent = 0;
    s.joints[1].offset = vec3_make(3, 0, 0);
    s.joints[2].parent = 1;
    s.joints[2].offset = vec3_make(2, 0, 0);
    s.joints[2].has_end_site = 1;
    s.joints[2].end_site = vec3_make(1, 0, 0);
    vec3 trans[3] = {{0, 10, 0}, {3, 0, 0}, {2, 0, 0}};
    quat rot[3] = {quat_from_axis_angle(vec3_make(0, 0, 1), GEOM_PI / 2),
                   quat_from_axis_angle(vec3_make(0, 0, 1), -GEOM_PI / 2), quat_identity()};
    vec3 p[3];
    quat g[3];
    fk_pose(&s, trans, rot, p, g);
    assert_vec3_near(p[0], vec3_make(0, 10, 0), 1e-12);
    assert_vec3_near(p[1], vec3_make(0, 13, 0), 1e-12); /* shoulder turned up */
    assert_vec3_near(p[2], vec3_make(2, 13, 0), 1e-12); /* elbow turned back to x */
    assert_vec3_near(fk_end_site(&s, 2, p, g), vec3_make(3, 13, 0), 1e-12);
    skel_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rotate_known),        cmocka_unit_test(test_matrix_roundtrip),
        cmocka_unit_test(test_euler_composition),   cmocka_unit_test(test_euler_roundtrip_all_orders),
        cmocka_unit_test(test_euler_gimbal),        cmocka_unit_test(test_slerp_log_exp),
        cmocka_unit_test(test_twist_about_axis),
        cmocka_unit_test(test_fk_arm),
    };
    return cmocka_run_group_tests_name("geom", tests, NULL, NULL);
}
