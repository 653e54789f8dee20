/* The constraint IR: reading, validation messages with their positions,
 * morphablegraphs import, joint resolution and the deterministic writer. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <unistd.h>

#include "runtime/core/fileio.h"

#include "runtime/synth/ir.h"

/* A plan in exactly the writer's format: reading and re-writing it must give
 * these bytes back. */
static const char canonical_plan[] =
    "{\n"
    "  \"format\": \"motionc-ir\",\n"
    "  \"version\": 1,\n"
    "  \"units\": \"cm\",\n"
    "  \"up\": \"y\",\n"
    "  \"start\": {\"position\": [-120, 0, 35.5], \"facing_deg\": -90},\n"
    "  \"actions\": [\n"
    "    {\n"
    "      \"action\": \"walk\",\n"
    "      \"source\": {\"file\": \"cell.wi\", \"line\": 3, \"column\": 1, \"text\": \"walk to the \\\"shelf\\\".\"},\n"
    "      \"constraints\": [\n"
    "        {\n"
    "          \"type\": \"trajectory\",\n"
    "          \"joint\": \"Hips\",\n"
    "          \"points\": [\n"
    "            [-120, null, 35.5],\n"
    "            [0, null, 80],\n"
    "            [150, null, 120.25]\n"
    "          ],\n"
    "          \"end_facing_deg\": 90\n"
    "        }\n"
    "      ]\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"pick\",\n"
    "      \"hand\": \"right\",\n"
    "      \"source\": {\"file\": \"cell.wi\", \"line\": 4, \"column\": 1, \"text\": \"pick the Schraube M6 – verzinkt.\"},\n"
    "      \"object\": {\"id\": \"7\", \"name\": \"Schraube M6 – verzinkt\"},\n"
    "      \"target\": {\"id\": \"2\", \"name\": \"shelf\"},\n"
    "      \"constraints\": [\n"
    "        {\n"
    "          \"type\": \"keyframe\",\n"
    "          \"joint\": \"Hand_R\",\n"
    "          \"label\": \"contact\",\n"
    "          \"position\": [190, 95.5, 140],\n"
    "          \"orientation\": [0.707107, 0, 0.707107, 0],\n"
    "          \"time_s\": 1.1\n"
    "        }\n"
    "      ],\n"
    "      \"events\": [\n"
    "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"7\"}\n"
    "      ]\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"transfer\",\n"
    "      \"hand\": \"left\",\n"
    "      \"object\": {\"id\": \"7\"},\n"
    "      \"constraints\": [\n"
    "        {\n"
    "          \"type\": \"keyframe\",\n"
    "          \"joint\": \"Hand_L\",\n"
    "          \"label\": \"contact\",\n"
    "          \"position\": [170, 110, null]\n"
    "        }\n"
    "      ],\n"
    "      \"events\": [\n"
    "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"7\"},\n"
    "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"7\"}\n"
    "      ]\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"insert\",\n"
    "      \"hand\": \"left\",\n"
    "      \"object\": {\"id\": \"7\"},\n"
    "      \"target\": {\"id\": \"12\", \"name\": \"fixture A\"},\n"
    "      \"constraints\": [\n"
    "        {\n"
    "          \"type\": \"keyframe\",\n"
    "          \"joint\": \"Hand_L\",\n"
    "          \"label\": \"start_contact\",\n"
    "          \"position\": [200, 100, 150],\n"
    "          \"time_s\": 0.8\n"
    "        },\n"
    "        {\n"
    "          \"type\": \"keyframe\",\n"
    "          \"joint\": \"Hand_L\",\n"
    "          \"label\": \"contact\",\n"
    "          \"position\": [200, 92, 150],\n"
    "          \"direction\": [0, -1, 0],\n"
    "          \"time_s\": 1.4,\n"
    "          \"approach\": [0, -1, 0]\n"
    "        }\n"
    "      ],\n"
    "      \"events\": [\n"
    "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"7\"}\n"
    "      ]\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"screw\",\n"
    "      \"hand\": \"right\",\n"
    "      \"object\": {\"id\": \"8\", \"name\": \"bolt M8\"},\n"
    "      \"target\": {\"id\": \"12\"},\n"
    "      \"tool\": {\"id\": \"9\", \"name\": \"screwdriver\"},\n"
    "      \"params\": {\"turns\": 4.5},\n"
    "      \"constraints\": [\n"
    "        {\n"
    "          \"type\": \"keyframe\",\n"
    "          \"joint\": \"Hand_R\",\n"
    "          \"label\": \"contact\",\n"
    "          \"position\": [205, 95, 150]\n"
    "        }\n"
    "      ]\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"look_at\",\n"
    "      \"object\": {\"id\": \"12\"},\n"
    "      \"params\": {\"duration_s\": 0.6, \"look_at\": [200, 92, 150]}\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"sidestep\",\n"
    "      \"params\": {\"distance_cm\": 40, \"direction\": \"left\"}\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"turn\",\n"
    "      \"params\": {\"angle_deg\": -135}\n"
    "    },\n"
    "    {\n"
    "      \"action\": \"wait\",\n"
    "      \"params\": {\"duration_s\": 1.25}\n"
    "    }\n"
    "  ]\n"
    "}\n";

