/* motion_diff: length parsing, a real clip against itself and against
 * perturbed copies (joint shift from a frame, leaf rotation, truncation),
 * skeleton mismatches, and the JSON report. */
#include "tests/support/testutil.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bvh.h"
#include "runtime/core/motion_diff.h"

#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"

typedef struct {
    skeleton s;
    motion m;
} clip;

static void load_file(clip *c, const char *rel)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[512];
    if (bvh_read_file(test_mocap_path(rel), &c->s, &c->m, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    diag_sink_free(&d);
}

static void load(clip *c) { load_file(c, WALK); }

static void copy(clip *dst, const clip *src)
{
    assert_int_equal(skel_copy(&dst->s, &src->s), 0);
    assert_int_equal(motion_copy(&dst->m, &src->m), 0);
}

static void drop(clip *c)
{
    motion_free(&c->m);
    skel_free(&c->s);
}

static int compare(const clip *a, const clip *b, double tol, mdiff_result *r, char *msg, size_t msg_size)
{
    diag_sink d;
    diag_sink_init(&d);
    int rc = mdiff_compare("a.bvh", &a->s, &a->m, "b.bvh", &b->s, &b->m, tol, r, &d);
    diag_first_error(&d, msg, msg_size);
    if (rc == 0) assert_int_equal(d.count, 0);
    else assert_int_equal(d.errors, 1);
    diag_sink_free(&d);
    return rc;
}

static void test_parse_length(void **state)
{
    (void)state;
    double cm;
    assert_int_equal(mdiff_parse_length("1cm", &cm), 0);
    assert_true(cm == 1.0);
    assert_int_equal(mdiff_parse_length("5mm", &cm), 0);
    assert_true(cm == 0.5);
    assert_int_equal(mdiff_parse_length("0.01m", &cm), 0);
    assert_true(cm == 1.0);
    assert_int_equal(mdiff_parse_length("2.5 CM", &cm), 0);
    assert_true(cm == 2.5);
    assert_int_equal(mdiff_parse_length("3", &cm), 0);
    assert_true(cm == 3.0);
    const char *bad[] = {"", "cm", "-1cm", "1km", "1 cm x", "nan", "inf", "1e400m"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        if (mdiff_parse_length(bad[i], &cm) == 0) fail_msg("accepted '%s'", bad[i]);
}

static void test_self_is_zero(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_false(r.differs);
    assert_int_equal(r.first_frame, -1);
    assert_true(r.max_cm == 0 && r.mean_cm == 0);
    assert_int_equal(r.frames_compared, a.m.nframes);
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

/* Shifting a joint's local translation by 2 cm from frame 10 on moves it and
 * its descendants by exactly 2 cm: the first joint over 1 cm is that joint at
 * frame 10; within 2.5 cm everything passes. */
static void test_shift_from_frame_10(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    int j = skel_find(&b.s, "LowerArm_L");
    assert_true(j > 0);
    for (int f = 10; f < b.m.nframes; f++) motion_trans(&b.m, f)[j].y += 2.0;
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_true(r.differs);
    assert_int_equal(r.first_frame, 10);
    assert_string_equal(r.joints[r.first_joint].name, "LowerArm_L");
    assert_true(fabs(r.max_cm - 2.0) < 1e-9);
    assert_true(fabs(r.joints[j].max_cm - 2.0) < 1e-9);
    double expect_mean = 2.0 * (a.m.nframes - 10) / a.m.nframes;
    assert_true(fabs(r.joints[j].mean_cm - expect_mean) < 1e-9);
    int hand = skel_find(&a.s, "Hand_L"), other = skel_find(&a.s, "Hand_R");
    assert_true(fabs(r.joints[hand].max_cm - 2.0) < 1e-9);
    assert_true(r.joints[other].max_cm == 0);
    mdiff_free(&r);

    assert_int_equal(compare(&a, &b, 2.5, &r, msg, sizeof msg), 0);
    assert_false(r.differs);
    assert_int_equal(r.first_frame, -1);
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

/* A leaf joint's rotation moves only its End Site: still caught.  (CMU
 * skeleton: the Bandai-Namco one has zero-length End Sites; its units are
 * ~5.64 cm, which the comparison must honour.) */
static void test_leaf_rotation_caught(void **state)
{
    (void)state;
    clip a, b;
    load_file(&a, "cmu-subject69/69_56.bvh");
    a.s.unit_cm = 5.644;
    copy(&b, &a);
    int head = skel_find(&b.s, "Head");
    assert_true(head > 0 && b.s.joints[head].has_end_site);
    quat tilt = quat_from_axis_angle(vec3_make(1, 0, 0), 20 * GEOM_DEG);
    motion_rot(&b.m, 50)[head] = quat_mul(motion_rot(&b.m, 50)[head], tilt);
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_true(r.differs);
    assert_int_equal(r.first_frame, 50);
    assert_string_equal(r.joints[r.first_joint].name, "Head");
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

static void test_frame_count_differs(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    b.m.nframes -= 7; /* the buffers stay as allocated; only the count is read */
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_true(r.differs && r.frames_differ);
    assert_int_equal(r.first_frame, -1);
    assert_int_equal(r.frames_compared, a.m.nframes - 7);
    assert_true(r.max_cm == 0);
    mdiff_free(&r);
    b.m.nframes += 7;
    b.m.fps = 60;
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_true(r.differs && r.frames_differ);
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

static void test_skeleton_mismatch(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    snprintf(b.s.joints[5].name, SKEL_NAME_MAX, "Skull");
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), -1);
    if (!strstr(msg, "joint 'Head' of a.bvh is missing") || strncmp(msg, "b.bvh: error:", 13) != 0)
        fail_msg("message: %s", msg);
    assert_int_equal(compare(&b, &a, 1.0, &r, msg, sizeof msg), -1);
    if (!strstr(msg, "'Skull'")) fail_msg("message: %s", msg);
    drop(&a);
    drop(&b);
}

static char *capture(void (*print)(FILE *, const mdiff_result *), const mdiff_result *r)
{
    char *buf = NULL;
    size_t n = 0;
    FILE *fp = open_memstream(&buf, &n);
    assert_non_null(fp);
    print(fp, r);
    assert_int_equal(fclose(fp), 0);
    return buf;
}

static void test_json_report(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    int j = skel_find(&b.s, "Foot_R");
    for (int f = 10; f < b.m.nframes; f++) motion_trans(&b.m, f)[j].x += 2.0;
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    char *text = capture(mdiff_print_json, &r);
    json_error_t err;
    json_t *root = json_loads(text, 0, &err);
    if (!root) fail_msg("bad JSON at %d: %s\n%s", err.line, err.text, text);
    assert_true(json_is_false(json_object_get(root, "same")));
    json_t *first = json_object_get(root, "first_over");
    assert_int_equal(json_integer_value(json_object_get(first, "frame")), 10);
    assert_string_equal(json_string_value(json_object_get(first, "joint")), "Foot_R");
    assert_int_equal(json_array_size(json_object_get(root, "joints")), a.s.njoints);
    json_decref(root);
    char *again = capture(mdiff_print_json, &r);
    assert_string_equal(text, again);
    free(text);
    free(again);
    text = capture(mdiff_print_text, &r);
    assert_non_null(strstr(text, "first over tolerance: frame 10, joint Foot_R"));
    free(text);
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

static void test_timing(void **state)
{
    (void)state;
    clip a, b;
    load(&a);
    copy(&b, &a);
    mdiff_span sa[3] = {{"#0 walk", 0, 59}, {"#1 pick right", 60, 120}, {"#1 pick: contact", 80, 80}};
    mdiff_span sb[3] = {{"#0 walk", 0, 61}, {"#1 pick right", 62, 120}, {"#1 pick: contact", 83, 83}};
    mdiff_result r;
    char msg[256];
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    assert_false(r.differs);
    assert_int_equal(mdiff_compare_timing(&r, sa, 3, sa, 3, 0), 0);
    assert_false(r.differs || r.timing_differs);
    assert_int_equal(mdiff_compare_timing(&r, sa, 3, sb, 3, 2), 0);
    assert_true(r.differs && r.timing_differs); /* the label moved 3 frames */
    assert_false(r.spans[0].differs || r.spans[1].differs);
    assert_true(r.spans[2].differs);
    char *text = capture(mdiff_print_text, &r);
    if (!strstr(text, "#1 pick: contact                 frame 80 vs 83 (+3)")) fail_msg("%s", text);
    free(text);
    mdiff_free(&r);

    /* a missing action and a renamed one */
    assert_int_equal(compare(&a, &b, 1.0, &r, msg, sizeof msg), 0);
    mdiff_span sc[2] = {{"#0 walk", 0, 59}, {"#1 place right", 60, 120}};
    assert_int_equal(mdiff_compare_timing(&r, sa, 3, sc, 2, 5), 0);
    assert_int_equal(r.nspans, 3);
    assert_false(r.spans[0].differs);
    assert_true(r.spans[1].differs && r.spans[2].differs && !r.spans[2].present_b);
    text = capture(mdiff_print_json, &r);
    json_error_t err;
    json_t *root = json_loads(text, 0, &err);
    if (!root) fail_msg("bad JSON at %d: %s\n%s", err.line, err.text, text);
    json_t *timing = json_object_get(root, "timing");
    assert_true(json_is_false(json_object_get(timing, "same")));
    assert_true(json_is_null(json_object_get(json_array_get(json_object_get(timing, "spans"), 2), "b")));
    assert_true(json_is_false(json_object_get(root, "same")));
    json_decref(root);
    free(text);
    mdiff_free(&r);
    drop(&a);
    drop(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_length),        cmocka_unit_test(test_self_is_zero),
        cmocka_unit_test(test_shift_from_frame_10), cmocka_unit_test(test_leaf_rotation_caught),
        cmocka_unit_test(test_frame_count_differs), cmocka_unit_test(test_skeleton_mismatch),
        cmocka_unit_test(test_json_report),         cmocka_unit_test(test_timing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
