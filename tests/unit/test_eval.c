/* motion_eval and body roles: joint-name patterns; slide, ground and
 * acceleration figures on constructed motions with known answers; real
 * Bandai-Namco walks; a seam spike; sidecar constraint errors. */
#include "tests/support/testutil.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/body.h"
#include "runtime/core/bvh.h"
#include "runtime/synth/motion_eval.h"

#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"

static void load(const char *rel, skeleton *s, motion *m)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[512];
    if (bvh_read_file(test_mocap_path(rel), s, m, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    diag_sink_free(&d);
}

static void run_ok(const skeleton *s, const motion *m, const sidecar *sc, meval_report *r)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[512];
    if (meval_run("t.bvh", s, m, sc, r, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    diag_sink_free(&d);
}

static void test_body_roles(void **state)
{
    (void)state;
    static const char *names[] = {"root", "Hips", "LeftFoot", "l_toes", "RightAnkle", "mixamorig:RightToeBase",
                                  "lhand", "Hand_R", "LeftHandIndex1", "LeftHip", "rtoes", "Spine"};
    skeleton s;
    assert_int_equal(skel_init(&s, 12), 0);
    for (int j = 0; j < 12; j++) {
        snprintf(s.joints[j].name, SKEL_NAME_MAX, "%s", names[j]);
        s.joints[j].parent = j - 1;
    }
    body_roles r;
    body_find_roles(&s, &r);
    assert_int_equal(r.hips, 1);
    assert_int_equal(r.foot[BODY_LEFT], 2);
    assert_int_equal(r.toes[BODY_LEFT], 3);
    assert_int_equal(r.foot[BODY_RIGHT], 4);
    assert_int_equal(r.toes[BODY_RIGHT], 5); /* first match wins over "rtoes" */
    assert_int_equal(r.hand[BODY_LEFT], 6);
    assert_int_equal(r.hand[BODY_RIGHT], 7);
    assert_int_equal(body_side_of("LeftHandIndex1"), BODY_LEFT);
    assert_int_equal(body_side_of("rhumerus"), BODY_RIGHT);
    assert_int_equal(body_side_of("UpperLeg_R"), BODY_RIGHT);
    assert_int_equal(body_side_of("lowerback"), -1);
    assert_int_equal(body_side_of("Spine"), -1);
    assert_int_equal(body_side_of("Left"), -1);
    /* Acclaim skeleton: no hips joint, the root is the pelvis */
    snprintf(s.joints[1].name, SKEL_NAME_MAX, "lowerback");
    body_find_roles(&s, &r);
    assert_int_equal(r.hips, 0);
    skel_free(&s);
}

/* Root, a left foot and toes below it.  The root moves along x at speed v;
 * the foot hangs at height h (toes 2 cm lower): every frame is "planted",
 * so the slide is exactly v, and the lowest foot point is h - 2. */
static void make_sliding(skeleton *s, motion *m, int nframes, double v, double h)
{
    assert_int_equal(skel_init(s, 3), 0);
    snprintf(s->joints[0].name, SKEL_NAME_MAX, "Hips");
    snprintf(s->joints[1].name, SKEL_NAME_MAX, "Foot_L");
    snprintf(s->joints[2].name, SKEL_NAME_MAX, "Toes_L");
    s->joints[0].parent = -1;
    s->joints[0].nchannels = 3;
    s->joints[1].parent = 0;
    s->joints[1].offset = vec3_make(0, -90, 0);
    s->joints[2].parent = 1;
    s->joints[2].offset = vec3_make(0, -2, 10);
    assert_int_equal(motion_init(m, nframes, 3, 30), 0);
    motion_apply_rest_offsets(m, s);
    for (int f = 0; f < nframes; f++) motion_trans(m, f)[0] = vec3_make(v * f / 30.0, 90 + h, 0);
}

static void test_slide_and_ground_known(void **state)
{
    (void)state;
    skeleton s;
    motion m;
    make_sliding(&s, &m, 60, 12.0, 5.0);
    meval_report r;
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(r.nfeet, 2);
    assert_string_equal(r.feet[0].name, "Foot_L");
    assert_int_equal(r.feet[0].planted_pairs, 59);
    assert_true(fabs(r.feet[0].slide_cm_s - 12.0) < 1e-9);
    assert_true(fabs(r.slide_cm_s - 12.0) < 1e-9); /* ankles only */
    assert_true(fabs(r.lowest_cm - 3.0) < 1e-9);
    assert_true(fabs(r.median_float_cm - 3.0) < 1e-9);
    assert_true(r.max_penetration_cm == 0);
    /* constant velocity: no acceleration, no spikes */
    assert_true(r.frame_acc_max < 1e-6);
    assert_int_equal(r.nspikes, 0);
    meval_free(&r);
    /* rounding noise on a uniform motion is no spike; a 2 cm jump of a standing pose is */
    for (int f = 0; f < 60; f++) motion_trans(&m, f)[0].x += (f % 3) * 1e-7;
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(r.nspikes, 0);
    meval_free(&r);
    for (int f = 0; f < 60; f++) motion_trans(&m, f)[0].x -= (f % 3) * 1e-7;
    for (int f = 40; f < 60; f++) motion_trans(&m, f)[0].z += 2;
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(r.nspikes, 2);
    assert_int_equal(r.spikes[0], 39);
    assert_int_equal(r.spikes[1], 40);
    meval_free(&r);
    for (int f = 40; f < 60; f++) motion_trans(&m, f)[0].z -= 2;

    /* lift the foot over the second half: only the first half is planted */
    for (int f = 30; f < 60; f++) motion_trans(&m, f)[0].y += 10;
    for (int f = 0; f < 30; f++) motion_trans(&m, f)[0].y -= 8; /* 3 cm below the floor */
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(r.feet[0].planted_pairs, 29);
    assert_true(fabs(r.feet[0].slide_cm_s - 12.0) < 1e-6);
    assert_true(fabs(r.max_penetration_cm - 5.0) < 1e-9);
    meval_free(&r);
    motion_free(&m);
    skel_free(&s);
}

/* Real captured walks: the figures the runtime is judged against. */
static void test_real_walk(void **state)
{
    (void)state;
    skeleton s;
    motion m;
    load(WALK, &s, &m);
    meval_report r;
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(r.nfeet, 4);
    for (int i = 0; i < r.nfeet; i++) {
        const meval_foot *ft = &r.feet[i];
        /* about half the frames are stance; ankles roll (10-40 cm/s), toes stay put (< 10 cm/s) */
        assert_true(ft->planted_pairs > m.nframes / 4 && ft->planted_pairs < m.nframes * 3 / 4);
        if (ft->is_toe) assert_true(ft->slide_cm_s > 0.5 && ft->slide_cm_s < 10);
        else assert_true(ft->slide_cm_s > 10 && ft->slide_cm_s < 40);
    }
    assert_true(r.max_penetration_cm == 0);
    assert_true(r.median_float_cm > 1 && r.median_float_cm < 8);
    assert_int_equal(r.nspikes, 0);
    int hand = skel_find(&s, "Hand_L");
    assert_true(r.acc[hand].p99_cm_s2 > 200 && r.acc[hand].p99_cm_s2 <= r.acc[hand].max_cm_s2);
    meval_free(&r);

    /* a seam: everything jumps 10 cm forward from frame 100 on */
    for (int f = 100; f < m.nframes; f++) motion_trans(&m, f)[0].z += 10;
    run_ok(&s, &m, NULL, &r);
    assert_true(r.nspikes >= 1 && r.nspikes <= 2);
    for (int i = 0; i < r.nspikes; i++) assert_true(r.spikes[i] == 99 || r.spikes[i] == 100);
    meval_free(&r);
    motion_free(&m);
    skel_free(&s);
}

/* Limits relative to a standing pose (a raise-hand clip's first frame):
 * a forearm twisted 120 degrees for ten frames is caught there. */
static void test_joint_limits(void **state)
{
    (void)state;
    skeleton s, rs;
    motion m, rm;
    load(WALK, &s, &m);
    load("bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh", &rs, &rm);
    meval_report r;
    run_ok(&s, &m, NULL, &r);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(meval_limits(&r, &s, &m, "stand.bvh", &rs, &rm, &d), 0);
    assert_true(r.has_limits);
    int arm = -1;
    for (int i = 0; i < r.nlimits; i++) {
        if (strcmp(r.limits[i].name, "LowerArm_L") == 0) arm = i;
        assert_string_not_equal(r.limits[i].name, "Hips"); /* the heading is no joint angle */
    }
    assert_true(arm >= 0 && r.nlimits >= 18);
    int base = r.limits[arm].frames;
    meval_free(&r);

    int j = skel_find(&s, "LowerArm_L"), child = skel_find(&s, "Hand_L");
    vec3 bone = vec3_norm(s.joints[child].offset); /* twist: about the forearm bone */
    for (int f = 50; f < 60; f++)
        motion_rot(&m, f)[j] = quat_mul(motion_rot(&m, f)[j], quat_from_axis_angle(bone, 120 * GEOM_DEG));
    run_ok(&s, &m, NULL, &r);
    assert_int_equal(meval_limits(&r, &s, &m, "stand.bvh", &rs, &rm, &d), 0);
    assert_true(r.limits[arm].frames >= base + 8);
    assert_true(r.limits[arm].worst_frame >= 50 && r.limits[arm].worst_frame < 60);
    assert_int_equal(r.limits[arm].worst_axis, 0);
    assert_true(r.limits[arm].worst_deg > 30);
    meval_free(&r);
    assert_int_equal(d.count, 0);

    /* a reference without the motion's joints */
    snprintf(rs.joints[3].name, SKEL_NAME_MAX, "Torso");
    run_ok(&s, &m, NULL, &r);
    char msg[512];
    assert_int_equal(meval_limits(&r, &s, &m, "stand.bvh", &rs, &rm, &d), -1);
    if (!strstr(diag_first_error(&d, msg, sizeof msg), "stand.bvh: error: reference pose lacks joint"))
        fail_msg("%s", msg);
    meval_free(&r);
    diag_sink_free(&d);
    motion_free(&m);
    skel_free(&s);
    motion_free(&rm);
    skel_free(&rs);
}

static void test_sidecar_constraints(void **state)
{
    (void)state;
    skeleton s;
    motion m;
    load(WALK, &s, &m);
    int hand = skel_find(&s, "Hand_R");
    vec3 p[SKEL_MAX_JOINTS];
    fk_frame(&s, &m, 50, p, NULL);

    sidecar sc;
    sidecar_init(&sc);
    sc.nframes = m.nframes;
    sc.fps = m.fps;
    ir_action ia;
    memset(&ia, 0, sizeof ia);
    ia.kind = IR_PICK;
    ia.hand = IR_HAND_RIGHT;
    sidecar_action *a = sidecar_add_action(&sc, 0, &ia);
    assert_non_null(a);
    a->first = 0;
    a->last = 89;
    sidecar_constraint *c = sidecar_add_constraint(a);
    assert_non_null(c);
    c->kind = IR_KEYFRAME;
    snprintf(c->joint, sizeof c->joint, "Hand_R");
    snprintf(c->label, sizeof c->label, "contact");
    c->frame = 50;
    c->target = vec3_add(p[hand], vec3_make(3, 100, 4)); /* y is not constrained */
    c->mask = IR_AXIS_X | IR_AXIS_Z;
    c->error_cm = 0.25;

    for (int k = 0; k < 3; k++) assert_non_null(sidecar_add_prim(a, "walk_step", 30 * k, 30 * k + 29, SIDECAR_CAPTURED, -10));
    assert_non_null(sidecar_add_label(a, "contact", 50));
    assert_non_null(sidecar_add_event(a, IR_EVENT_ATTACH, "contact", "Hand_R", "7", 50));
    mdiff_span *spans;
    int nspans;
    assert_int_equal(meval_timing_spans(&sc, &spans, &nspans), 0);
    assert_int_equal(nspans, 3);
    assert_string_equal(spans[0].name, "#0 pick right");
    assert_true(spans[0].first == 0 && spans[0].last == 89);
    assert_string_equal(spans[1].name, "#0 pick: contact");
    assert_string_equal(spans[2].name, "#0 pick: attach Hand_R");
    assert_true(spans[2].first == 50 && spans[2].last == 50);
    free(spans);

    meval_report r;
    run_ok(&s, &m, &sc, &r);
    assert_int_equal(r.nactions, 1);
    assert_true(fabs(r.actions[0].duration_s - 3.0) < 1e-9);
    assert_true(fabs(r.actions[0].constraints[0].error_cm - 5.0) < 1e-9);
    assert_true(fabs(r.max_constraint_error_cm - 5.0) < 1e-9);

    char *buf = NULL;
    size_t n = 0;
    FILE *fp = open_memstream(&buf, &n);
    meval_print_json(fp, &r);
    fclose(fp);
    json_error_t err;
    json_t *root = json_loads(buf, 0, &err);
    if (!root) fail_msg("bad JSON at %d: %s\n%s", err.line, err.text, buf);
    json_t *ja = json_array_get(json_object_get(root, "actions"), 0);
    assert_string_equal(json_string_value(json_object_get(ja, "action")), "pick");
    json_t *jc = json_array_get(json_object_get(ja, "constraints"), 0);
    assert_true(fabs(json_number_value(json_object_get(jc, "error_cm")) - 5.0) < 1e-6);
    assert_int_equal(json_array_size(json_object_get(root, "feet")), 4);
    assert_int_equal(json_array_size(json_object_get(root, "seams")), 2);
    json_decref(root);
    free(buf);
    /* captured motion has no seams to speak of */
    assert_int_equal(r.nseams, 2);
    assert_int_equal(r.seams[0].frame, 30);
    assert_int_equal(r.seams[1].frame, 60);
    assert_true(r.max_seam_deviations < MEVAL_SPIKE_MADS);
    meval_free(&r);

    /* a 20 cm jump at the second join shows there, not at the first */
    for (int f = 60; f < m.nframes; f++) motion_trans(&m, f)[0].x += 20;
    run_ok(&s, &m, &sc, &r);
    assert_true(r.seams[1].deviations > MEVAL_SPIKE_MADS);
    assert_true(r.seams[0].deviations < MEVAL_SPIKE_MADS);
    assert_true(r.max_seam_deviations == r.seams[1].deviations);
    meval_free(&r);
    for (int f = 60; f < m.nframes; f++) motion_trans(&m, f)[0].x -= 20;

    /* a sidecar that does not fit the motion: one clear error */
    snprintf(c->joint, sizeof c->joint, "Tentacle");
    diag_sink d;
    diag_sink_init(&d);
    char msg[512];
    assert_int_equal(meval_run("out.json", &s, &m, &sc, &r, &d), -1);
    assert_int_equal(d.errors, 1);
    if (!strstr(diag_first_error(&d, msg, sizeof msg), "'Tentacle'")) fail_msg("%s", msg);
    diag_sink_free(&d);
    diag_sink_init(&d);
    snprintf(c->joint, sizeof c->joint, "Hand_R");
    sc.nframes = m.nframes + 1;
    assert_int_equal(meval_run("out.json", &s, &m, &sc, &r, &d), -1);
    if (!strstr(diag_first_error(&d, msg, sizeof msg), "frames")) fail_msg("%s", msg);
    diag_sink_free(&d);

    sidecar_free(&sc);
    motion_free(&m);
    skel_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_body_roles),
        cmocka_unit_test(test_slide_and_ground_known),
        cmocka_unit_test(test_real_walk),
        cmocka_unit_test(test_joint_limits),
        cmocka_unit_test(test_sidecar_constraints),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