static int parse_text(const char *text, ir_plan *p, diag_sink *d)
{
    return ir_parse("plan.json", text, strlen(text), p, d);
}

/* ir_write into a heap string (caller frees). */
static char *write_to_string(const ir_plan *p)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *fp = open_memstream(&buf, &len);
    assert_non_null(fp);
    assert_int_equal(ir_write(p, fp), 0);
    fclose(fp);
    return buf;
}

static void assert_point(const ir_point *p, double x, double y, double z, unsigned mask)
{
    assert_int_equal(p->mask, mask);
    if (mask & IR_AXIS_X) assert_true(fabs(p->p.x - x) < 1e-9);
    if (mask & IR_AXIS_Y) assert_true(fabs(p->p.y - y) < 1e-9);
    if (mask & IR_AXIS_Z) assert_true(fabs(p->p.z - z) < 1e-9);
}

static void test_canonical_round_trip(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    ir_plan p;
    assert_int_equal(parse_text(canonical_plan, &p, &d), 0);
    assert_int_equal(d.count, 0);
    assert_int_equal(p.origin, IR_FROM_MOTIONC);
    assert_int_equal(p.nactions, 9);
    assert_true(p.start_position.x == -120 && p.start_position.z == 35.5 && p.start_facing_deg == -90);

    const ir_action *walk = &p.actions[0];
    assert_int_equal(walk->kind, IR_WALK);
    assert_string_equal(walk->source.file, "cell.wi");
    assert_int_equal(walk->source.line, 3);
    assert_string_equal(walk->source.text, "walk to the \"shelf\".");
    assert_int_equal(walk->constraints[0].kind, IR_TRAJECTORY);
    assert_int_equal(walk->constraints[0].traj.npoints, 3);
    assert_point(&walk->constraints[0].traj.points[2], 150, 0, 120.25, IR_AXIS_X | IR_AXIS_Z);
    assert_true(walk->constraints[0].traj.has_end_facing && walk->constraints[0].traj.end_facing_deg == 90);

    const ir_action *pick = &p.actions[1];
    assert_int_equal(pick->kind, IR_PICK);
    assert_int_equal(pick->hand, IR_HAND_RIGHT);
    assert_string_equal(pick->object.name, "Schraube M6 \u2013 verzinkt");
    const ir_keyframe *k = &pick->constraints[0].key;
    assert_string_equal(k->label, IR_LABEL_CONTACT);
    assert_point(&k->position, 190, 95.5, 140, IR_AXIS_ALL);
    assert_true(k->has_orientation && fabs(k->orientation.y - 0.707107) < 1e-12);
    assert_true(k->has_time && k->time_s == 1.1);
    assert_int_equal(pick->nevents, 1);
    assert_int_equal(pick->events[0].kind, IR_EVENT_ATTACH);
    assert_string_equal(pick->events[0].object, "7");

    assert_point(&p.actions[2].constraints[0].key.position, 170, 110, 0, IR_AXIS_X | IR_AXIS_Y);
    assert_int_equal(p.actions[2].nevents, 2);
    const ir_keyframe *ins = &p.actions[3].constraints[1].key;
    assert_true(ins->has_direction && ins->has_approach && ins->approach.y == -1);
    assert_string_equal(p.actions[4].tool.name, "screwdriver");
    assert_true(p.actions[4].params.present == IR_PARAM_TURNS && p.actions[4].params.turns == 4.5);
    assert_true(p.actions[5].params.look_at.y == 92);
    assert_int_equal(p.actions[6].params.direction, IR_SIDE_LEFT);
    assert_true(p.actions[7].params.angle_deg == -135);

    char *again = write_to_string(&p);
    assert_string_equal(again, canonical_plan);
    free(again);
    ir_free(&p);
    diag_sink_free(&d);
}

