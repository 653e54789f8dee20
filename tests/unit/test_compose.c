/* test_compose.c — every elementary action the capture does not cover, composed
 * (pick/place with either or both hands at any height, insert, screw,
 * transfer, look at, turn in place, carry, walks shorter than a step), on a small model trained here
 * from real capture (Bandai-Namco walks, HDM05 high grabs and floor deposits:
 * right hand only).  Every check is forward kinematics of the BVH as written
 * and read back, at the frames the sidecar names. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/motion_eval.h"
#include "runtime/synth/sidecar.h"
#include "runtime/synth/synth.h"
#include "tests/support/testmodel.h"
#include "tests/support/testutil.h"

static motion_model model;
static const char *model_file;

static const char place_sources[] = "source floor\n"
                                    "  format amc\n"
                                    "  files hdm05/depositFloorR/HDM_bd_depositFloorR_00[1-5]_120.amc\n"
                                    "  asf hdm05/asf/HDM_{2}.asf\n"
                                    "  fps 120\n"
                                    "  map %s\n"
                                    "  action place\n";

static int setup(void **state)
{
    (void)state;
    char root[4096], map[4096], extra[8192];
    test_manifest_paths(root, sizeof root, map, sizeof map);
    snprintf(extra, sizeof extra, place_sources, map);
    return test_small_model("compose", 5, "action place reach\n", extra, &model, &model_file);
}

static int teardown(void **state)
{
    (void)state;
    model_free(&model);
    return 0;
}

/* What a plan became, read back from the files synthesis wrote. */
typedef struct {
    skeleton skel;
    motion mo;
    sidecar sc;
} result;

static void result_free(result *r)
{
    skel_free(&r->skel);
    motion_free(&r->mo);
    sidecar_free(&r->sc);
}

/* No joint of the motion beyond its range (ik.h's table, relative to the
 * model's standing pose, as synthesis limits it); synth_json checks it, and
 * that no joint pops, on every plan these tests make. */
static void assert_within_limits(const result *r)
{
    diag_sink d;
    diag_sink_init(&d);
    meval_report rep;
    memset(&rep, 0, sizeof rep);
    assert_int_equal(meval_model_limits(&rep, &model, model_file, &r->skel, &r->mo, &d), 0);
    for (int i = 0; i < rep.nlimits; i++)
        if (rep.limits[i].frames)
            printf("  %s beyond its range on %d frames, by %.1f deg at frame %d\n", rep.limits[i].name,
                   rep.limits[i].frames, rep.limits[i].worst_deg, rep.limits[i].worst_frame);
    assert_int_equal(rep.limit_frames, 0);
    meval_free(&rep);
    diag_sink_free(&d);
}

/* The largest turn of a joint's local rotation between two frames, degrees:
 * more than 30 (900 degrees per second at 30 fps) is a pop, a joint decoded or
 * edited into another branch from one frame to the next. */
static double largest_frame_turn(const result *r, int *at_frame, int *at_joint)
{
    double worst = 0;
    for (int f = 1; f < r->mo.nframes; f++)
        for (int j = 1; j < r->skel.njoints; j++) {
            double c = fabs(quat_dot(motion_rot(&r->mo, f - 1)[j], motion_rot(&r->mo, f)[j]));
            double a = 2 * acos(fmin(1.0, c)) / GEOM_DEG;
            if (a > worst) worst = a, *at_frame = f, *at_joint = j;
        }
    return worst;
}

