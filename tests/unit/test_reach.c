/* test_reach.c — the reach envelope: the default skeleton's bounds, the
 * verdicts at its edges, and validation of envelopes a model supplies. */
#include <math.h>

#include "runtime/core/reach.h"
#include "tests/support/testutil.h"

static void test_default_envelope(void **state)
{
    (void)state;
    reach_envelope e = reach_envelope_default();
    assert_null(reach_envelope_invalid(&e));
    /* the test heights: low 0.3 m, table 0.9 m, high 1.6 m, 0.4 m ahead of the body */
    const double heights[] = {0.3, 0.9, 1.6};
    for (int i = 0; i < 3; i++)
        for (int h = 0; h < 2; h++) {
            double side = h == REACH_LEFT ? 0.1 : -0.1;
            reach_result r = reach_test(&e, (reach_hand)h, 0.4, side, heights[i]);
            assert_int_equal(r.verdict, REACH_INSIDE);
            assert_true(fabs(r.distance_m - 0.4) < 1e-12);
        }
}

static void test_verdicts(void **state)
{
    (void)state;
    reach_envelope e = reach_envelope_default();
    reach_result r = reach_test(&e, REACH_RIGHT, 0.3, 0, 1.85);
    assert_int_equal(r.verdict, REACH_TOO_HIGH);
    assert_true(r.limit_m == 1.8);
    r = reach_test(&e, REACH_RIGHT, 0.3, 0, -0.05);
    assert_int_equal(r.verdict, REACH_TOO_LOW);
    assert_true(r.limit_m == 0.0);
    r = reach_test(&e, REACH_LEFT, -0.2, 0.3, 1.0);
    assert_int_equal(r.verdict, REACH_BEHIND);
    assert_true(r.limit_m == 0.15);
    /* the radius interpolates between levels: 1.05 m lies halfway from 0.66 to 0.62 */
    r = reach_test(&e, REACH_RIGHT, 0.639, -0.1, 1.05);
    assert_int_equal(r.verdict, REACH_INSIDE);
    assert_true(fabs(r.limit_m - 0.64) < 1e-12);
    r = reach_test(&e, REACH_RIGHT, 0.65, -0.1, 1.05);
    assert_int_equal(r.verdict, REACH_TOO_FAR);
    /* measured from the hand's own shoulder: far across the body is out of reach */
    r = reach_test(&e, REACH_RIGHT, 0.3, 0.55, 1.0);
    assert_int_equal(r.verdict, REACH_TOO_FAR);
    assert_true(fabs(r.distance_m - hypot(0.3, 0.65)) < 1e-12);
    r = reach_test(&e, REACH_LEFT, 0.3, 0.55, 1.0);
    assert_int_equal(r.verdict, REACH_INSIDE);
}

static void test_invalid_envelopes(void **state)
{
    (void)state;
    reach_envelope e = reach_envelope_default();
    e.nlevels = 1;
    assert_string_equal(reach_envelope_invalid(&e), "needs 2 to 16 height levels");
    e = reach_envelope_default();
    e.height_m[3] = e.height_m[2];
    assert_string_equal(reach_envelope_invalid(&e), "level heights must increase");
    e = reach_envelope_default();
    e.radius_m[0] = NAN;
    assert_string_equal(reach_envelope_invalid(&e), "levels need finite heights and radii >= 0");
    e = reach_envelope_default();
    e.min_forward_m = 0.1;
    assert_string_equal(reach_envelope_invalid(&e), "min_forward_m must be <= 0");
    e = reach_envelope_default();
    e.shoulder_offset_m = -1;
    assert_string_equal(reach_envelope_invalid(&e), "shoulder offset must be >= 0");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_envelope),
        cmocka_unit_test(test_verdicts),
        cmocka_unit_test(test_invalid_envelopes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