/* A plan built the way the compiler's lowering builds it survives writing and reading. */
static void test_built_plan_round_trip(void **state)
{
    (void)state;
    ir_plan p;
    ir_plan_init(&p, "built");
    p.start_facing_deg = 180;
    ir_action *a = ir_add_action(&p, IR_WALK);
    assert_non_null(a);
    assert_int_equal(ir_set_source(a, "cell.wi", 2, 1, "walk to the table."), 0);
    const ir_point path[] = {ir_point_floor(0, 0), ir_point_floor(-100.123456789, 0), ir_point_floor(-200, 50)};
    ir_constraint *t = ir_add_trajectory(a, "Hips", path, 3);
    assert_non_null(t);
    t->traj.has_end_facing = 1;
    t->traj.end_facing_deg = 1.0 / 3.0;
    a = ir_add_action(&p, IR_PLACE);
    a->hand = IR_HAND_BOTH;
    assert_int_equal(ir_set_object_ref(&a->object, "4", "crate"), 0);
    assert_non_null(ir_add_keyframe(a, "Hand_L", "contact", ir_point_xyz(vec3_make(-220, 75, 70))));
    assert_non_null(ir_add_keyframe(a, "Hand_R", "contact", ir_point_xyz(vec3_make(-220, 75, 30))));
    assert_non_null(ir_add_event(a, IR_EVENT_DETACH, "contact", "Hand_L", "4"));
    assert_non_null(ir_add_event(a, IR_EVENT_DETACH, "contact", "Hand_R", "4"));
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(ir_validate(&p, &d), 0);

    char *text = write_to_string(&p);
    /* rounding to 1e-6 is part of the format */
    assert_non_null(strstr(text, "[-100.123457, null, 0]"));
    assert_non_null(strstr(text, "\"end_facing_deg\": 0.333333"));
    ir_plan q;
    assert_int_equal(parse_text(text, &q, &d), 0);
    assert_int_equal(q.nactions, 2);
    assert_true(fabs(q.actions[0].constraints[0].traj.points[1].p.x + 100.123457) < 1e-9);
    assert_int_equal(q.actions[1].hand, IR_HAND_BOTH);
    assert_int_equal(q.actions[1].nevents, 2);
    char *again = write_to_string(&q);
    assert_string_equal(again, text);

    /* ir_write_file writes the same bytes */
    const char *path_out = test_tmp_path("built.json");
    assert_int_equal(ir_write_file(&p, path_out, &d), 0);
    ir_plan r;
    assert_int_equal(ir_read_file(path_out, &r, &d), 0);
    char *from_file = write_to_string(&r);
    assert_string_equal(from_file, text);
    free(from_file);
    ir_free(&r);
    free(again);
    free(text);
    ir_free(&q);
    ir_free(&p);
    diag_sink_free(&d);
}

#define HEAD "{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\",\n \"actions\": [\n"
#define TAIL "\n]}\n"

typedef struct {
    const char *text;
    const char *first_error;
    size_t errors;
} error_case;