static void synth_json(const char *json, result *r)
{
    diag_sink d;
    diag_sink_init(&d);
    ir_plan p;
    int rc = ir_parse("plan.json", json, strlen(json), &p, &d);
    motion mo;
    sidecar sc;
    synth_options o;
    synth_options_default(&o);
    if (!rc) rc = synth_plan(&model, model_file, &p, &o, &mo, &sc, NULL, &d);
    diag_print(&d, stderr);
    assert_int_equal(rc, 0);
    const char *bvh = test_tmp_path("compose.bvh"), *js = test_tmp_path("compose.json");
    assert_int_equal(bvh_write_file(bvh, &model.skel, &mo, &d), 0);
    assert_int_equal(sidecar_write_file(&sc, js, &d), 0);
    assert_int_equal(bvh_read_file(bvh, &r->skel, &r->mo, &d), 0);
    assert_int_equal(sidecar_read_file(js, &r->sc, &d), 0);
    assert_within_limits(r);
    int pf = 0, pj = 0;
    double turn = largest_frame_turn(r, &pf, &pj);
    if (turn > 30.0) fail_msg("%s turns %.1f degrees into frame %d", r->skel.joints[pj].name, turn, pf);
    diag_sink_free(&d);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

static vec3 joint_at(const result *r, int frame, const char *name)
{
    int j = skel_find(&r->skel, name);
    assert_true(j >= 0);
    vec3 g[SKEL_MAX_JOINTS];
    fk_frame(&r->skel, &r->mo, frame, g, NULL);
    return g[j];
}

static int label_frame(const sidecar_action *a, const char *label)
{
    for (size_t i = 0; i < a->nlabels; i++)
        if (strcmp(a->labels[i].label, label) == 0) return a->labels[i].frame;
    fail_msg("no label %s", label);
    return -1;
}

static const char *hand_joint(int side) { return side ? "Hand_R" : "Hand_L"; }

#define HEADER "{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\", \"actions\": ["

/* The hand targets of one hand task at a height: forward of the worker at the origin facing +Z. */
static vec3 target_at(int side, int both, double height)
{
    double x = both ? (side ? -14.0 : 14.0) : (side ? -18.0 : 18.0);
    return vec3_make(x, height, height < 50 ? 48.0 : 38.0);
}

static int append_key(char *buf, size_t cap, int side, const char *label, vec3 p, const char *extra, int first)
{
    return snprintf(buf, cap, "%s{\"type\": \"keyframe\", \"joint\": \"%s\", \"label\": \"%s\", \"position\": [%.2f, %.2f, %.2f]%s}",
                    first ? "" : ", ", hand_joint(side), label, p.x, p.y, p.z, extra);
}

/* A plan of the action at 0.3, 0.9 and 1.6 m, with the hand(s); insert and screw
 * go down 3 cm from start_contact to contact. */
static void hand_plan(const char *action, const char *hand, char *json, size_t cap)
{
    static const double heights[3] = {30, 90, 160};
    int both = strcmp(hand, "both") == 0, right = strcmp(hand, "right") == 0;
    int push = strcmp(action, "insert") == 0 || strcmp(action, "screw") == 0;
    size_t n = (size_t)snprintf(json, cap, HEADER);
    for (int h = 0; h < 3; h++) {
        n += (size_t)snprintf(json + n, cap - n, "%s{\"action\": \"%s\", \"hand\": \"%s\",%s \"constraints\": [",
                              h ? ", " : "", action, hand, strcmp(action, "screw") == 0 ? " \"params\": {\"turns\": 2}," : "");
        int first = 1;
        for (int side = 0; side < 2; side++) {
            if (!both && side != right) continue;
            vec3 p = target_at(side, both, heights[h]);
            if (push) {
                n += (size_t)append_key(json + n, cap - n, side, "start_contact", vec3_add(p, vec3_make(0, 3, 0)), "", first);
                first = 0;
            }
            n += (size_t)append_key(json + n, cap - n, side, "contact", p, push ? ", \"approach\": [0, -1, 0]" : "", first);
            first = 0;
        }
        n += (size_t)snprintf(json + n, cap - n, "], \"events\": [{\"event\": \"%s\", \"label\": \"contact\", \"joint\": \"%s\", \"object\": \"%d\"}]}",
                              strcmp(action, "pick") == 0 ? "attach" : "detach", both || right ? "Hand_R" : "Hand_L", h);
    }
    snprintf(json + n, cap - n, "]}\n");
}

/* Each action of the plan: the hands at their targets (within 2 cm) at their
 * labels, labels in order, and the sidecar saying what was composed. */
static void check_hand_plan(const char *action, const char *hand)
{
    char json[8192];
    hand_plan(action, hand, json, sizeof json);
    result r;
    synth_json(json, &r);
    assert_int_equal(r.sc.nactions, 3);
    int both = strcmp(hand, "both") == 0, right = strcmp(hand, "right") == 0;
    int push = strcmp(action, "insert") == 0 || strcmp(action, "screw") == 0;
    static const double heights[3] = {30, 90, 160};
    for (int h = 0; h < 3; h++) {
        const sidecar_action *a = &r.sc.actions[h];
        int s = label_frame(a, "start_contact"), c = label_frame(a, "contact"), e = label_frame(a, "end_contact");
        assert_true(a->first <= s && s <= c && c <= e && e < a->last);
        assert_non_null(a->composition);
        for (int side = 0; side < 2; side++) {
            if (!both && side != right) continue;
            vec3 t = target_at(side, both, heights[h]);
            vec3 at_c = joint_at(&r, c, hand_joint(side));
            double err = vec3_dist(at_c, t);
            double err_s = push ? vec3_dist(joint_at(&r, s, hand_joint(side)), vec3_add(t, vec3_make(0, 3, 0))) : 0;
            printf("%-6s %-5s %3.0f cm  %s: contact %.2f cm off%s", action, hand, heights[h], hand_joint(side), err,
                   push ? "" : "\n");
            if (push) printf(", start_contact %.2f cm off\n", err_s);
            assert_true(err <= 2.0);
            assert_true(err_s <= 2.0);
            /* the approach: 0.1 s before start_contact the hand is still above the target */
            if (push) assert_true(joint_at(&r, s - 3, hand_joint(side)).y > t.y + 3.0);
        }
        assert_int_equal(a->nevents, 1);
        assert_int_equal(a->events[0].frame, c);
    }
    result_free(&r);
}

static void test_pick_each_hand_and_height(void **state)
{
    (void)state;
    check_hand_plan("pick", "right");
    check_hand_plan("pick", "left");
    check_hand_plan("pick", "both");
}

static void test_place_each_hand_and_height(void **state)
{
    (void)state;
    check_hand_plan("place", "right");
    check_hand_plan("place", "left");
    check_hand_plan("place", "both");
}

static void test_insert_each_hand_and_height(void **state)
{
    (void)state;
    check_hand_plan("insert", "right");
    check_hand_plan("insert", "left");
    check_hand_plan("insert", "both");
}

/* Screwing: the hand stays at the hole while the forearm turns (twice here). */
static void test_screw_each_hand_and_height(void **state)
{
    (void)state;
    check_hand_plan("screw", "right");
    check_hand_plan("screw", "left");
    check_hand_plan("screw", "both");
    char json[8192];
    hand_plan("screw", "left", json, sizeof json);
    result r;
    synth_json(json, &r);
    const sidecar_action *a = &r.sc.actions[1];
    int c = label_frame(a, "contact"), e = label_frame(a, "end_contact");
    int fore = skel_find(&r.skel, "LowerArm_L");
    double turned = 0;
    vec3 hand_c = joint_at(&r, c, "Hand_L");
    double drift = 0;
    for (int f = c; f <= e; f++) {
        turned = fmax(turned, quat_angle_between(motion_rot(&r.mo, c)[fore], motion_rot(&r.mo, f)[fore]));
        drift = fmax(drift, vec3_dist(joint_at(&r, f, "Hand_L"), hand_c));
    }
    printf("screw: forearm turns up to %.1f deg, wrist moves %.2f cm over %d frames\n", turned / GEOM_DEG, drift, e - c);
    assert_true(turned > 30 * GEOM_DEG);
    assert_true(drift < 1.0);
    result_free(&r);
}

/* Transfer: both hands meet at the point at contact; events there. */
static void test_transfer_hands_meet(void **state)
{
    (void)state;
    const char *json = HEADER
        "{\"action\": \"transfer\", \"hand\": \"left\", \"constraints\": ["
        "{\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\", \"position\": [-4, 105, 32]},"
        "{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [4, 105, 32]}],"
        "\"events\": [{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"1\"},"
        "{\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"1\"}]}]}";
    result r;
    synth_json(json, &r);
    const sidecar_action *a = &r.sc.actions[0];
    int c = label_frame(a, "contact");
    double el = vec3_dist(joint_at(&r, c, "Hand_L"), vec3_make(4, 105, 32));
    double er = vec3_dist(joint_at(&r, c, "Hand_R"), vec3_make(-4, 105, 32));
    printf("transfer: left %.2f cm, right %.2f cm off at contact (frame %d of %d-%d)\n", el, er, c, a->first, a->last);
    assert_true(el <= 2.0 && er <= 2.0);
    assert_int_equal(a->nevents, 2);
    assert_int_equal(a->events[0].frame, c);
    /* the hands come back: at the end they are far from the meeting point again */
    assert_true(vec3_dist(joint_at(&r, a->last, "Hand_L"), vec3_make(4, 105, 32)) > 15.0);
    result_free(&r);
}

/* How far the gaze at the end of an action is off a target: the gaze is the direction the worker looks at
 * the start (+Z), carried by the head's rotation. */
static double gaze_off_deg(const result *r, const sidecar_action *a, vec3 target)
{
    int head = skel_find(&r->skel, "Head");
    vec3 g0[SKEL_MAX_JOINTS], g1[SKEL_MAX_JOINTS];
    quat q0[SKEL_MAX_JOINTS], q1[SKEL_MAX_JOINTS];
    fk_frame(&r->skel, &r->mo, 0, g0, q0);
    fk_frame(&r->skel, &r->mo, a->last, g1, q1);
    vec3 axis = quat_rotate(quat_conj(q0[head]), vec3_make(0, 0, 1));
    vec3 gaze = quat_rotate(q1[head], axis), to = vec3_norm(vec3_sub(target, g1[head]));
    return acos(fmin(1.0, vec3_dot(vec3_norm(gaze), to))) / GEOM_DEG;
}

/* The facing of the hips (from the left to the right thigh) at a frame, in degrees about +Y. */
static double facing_deg(const result *r, int frame)
{
    vec3 l = joint_at(r, frame, "UpperLeg_L"), rt = joint_at(r, frame, "UpperLeg_R");
    return atan2(-(l.z - rt.z), l.x - rt.x) / GEOM_DEG;
}

/* Look at: the gaze points at the target; a point within reach of the neck is looked at without turning. */
static void test_look_at_turns_the_head(void **state)
{
    (void)state;
    const char *json = HEADER "{\"action\": \"look_at\", \"params\": {\"look_at\": [80, 120, 120], \"duration_s\": 1.5}}]}";
    result r;
    synth_json(json, &r);
    const sidecar_action *a = &r.sc.actions[0];
    double off = gaze_off_deg(&r, a, vec3_make(80, 120, 120));
    double turned = remainder(facing_deg(&r, a->last) - facing_deg(&r, 0), 360);
    printf("look_at: gaze %.1f deg off the target at the end of the action; body turned %.1f deg\n", off, turned);
    assert_true(off < 8.0);
    assert_true(fabs(turned) < 10.0);
    assert_null(strstr(a->composition, "steps on the spot"));
    result_free(&r);
}

/* Look at a point behind the shoulder: the worker first steps round towards it, the neck takes the rest. */
static void test_look_behind_turns_the_body(void **state)
{
    (void)state;
    const char *json = HEADER "{\"action\": \"look_at\", \"params\": {\"look_at\": [150, 150, -40]}}]}";
    result r;
    synth_json(json, &r);
    const sidecar_action *a = &r.sc.actions[0];
    double off = gaze_off_deg(&r, a, vec3_make(150, 150, -40));
    double turned = remainder(facing_deg(&r, a->last) - facing_deg(&r, 0), 360);
    /* the target is atan2(150, -40) = 105 deg to the side; the body turns until 20 deg are left to the neck */
    printf("look behind: body turned %.1f deg (85 planned), gaze %.1f deg off the target\n", turned, off);
    assert_true(fabs(fabs(turned) - 85.0) < 10.0);
    assert_true(off < 8.0);
    assert_non_null(strstr(a->composition, "steps on the spot"));
    result_free(&r);
}

/* Turn in place: the facing changes by the angle, the hips stay, the feet step. */
static void test_turn_in_place(void **state)
{
    (void)state;
    const char *json = HEADER "{\"action\": \"turn\", \"params\": {\"angle_deg\": 90}},"
                              "{\"action\": \"turn\", \"params\": {\"angle_deg\": -45}}]}";
    result r;
    synth_json(json, &r);
    int mid = r.sc.actions[0].last, end = r.sc.actions[1].last;
    double turn1 = remainder(facing_deg(&r, mid) - facing_deg(&r, 0), 360);
    double turn2 = remainder(facing_deg(&r, end) - facing_deg(&r, 0), 360);
    vec3 h0 = joint_at(&r, 0, "Hips"), h2 = joint_at(&r, end, "Hips");
    printf("turn: %.1f deg then %.1f deg in all (90, 45); hips moved %.2f cm\n", turn1, turn2,
           hypot(h2.x - h0.x, h2.z - h0.z));
    assert_true(fabs(turn1 - 90) < 3 && fabs(turn2 - 45) < 3);
    assert_true(hypot(h2.x - h0.x, h2.z - h0.z) < 3.0);
    assert_int_equal(r.sc.actions[0].prims[0].origin, SIDECAR_COMPOSED);
    result_free(&r);
}

/* Carry with both hands: the hands keep the object's width between them while
 * walking; one hand then inserts the object, going on from where it held it
 * (not from where the captured reach has the hand). */
static void test_carry_both_hands_keeps_the_object(void **state)
{
    (void)state;
    const char *json = HEADER
        "{\"action\": \"pick\", \"hand\": \"both\", \"constraints\": ["
        "{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [15, 90, 40]},"
        "{\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\", \"position\": [-15, 90, 40]}],"
        "\"events\": [{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"9\"},"
        "{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"9\"}]},"
        "{\"action\": \"carry\", \"hand\": \"both\", \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\","
        "\"points\": [[0, null, 0], [0, null, 150], [0, null, 300]]}]},"
        "{\"action\": \"insert\", \"hand\": \"left\", \"constraints\": ["
        "{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [18, 95, 340]}],"
        "\"events\": [{\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"9\"}]}]}";
    result r;
    synth_json(json, &r);
    const sidecar_action *pick = &r.sc.actions[0], *carry = &r.sc.actions[1], *insert = &r.sc.actions[2];
    int e = label_frame(pick, "end_contact");
    double worst = 0;
    for (int f = e; f <= carry->last; f++)
        worst = fmax(worst, fabs(vec3_dist(joint_at(&r, f, "Hand_L"), joint_at(&r, f, "Hand_R")) - 30.0));
    vec3 hips = joint_at(&r, carry->last, "Hips");
    printf("carry: hands' distance off the object's 30 cm by %.2f cm at worst; hips end %.1f cm from the path's end\n",
           worst, hypot(hips.x, hips.z - 300));
    assert_true(worst < 2.0);
    assert_true(hypot(hips.x, hips.z - 300) < 5.0);
    assert_non_null(carry->composition);
    /* relative to the hips: the arms' own motion, whatever the walk's end does */
    double step = 0;
    for (int f = carry->last - 5; f < label_frame(insert, "start_contact"); f++)
        for (int side = 0; side < 2; side++) {
            vec3 now = vec3_sub(joint_at(&r, f, hand_joint(side)), joint_at(&r, f, "Hips"));
            vec3 next = vec3_sub(joint_at(&r, f + 1, hand_joint(side)), joint_at(&r, f + 1, "Hips"));
            step = fmax(step, vec3_dist(now, next));
        }
    printf("carry then insert: the hands move %.1f cm per frame at most, relative to the hips, from the carry into "
           "the reach\n", step);
    assert_true(step < 6.0);
    result_free(&r);
}

/* A walk shorter than any captured step: stepped on the spot, ending on the path's end and facing. */
static void test_short_walk_steps_on_the_spot(void **state)
{
    (void)state;
    const char *json = HEADER "{\"action\": \"walk\", \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\","
                              "\"points\": [[0, null, 0], [-18, null, 12]], \"end_facing_deg\": 30}]}]}";
    result r;
    synth_json(json, &r);
    const sidecar_action *a = &r.sc.actions[0];
    vec3 h = joint_at(&r, a->last, "Hips");
    double off = hypot(h.x + 18, h.z - 12);
    printf("short walk: hips end %.2f cm from the target, %s\n", off, a->prims[0].name);
    assert_true(off < 3.0);
    assert_int_equal(a->prims[0].origin, SIDECAR_COMPOSED);
    assert_true(fabs(a->constraints[0].facing_error_deg) < 3.0);
    result_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pick_each_hand_and_height),
        cmocka_unit_test(test_place_each_hand_and_height),
        cmocka_unit_test(test_insert_each_hand_and_height),
        cmocka_unit_test(test_screw_each_hand_and_height),
        cmocka_unit_test(test_transfer_hands_meet),
        cmocka_unit_test(test_look_at_turns_the_head),
        cmocka_unit_test(test_look_behind_turns_the_body),
        cmocka_unit_test(test_turn_in_place),
        cmocka_unit_test(test_carry_both_hands_keeps_the_object),
        cmocka_unit_test(test_short_walk_steps_on_the_spot),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