static const error_case error_cases[] = {
    /* unknown action */
    {HEAD "  {\"action\": \"jump\"}" TAIL,
     "plan.json:3:14: error: actions[0].action: unknown action \"jump\" (expected walk, carry, pick, place, "
     "insert, screw, transfer, look_at, sidestep, turn or wait)",
     1},
    /* a position that is not three numbers */
    {HEAD "  {\"action\": \"pick\", \"hand\": \"right\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\",\n"
          "                    \"position\": [30, \"high\", 40]}]}" TAIL,
     "plan.json:5:33: error: actions[0].constraints[0].position: expected an array of 3 numbers (null = "
     "unconstrained)",
     1},
    /* keyframe without position */
    {HEAD "  {\"action\": \"place\", \"hand\": \"left\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\"}]}" TAIL,
     "plan.json:4:20: error: actions[0].constraints[0]: keyframe constraint without \"position\"", 1},
    /* ... or with no constrained axis */
    {HEAD "  {\"action\": \"place\", \"hand\": \"left\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\",\n"
          "                    \"position\": [null, null, null]}]}" TAIL,
     "plan.json:5:33: error: actions[0].constraints[0].position: keyframe constraint without a position", 1},
    /* pick without a hand */
    {HEAD "  {\"action\": \"screw\", \"hand\": \"right\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\", "
          "\"position\": [40, 100, 30]}]},\n"
          "  {\"action\": \"pick\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\", "
          "\"position\": [40, 100, 30]}]}" TAIL,
     "plan.json:5:3: error: actions[1].hand: pick needs a hand (left, right or both)", 1},
    /* two positions for one joint (named two ways) at one label */
    {HEAD "  {\"action\": \"pick\", \"hand\": \"right\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_R\", \"label\": \"contact\", \"position\": [30, 100, 40]},\n"
          "    {\"type\": \"keyframe\", \"joint\": \"RightHand\", \"label\": \"contact\", \"position\": [30, 100, 55]}]}"
          TAIL,
     "plan.json:5:80: error: actions[0].constraints[1].position: contradicts constraints[0]: joint RightHand at "
     "\"contact\" 15.0 cm apart",
     1},
    /* negative duration */
    {HEAD "  {\"action\": \"wait\", \"params\": {\"duration_s\": -0.5}}" TAIL,
     "plan.json:3:47: error: actions[0].params.duration_s: negative duration -0.5 s", 1},
    /* keyframe times against the label order */
    {HEAD "  {\"action\": \"insert\", \"hand\": \"left\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"start_contact\", \"position\": [50, 90, 40],"
          " \"time_s\": 1.5},\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [50, 85, 40],"
          " \"time_s\": 1.0}]}" TAIL,
     "plan.json:5:101: error: actions[0].constraints[1].time_s: \"contact\" at 1 s is before \"start_contact\" at "
     "1.5 s (constraints[0])",
     1},
    /* empty trajectory */
    {HEAD "  {\"action\": \"walk\",\n"
          "   \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\", \"points\": []}]}" TAIL,
     "plan.json:4:70: error: actions[0].constraints[0].points: empty trajectory (at least one point is needed)", 1},
    /* NaN is not JSON */
    {HEAD "  {\"action\": \"turn\", \"params\": {\"angle_deg\": NaN}}" TAIL,
     "plan.json:3:46: error: invalid JSON: invalid token near 'NaN'", 1},
    /* neither is a number beyond double range */
    {HEAD "  {\"action\": \"turn\", \"params\": {\"angle_deg\": 1e999}}" TAIL,
     "plan.json:3:46: error: invalid JSON: real number overflow near '1e999'", 1},
    /* duplicate members */
    {HEAD "  {\"action\": \"wait\", \"params\": {\"duration_s\": 1, \"duration_s\": 2}}" TAIL,
     "plan.json:3:50: error: invalid JSON: duplicate object key near '\"duration_s\"'", 1},
    /* misspelt member */
    {HEAD "  {\"action\": \"place\", \"hand\": \"left\",\n"
          "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\",\n"
          "                    \"positon\": [10, 80, 30]}]}" TAIL,
     "plan.json:5:32: error: actions[0].constraints[0].positon: unknown member", 2},
    /* a newer format version */
    {"{\"format\": \"motionc-ir\",\n \"version\": 2, \"units\": \"cm\", \"up\": \"y\", \"actions\": []}\n",
     "plan.json:2:13: error: version: unsupported IR version 2 (this motionc reads version 1)", 1},
    {"{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"m\", \"up\": \"y\", \"actions\": []}\n",
     "plan.json:1:49: error: units: expected \"cm\" (IR positions are centimetres)", 1},
    {"[1, 2]\n", "plan.json:1:1: error: expected an object (a motionc-ir plan or morphablegraphs input)", 1},
    /* orientation must be a unit quaternion, and not given with a direction */
    {HEAD "  {\"action\": \"pick\", \"hand\": \"left\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [30, 100, 40],\n"
          "     \"orientation\": [0.5, 0, 0, 0]}]}" TAIL,
     "plan.json:5:21: error: actions[0].constraints[0].orientation: not a unit quaternion (norm 0.5)", 1},
    {HEAD "  {\"action\": \"pick\", \"hand\": \"left\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [30, 100, 40],\n"
          "     \"orientation\": [1, 0, 0, 0], \"direction\": [0, 0, 1]}]}" TAIL,
     "plan.json:5:48: error: actions[0].constraints[0].direction: contradicts the orientation given too (give one "
     "of them)",
     1},
    /* events */
    {HEAD "  {\"action\": \"pick\", \"hand\": \"left\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [30, 100, 40]}],\n"
          "   \"events\": [{\"event\": \"attach\", \"label\": \"grasp\", \"joint\": \"Hand_L\", \"object\": \"3\"}]}"
          TAIL,
     "plan.json:5:15: error: actions[0].events[0].label: \"grasp\" is neither a standard label nor a keyframe label "
     "of this action",
     1},
    {HEAD "  {\"action\": \"pick\", \"hand\": \"left\", \"constraints\": [\n"
          "    {\"type\": \"keyframe\", \"joint\": \"Hand_L\", \"label\": \"contact\", \"position\": [30, 100, 40]}],\n"
          "   \"events\": [{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\"}]}" TAIL,
     "plan.json:5:15: error: actions[0].events[0]: attach without an object", 1},
    /* what each action needs, and parameters it does not take */
    {HEAD "  {\"action\": \"walk\", \"params\": {\"duration_s\": 3}}" TAIL,
     "plan.json:3:3: error: actions[0]: walk needs a trajectory constraint (the hips' path)", 1},
    {HEAD "  {\"action\": \"walk\", \"params\": {\"turns\": 3},\n"
          "   \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\", \"points\": [[0, null, 0], "
          "[200, null, 0]]}]}" TAIL,
     "plan.json:3:42: error: actions[0].params.turns: not a parameter of walk", 1},
    {HEAD "  {\"action\": \"sidestep\", \"params\": {\"distance_cm\": 30}}" TAIL,
     "plan.json:3:52: error: actions[0]: sidestep needs params.direction (left or right)", 1},
    {HEAD "  {\"action\": \"walk\", \"constraints\": [\n"
          "    {\"type\": \"trajectory\", \"joint\": \"Hips\", \"points\": [[0, null, 0], [200, null, 0]]},\n"
          "    {\"type\": \"trajectory\", \"joint\": \"root\", \"points\": [[0, null, 0], [0, null, 200]]}]}" TAIL,
     "plan.json:5:5: error: actions[0].constraints[1]: second trajectory for joint root (first: constraints[0])", 1},
    {HEAD "  {\"action\": \"carry\", \"hand\": \"middle\",\n"
          "   \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\", \"points\": [[0, null, 0]]}]}" TAIL,
     "plan.json:3:31: error: actions[0].hand: expected none, left, right or both", 1},
    /* columns count characters, not bytes, on a long minified line */
    {"{\"format\":\"motionc-ir\",\"version\":1,\"units\":\"cm\",\"up\":\"y\",\"actions\":[{\"action\":\"pick\","
     "\"hand\":\"right\",\"source\":{\"text\":\"Schraube \u2013 M6 nehmen\"},\"constraints\":[{\"type\":\"keyframe\","
     "\"joint\":\"Hand_R\",\"label\":\"contact\",\"position\":[1,2]}]}]}",
     "plan.json:1:222: error: actions[0].constraints[0].position: expected an array of 3 numbers (null = "
     "unconstrained)",
     1},
};

/* Each case's text is refused with its first error and error count, and nothing half-read is handed out. */
static void expect_error_cases(const error_case *cases, size_t ncases)
{
    for (size_t i = 0; i < ncases; i++) {
        diag_sink d;
        diag_sink_init(&d);
        ir_plan p;
        int rc = parse_text(cases[i].text, &p, &d);
        char buf[1024];
        diag_first_error(&d, buf, sizeof buf);
        if (rc != -1 || strcmp(buf, cases[i].first_error) != 0 || d.errors != cases[i].errors) {
            diag_print(&d, stderr);
            fail_msg("case %zu: rc %d, %zu errors, first:\n  %s\nexpected %zu errors, first:\n  %s", i, rc, d.errors,
                     buf, cases[i].errors, cases[i].first_error);
        }
        assert_int_equal(p.nactions, 0);
        assert_null(p.actions);
        diag_sink_free(&d);
    }
}

static void test_error_messages(void **state)
{
    (void)state;
    expect_error_cases(error_cases, sizeof error_cases / sizeof error_cases[0]);
}

/* Plans built in code have no JSON positions: errors point at the instruction. */
static void test_validate_built_plan(void **state)
{
    (void)state;
    ir_plan p;
    ir_plan_init(&p, "lowered");
    ir_action *a = ir_add_action(&p, IR_WALK);
    ir_set_source(a, "cell.wi", 4, 3, "walk to bin 3.");
    const ir_point path[] = {ir_point_floor(0, 0), ir_point_floor(NAN, 100)};
    ir_add_trajectory(a, "Hips", path, 2);
    a = ir_add_action(&p, IR_PICK);
    a->hand = IR_HAND_RIGHT;
    ir_add_keyframe(a, "Hand_R", "contact", ir_point_xyz(vec3_make(10, INFINITY, 20)));
    a = ir_add_action(&p, IR_WALK);
    ir_add_trajectory(a, "Hips", NULL, 0);
    a = ir_add_action(&p, (ir_action_kind)42);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(ir_validate(&p, &d), -1);
    assert_int_equal(d.errors, 4);
    char buf[512];
    const char *expected[] = {
        "cell.wi:4:3: error: actions[0].constraints[0].points[1]: component is NaN, infinite or out of range",
        "lowered: error: actions[1].constraints[0].position: component is NaN, infinite or out of range",
        "lowered: error: actions[2].constraints[0].points: empty trajectory (at least one point is needed)",
        "lowered: error: actions[3]: unknown action kind 42",
    };
    for (size_t i = 0; i < 4; i++) {
        diag_format(&d.items[i], buf, sizeof buf);
        assert_string_equal(buf, expected[i]);
    }
    /* an invalid plan is never written */
    const char *out = test_tmp_path("invalid.json");
    assert_int_equal(ir_write_file(&p, out, &d), -1);
    assert_int_equal(access(out, F_OK), -1);
    ir_free(&p);
    diag_sink_free(&d);
}

/* A Bandai-Namco-like skeleton cut down to the spine and the right arm. */
static void make_skeleton(skeleton *s)
{
    static const char *const names[] = {"joint_Root", "Hips",       "Spine",      "Chest",     "Neck",
                                        "Head",       "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R"};
    static const int parents[] = {-1, 0, 1, 2, 3, 4, 3, 6, 7, 8};
    assert_int_equal(skel_init(s, 10), 0);
    for (int j = 0; j < 10; j++) {
        snprintf(s->joints[j].name, SKEL_NAME_MAX, "%s", names[j]);
        s->joints[j].parent = parents[j];
        s->joints[j].offset = vec3_make(0, j ? 10 : 0, 0);
    }
}

static void test_resolve_joints(void **state)
{
    (void)state;
    const char *text = HEAD
        "  {\"action\": \"pick\", \"hand\": \"right\", \"constraints\": [\n"
        "    {\"type\": \"keyframe\", \"joint\": \"RightHand\", \"label\": \"contact\", \"position\": [30, 100, 40]},\n"
        "    {\"type\": \"keyframe\", \"joint\": \"head\", \"label\": \"contact\", \"position\": [0, 160, 10]},\n"
        "    {\"type\": \"keyframe\", \"joint\": \"LeftHand\", \"label\": \"contact\", \"position\": [-30, 100, 40]}],\n"
        "   \"events\": [{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_X\", \"object\": \"3\"}]}"
        TAIL;
    diag_sink d;
    diag_sink_init(&d);
    ir_plan p;
    assert_int_equal(parse_text(text, &p, &d), 0);
    skeleton s;
    make_skeleton(&s);
    assert_int_equal(ir_resolve_joints(&p, &s, &d), -1);
    assert_int_equal(d.errors, 2);
    char buf[512];
    diag_format(&d.items[0], buf, sizeof buf);
    assert_string_equal(buf, "plan.json:6:35: error: actions[0].constraints[2].joint: joint \"LeftHand\" is not in "
                             "the skeleton");
    diag_format(&d.items[1], buf, sizeof buf);
    assert_string_equal(buf, "plan.json:7:64: error: actions[0].events[0].joint: joint \"Hand_X\" is not in the "
                             "skeleton");
    assert_int_equal(p.actions[0].constraints[0].joint_index, 9);
    assert_int_equal(p.actions[0].constraints[1].joint_index, 5);
    assert_int_equal(p.actions[0].constraints[2].joint_index, -1);

    /* the other way round: model names on a CMU-named skeleton */
    snprintf(s.joints[1].name, SKEL_NAME_MAX, "Hips");
    snprintf(s.joints[9].name, SKEL_NAME_MAX, "RightHand");
    snprintf(s.joints[8].name, SKEL_NAME_MAX, "RightForeArm");
    assert_int_equal(ir_joint_lookup(&s, "Hand_R"), 9);
    assert_int_equal(ir_joint_lookup(&s, "rradius"), 8);
    assert_int_equal(ir_joint_lookup(&s, "LowerArm_R"), 8);
    assert_int_equal(ir_joint_lookup(&s, "Hand_L"), -1);
    assert_string_equal(ir_hand_joint(IR_HAND_LEFT), "Hand_L");
    assert_null(ir_hand_joint(IR_HAND_BOTH));
    skel_free(&s);
    ir_free(&p);
    diag_sink_free(&d);
}

/* morphablegraphs input as its users write it: CAD Z-up cm, generic joint names. */
static const char mg_plan[] =
    "{\n"
    "  \"startPose\": {\"position\": [-600, 200, 0], \"orientation\": [0, 0, 90]},\n"
    "  \"elementaryActions\": [\n"
    "    {\"action\": \"walk\", \"constraints\": [{\"joint\": \"Hips\", \"trajectoryConstraints\": [\n"
    "      {\"position\": [-600, 200, null]},\n"
    "      {\"position\": [-450, 120, null]},\n"
    "      {\"position\": [-300, 60, null], \"orientation\": [null, null, -90]}]}]},\n"
    "    {\"action\": \"pickRight\",\n"
    "     \"constraints\": [{\"joint\": \"RightHand\", \"keyframeConstraints\": [\n"
    "       {\"position\": [-250, 70, 92.5], \"orientation\": [null, null, null],\n"
    "        \"semanticAnnotation\": {\"keyframeLabel\": \"contact\", \"generated\": true}}]}],\n"
    "     \"keyframeAnnotations\": [{\"keyframe\": \"contact\", \"annotations\": [\n"
    "       {\"event\": \"attach\", \"parameters\": {\"joint\": \"RightHand\", \"target\": \"part_0815\"}}]}]},\n"
    "    {\"action\": \"carryRight\", \"constraints\": [{\"joint\": \"Hips\", \"trajectoryConstraints\": [\n"
    "      {\"position\": [-300, 60, null]}, {\"position\": [-100, -80, null]}]}]},\n"
    "    {\"action\": \"placeBoth\",\n"
    "     \"constraints\": [\n"
    "       {\"joint\": \"LeftHand\", \"keyframeConstraints\": [{\"position\": [-40, -100, 80], \"time\": 1.2,\n"
    "        \"orientation\": [1, 0, 0, 0], \"semanticAnnotation\": {\"keyframeLabel\": \"contact\"}}]},\n"
    "       {\"joint\": \"RightHand\", \"keyframeConstraints\": [{\"position\": [-40, -60, 80],\n"
    "        \"semanticAnnotation\": {\"keyframeLabel\": \"contact\"}}]}],\n"
    "     \"keyframeAnnotations\": [{\"keyframe\": \"contact\", \"annotations\": [\n"
    "       {\"event\": \"detach\", \"parameters\": {\"joint\": [\"LeftHand\", \"RightHand\"], \"target\": \"box\"}},\n"
    "       {\"event\": \"scaleMotion\", \"parameters\": {}}]}]},\n"
    "    {\"action\": \"sidestepLeft\", \"constraints\": [{\"joint\": \"Hips\", \"trajectoryConstraints\": [\n"
    "      {\"position\": [-100, -80, null]}, {\"position\": [-100, -40, null]}]}]}\n"
    "  ],\n"
    "  \"session\": \"1.0\", \"outputMode\": \"Unity\"\n"
    "}\n";

static void test_morphablegraphs_import(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    ir_plan p;
    assert_int_equal(parse_text(mg_plan, &p, &d), 0);
    assert_int_equal(d.errors, 0);
    assert_int_equal(d.warnings, 1); /* scaleMotion is not an event motionc knows */
    assert_int_equal(p.origin, IR_FROM_MORPHABLEGRAPHS);
    assert_int_equal(p.nactions, 5);
    /* (x, y, z) CAD -> (x, z, -y) BVH, floor point under the hips */
    assert_true(p.start_position.x == -600 && p.start_position.y == 0 && p.start_position.z == -200);
    assert_true(p.start_facing_deg == 90);

    const ir_action *walk = &p.actions[0];
    assert_int_equal(walk->kind, IR_WALK);
    const ir_trajectory *t = &walk->constraints[0].traj;
    assert_int_equal(t->npoints, 3);
    assert_point(&t->points[1], -450, 0, -120, IR_AXIS_X | IR_AXIS_Z);
    assert_true(t->has_end_facing && t->end_facing_deg == -90);

    const ir_action *pick = &p.actions[1];
    assert_int_equal(pick->kind, IR_PICK);
    assert_int_equal(pick->hand, IR_HAND_RIGHT);
    assert_string_equal(pick->constraints[0].joint, "RightHand");
    assert_point(&pick->constraints[0].key.position, -250, 92.5, -70, IR_AXIS_ALL);
    assert_false(pick->constraints[0].key.has_orientation);
    assert_int_equal(pick->nevents, 1);
    assert_string_equal(pick->events[0].object, "part_0815");
    assert_string_equal(pick->object.id, "part_0815");

    assert_int_equal(p.actions[2].kind, IR_CARRY);
    assert_int_equal(p.actions[2].hand, IR_HAND_RIGHT);
    const ir_action *place = &p.actions[3];
    assert_int_equal(place->kind, IR_PLACE);
    assert_int_equal(place->hand, IR_HAND_BOTH);
    assert_int_equal(place->nconstraints, 2);
    assert_true(place->constraints[0].key.has_time && place->constraints[0].key.time_s == 1.2);
    assert_true(place->constraints[0].key.has_orientation && place->constraints[0].key.orientation.w == 1);
    assert_int_equal(place->nevents, 2); /* one detach per hand */
    assert_string_equal(place->events[1].joint, "RightHand");
    assert_int_equal(place->events[1].kind, IR_EVENT_DETACH);
    assert_int_equal(p.actions[4].kind, IR_SIDESTEP);
    assert_int_equal(p.actions[4].params.direction, IR_SIDE_LEFT);
    assert_int_equal(p.actions[4].hand, IR_HAND_NONE);

    /* generic names resolve on the model skeleton */
    skeleton s;
    make_skeleton(&s);
    assert_int_equal(ir_resolve_joints(&p, &s, &d), -1); /* LeftHand is not in the cut-down skeleton */
    assert_int_equal(d.errors, 2); /* its keyframe and its detach event */
    char buf[512];
    assert_string_equal(diag_first_error(&d, buf, sizeof buf),
                        "plan.json:18:18: error: actions[3].constraints[0].joint: joint \"LeftHand\" is not in the "
                        "skeleton");
    assert_int_equal(pick->constraints[0].joint_index, 9);
    skel_free(&s);

    /* converted, it is an ordinary IR plan */
    char *text = write_to_string(&p);
    ir_plan q;
    assert_int_equal(parse_text(text, &q, &d), 0);
    char *again = write_to_string(&q);
    assert_string_equal(again, text);
    free(again);
    free(text);
    ir_free(&q);
    ir_free(&p);
    diag_sink_free(&d);
}

static void test_morphablegraphs_errors(void **state)
{
    (void)state;
    static const error_case cases[] = {
        {"{\"elementaryActions\": [\n  {\"action\": \"retrieveRight\"}]}",
         "plan.json:2:14: error: elementaryActions[0].action: unknown morphablegraphs action \"retrieveRight\"", 1},
        {"{\"elementaryActions\": [\n  {\"action\": \"pickLeft\", \"constraints\": [{\"joint\": \"LeftHand\",\n"
         "   \"keyframeConstraints\": [{\"position\": [1, 2, 3]}]}]}]}",
         "plan.json:3:28: error: elementaryActions[0].constraints[0].keyframeConstraints[0]: expected a string "
         "semanticAnnotation.keyframeLabel",
         1},
        /* semantic errors come after conversion and name IR paths at the input's positions */
        {"{\"elementaryActions\": [\n  {\"action\": \"pick\", \"constraints\": [{\"joint\": \"LeftHand\",\n"
         "   \"keyframeConstraints\": [{\"position\": [1, 2, 3], \"semanticAnnotation\": {\"keyframeLabel\": "
         "\"contact\"}}]}]}]}",
         "plan.json:2:14: error: actions[0].hand: pick needs a hand (left, right or both)", 1},
    };
    expect_error_cases(cases, sizeof cases / sizeof cases[0]);
}

static void test_read_file_errors(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    ir_plan p;
    const char *missing = test_tmp_path("no-such-plan.json");
    assert_int_equal(ir_read_file(missing, &p, &d), -1);
    assert_int_equal(p.nactions, 0);
    const char *path = test_tmp_path("bad.json");
    test_write_file(path, HEAD "  {\"action\": \"wait\"}" TAIL);
    assert_int_equal(ir_read_file(path, &p, &d), -1);
    char expected[600], got[600];
    snprintf(expected, sizeof expected, "%s:3:3: error: actions[0]: wait needs params.duration_s", path);
    diag_format(&d.items[1], got, sizeof got);
    assert_string_equal(got, expected);
    diag_sink_free(&d);
}

/* The example plans for the benchmark: valid, in the writer's format, and
 * covering what the benchmark promises (walks of 2-8 m, hand targets at
 * 0.2-1.8 m). */
static void test_example_plans(void **state)
{
    (void)state;
    DIR *dir = opendir("examples/ir");
    assert_non_null(dir);
    int walks = 0, hand_targets = 0;
    struct dirent *e;
    while ((e = readdir(dir))) {
        size_t n = strlen(e->d_name);
        if (n < 6 || strcmp(e->d_name + n - 5, ".json") != 0) continue;
        char path[512], *text;
        size_t len;
        snprintf(path, sizeof path, "examples/ir/%s", e->d_name);
        diag_sink d;
        diag_sink_init(&d);
        ir_plan p;
        assert_int_equal(file_read_all(path, IR_MAX_FILE_BYTES, &text, &len, &d), 0);
        if (ir_parse(path, text, len, &p, &d)) {
            diag_print(&d, stderr);
            fail_msg("%s does not read", path);
        }
        char *again = write_to_string(&p);
        if (strcmp(again, text) != 0) fail_msg("%s is not in the writer's format", path);
        for (size_t i = 0; i < p.nactions; i++) {
            const ir_action *a = &p.actions[i];
            for (size_t j = 0; j < a->nconstraints; j++) {
                const ir_constraint *c = &a->constraints[j];
                if (c->kind == IR_KEYFRAME && (a->kind == IR_PICK || a->kind == IR_PLACE)) {
                    assert_true(c->key.position.p.y >= 20 && c->key.position.p.y <= 180);
                    hand_targets++;
                }
                if (c->kind == IR_TRAJECTORY && strncmp(e->d_name, "walk_", 5) == 0) {
                    double length = 0;
                    for (size_t k = 1; k < c->traj.npoints; k++)
                        length += vec3_dist(c->traj.points[k].p, c->traj.points[k - 1].p);
                    assert_true(length >= 195 && length <= 805);
                    walks++;
                }
            }
        }
        free(again);
        free(text);
        ir_free(&p);
        diag_sink_free(&d);
    }
    closedir(dir);
    assert_true(walks >= 5);
    assert_true(hand_targets >= 8);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_canonical_round_trip),   cmocka_unit_test(test_built_plan_round_trip),
        cmocka_unit_test(test_error_messages),         cmocka_unit_test(test_validate_built_plan),
        cmocka_unit_test(test_resolve_joints),         cmocka_unit_test(test_morphablegraphs_import),
        cmocka_unit_test(test_morphablegraphs_errors), cmocka_unit_test(test_read_file_errors),
        cmocka_unit_test(test_example_plans),
    };
    return cmocka_run_group_tests_name("ir", tests, NULL, NULL);
}
