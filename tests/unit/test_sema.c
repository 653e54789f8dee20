/* test_sema.c — semantic analysis and lowering: the IR of every instruction
 * form (golden JSON), every semantic diagnostic (exact text), and the two
 * example workplaces, which check and lower cleanly using every action. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/lower.h"
#include "compiler/sema.h"
#include "grammar/grammar.h"
#include "kb/kb.h"
#include "runtime/core/reach.h"
#include "runtime/synth/ir.h"
#include "tests/support/testutil.h"

/* A small cell with round numbers (metres; the worker starts at the origin
 * facing north, +y).  The table's front edge is at y 0.7, its place 0.5;
 * the crate (8 kg) stands east, the shelf west with a box out of reach on
 * its top board. */
static const char test_scene[] =
    "INSERT INTO scene VALUES (1, 'test cell', 0, 0, 90);\n"
    "INSERT INTO object (id, name, type, colour, size_x, size_y, size_z, mass_kg) VALUES\n"
    "  (1, 'table', 'table', 'grey', 1.2, 0.6, 0.9, NULL),\n"
    "  (2, 'cup 1', 'cup', 'red', 0.08, 0.08, 0.1, 0.3),\n"
    "  (3, 'cup 2', 'cup', 'blue', 0.1, 0.1, 0.12, 0.4),\n"
    "  (4, 'crate', 'box', 'green', 0.6, 0.4, 0.3, 8.0),\n"
    "  (5, 'plate', 'plate', 'grey', 0.2, 0.2, 0.02, NULL),\n"
    "  (6, 'bolt M5', 'bolt', NULL, 0.01, 0.01, 0.02, 0.01),\n"
    "  (7, 'pin', 'pin', 'silver', 0.005, 0.005, 0.03, 0.01),\n"
    "  (8, 'screwdriver', 'screwdriver', 'red', 0.02, 0.2, 0.02, 0.1),\n"
    "  (9, 'shelf', 'shelf', NULL, 1.0, 0.3, 2.0, NULL),\n"
    "  (10, 'top box', 'box', 'yellow', 0.2, 0.2, 0.1, 1.0),\n"
    "  (11, 'board', 'board', NULL, 0.8, 0.3, 0.02, 2.0),\n"
    "  (12, 'lamp', 'lamp', NULL, 0.2, 0.2, 0.2, NULL);\n"
    "INSERT INTO alias VALUES (2, 'mug'), (3, 'mug'), (6, 'M5 bolt'), (8, 'driver');\n"
    "INSERT INTO pose (object_id, x, y, z, yaw_deg) VALUES\n"
    "  (1, 0, 1, 0, 0), (2, 0.1, 0.9, 0.9, 0), (3, -0.1, 0.9, 0.9, 0), (4, 2.0, 0.1, 0, 0),\n"
    "  (5, 0, 1.1, 0.9, 0), (6, 0.2, 0.9, 0.9, 0), (7, -0.2, 0.9, 0.9, 0), (8, 0.4, 0.9, 0.9, 0),\n"
    "  (9, -1.5, 0, 0, 0), (10, -1.5, 0, 1.9, 0), (11, -0.35, 1.2, 0.9, 0), (12, 0, 2.5, 2.0, 0);\n"
    "INSERT INTO surface (object_id, cx, cy, z, size_x, size_y) VALUES (1, 0, 0, 0.9, 1.0, 0.5), (9, 0, 0, 1.9, 0.9, "
    "0.28);\n"
    "INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES\n"
    "  (2, 'right', 0.04, 0, 0.05, -1, 0, 0), (2, 'left', -0.04, 0, 0.05, 1, 0, 0),\n"
    "  (3, 'right', 0.05, 0, 0.06, -1, 0, 0), (3, 'left', -0.05, 0, 0.06, 1, 0, 0),\n"
    "  (4, 'right', 0, 0, 0.3, 0, 0, -1), (4, 'left', 0, 0, 0.3, 0, 0, -1),\n"
    "  (4, 'both', -0.3, 0, 0.25, 1, 0, 0), (4, 'both', 0.3, 0, 0.25, -1, 0, 0),\n"
    "  (6, 'right', 0, 0, 0.02, 0, 0, -1), (6, 'left', 0, 0, 0.02, 0, 0, -1),\n"
    "  (7, 'right', 0, 0, 0.03, 0, 0, -1),\n"
    "  (8, 'right', 0, -0.05, 0.02, 0, 0, -1), (8, 'left', 0, -0.05, 0.02, 0, 0, -1),\n"
    "  (10, 'right', 0, -0.1, 0.1, 0, 1, 0),\n"
    "  (11, 'left', 0, 0, 0.02, 0, 0, -1), (11, 'both', -0.4, 0, 0.01, 1, 0, 0), (11, 'both', 0.4, 0, 0.01, -1, 0, "
    "0);\n"
    "INSERT INTO hole (object_id, kind, x, y, z, dx, dy, dz, depth_m, diameter_m, turns) VALUES\n"
    "  (5, 'thread', 0.05, 0, 0.02, 0, 0, -1, 0.01, 0.005, 5), (5, 'socket', -0.05, 0, 0.02, 0, 0, -1, 0.02, NULL, "
    "NULL);\n"
    "INSERT INTO tool VALUES (8, 0, 0.1, 0.01);\n"
    "INSERT INTO place (name, object_id, x, y, facing_deg) VALUES ('door', NULL, 0, -1, 90), ('corner', NULL, 2.5, "
    "1.5, 180),\n"
    "  (NULL, 1, 0, 0.5, 90), (NULL, 4, 2.0, -0.35, 90), (NULL, 9, -1.5, -0.45, 90);\n"
    "INSERT INTO obstacle (name, object_id, min_x, min_y, min_z, max_x, max_y, max_z) VALUES\n"
    "  (NULL, 1, -0.6, 0.7, 0, 0.6, 1.3, 0.9), (NULL, 4, 1.7, -0.1, 0, 2.3, 0.3, 0.3);\n";

static const char *scene_db;

static int make_scene(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    test_write_file(test_tmp_path("sema.sql"), test_scene);
    scene_db = test_tmp_path("sema.db");
    int rc = kb_load_sql(test_tmp_path("sema.sql"), scene_db, &d);
    diag_print(&d, stderr);
    diag_sink_free(&d);
    return rc;
}

typedef struct {
    ast_plan *ast;
    kb *k;
    sema_plan sp;
    ir_plan ir;
    diag_sink d;
    int sema_rc, lower_rc;
} run;

/* Parses plan text (named "plan.wi"), analyses it against db and lowers it
 * when analysis succeeded.  Syntax errors fail the test: these tests are
 * about semantics. */
static void compile_on(run *r, const char *db, const char *text)
{
    memset(r, 0, sizeof *r);
    diag_sink_init(&r->d);
    if (grammar_parse("plan.wi", text, strlen(text), &r->d, &r->ast) != 0) {
        diag_print(&r->d, stderr);
        fail_msg("syntax error in test plan");
    }
    assert_int_equal(kb_open(&r->k, db, &r->d), 0);
    sema_options opt = sema_options_default();
    r->sema_rc = sema_analyze(r->ast, r->k, &opt, &r->sp, &r->d);
    r->lower_rc = r->sema_rc == 0 ? lower_plan(&r->sp, r->ast, &r->ir, &r->d) : -1;
}

static void compile(run *r, const char *text) { compile_on(r, scene_db, text); }

static void run_free(run *r)
{
    ir_free(&r->ir);
    sema_plan_free(&r->sp);
    kb_close(r->k);
    ast_plan_free(r->ast);
    diag_sink_free(&r->d);
}

/* Every diagnostic, formatted, one per line. */
static char *diagnostics(const run *r)
{
    size_t cap = 1 << 14, o = 0;
    char *s = malloc(cap);
    s[0] = 0;
    for (size_t i = 0; i < r->d.count; i++) {
        char line[1400];
        diag_format(&r->d.items[i], line, sizeof line);
        o += (size_t)snprintf(s + o, cap - o, "%s\n", line);
    }
    return s;
}

/* The IR of actions [first, end), from the "actions" member on. */
static char *actions_json(const run *r, size_t first)
{
    ir_plan view = r->ir;
    assert_true(first <= view.nactions);
    view.actions += first;
    view.nactions -= first;
    char *buf = NULL;
    size_t len = 0;
    FILE *fp = open_memstream(&buf, &len);
    assert_int_equal(ir_write(&view, fp), 0);
    fclose(fp);
    char *at = strstr(buf, "  \"actions\": [");
    assert_non_null(at);
    memmove(buf, at, strlen(at) + 1);
    return buf;
}

static void expect_ir(const char *plan, size_t first, const char *want)
{
    run r;
    compile(&r, plan);
    char *diags = diagnostics(&r);
    if (r.lower_rc != 0) fprintf(stderr, "%s", diags);
    assert_int_equal(r.lower_rc, 0);
    char *got = actions_json(&r, first);
    if (strcmp(got, want) != 0) fprintf(stderr, "---- got:\n%s", got);
    assert_string_equal(got, want);
    free(got);
    free(diags);
    run_free(&r);
}

/* Whether plan gets exactly the diagnostics want; prints the plan and both texts when not. */
static int diags_match(const char *plan, const char *want)
{
    run r;
    compile(&r, plan);
    char *got = diagnostics(&r);
    int same = strcmp(got, want) == 0;
    if (!same) print_error("---- plan:\n%s\n---- got:\n%s---- want:\n%s", plan, got, want);
    free(got);
    run_free(&r);
    return same;
}

static void expect_diags(const char *plan, const char *want) { assert_true(diags_match(plan, want)); }

/* A keyframe constraint of the golden IR: joint reaches position (cm) at label, moving along approach;
 * the caller ends the line ("\n" or ",\n"). */
#define KEYFRAME_JSON(joint, label, position, approach) \
    "        {\n" \
    "          \"type\": \"keyframe\",\n" \
    "          \"joint\": \"" joint "\",\n" \
    "          \"label\": \"" label "\",\n" \
    "          \"position\": " position ",\n" \
    "          \"approach\": " approach "\n" \
    "        }"

/* The walk from the start to the table's place, after its action's "source" line: the hips' path from the
 * origin to the place half a metre north, ending facing the table. */
#define TABLE_WALK_FROM_START_JSON \
    "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n" \
    "      \"constraints\": [\n" \
    "        {\n" \
    "          \"type\": \"trajectory\",\n" \
    "          \"joint\": \"Hips\",\n" \
    "          \"points\": [\n" \
    "            [0, null, 0],\n" \
    "            [0, null, -50]\n" \
    "          ],\n" \
    "          \"end_facing_deg\": 180\n" \
    "        }\n" \
    "      ]\n"

static void test_ir_walk(void **state)
{
    (void)state;
    expect_ir("walk to the table.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"walk\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"walk to the table.\"},\n"
              TABLE_WALK_FROM_START_JSON
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_walk_via_facing_angle(void **state)
{
    (void)state;
    expect_ir("walk to the door via the crate facing 0°.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"walk\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"walk to the door via the crate facing 0°.\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0],\n"
              "            [200, null, 35],\n"
              "            [0, null, 100]\n"
              "          ],\n"
              "          \"end_facing_deg\": 90\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_walk_facing_object(void **state)
{
    (void)state;
    expect_ir("walk to the crate facing the table.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"walk\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"walk to the crate facing the table.\"},\n"
              "      \"target\": {\"id\": \"4\", \"name\": \"crate\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0],\n"
              "            [200, null, 35]\n"
              "          ],\n"
              "          \"end_facing_deg\": -124.01935\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_turn_quarter(void **state)
{
    (void)state;
    expect_ir("turn left.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"turn\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, \"text\": \"turn left.\"},\n"
              "      \"params\": {\"angle_deg\": 90},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0]\n"
              "          ],\n"
              "          \"end_facing_deg\": -90\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_turn_angle(void **state)
{
    (void)state;
    expect_ir("turn right 45 deg.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"turn\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"turn right 45 deg.\"},\n"
              "      \"params\": {\"angle_deg\": -45},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0]\n"
              "          ],\n"
              "          \"end_facing_deg\": 135\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_turn_to(void **state)
{
    (void)state;
    expect_ir("turn to the crate.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"turn\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"turn to the crate.\"},\n"
              "      \"object\": {\"id\": \"4\", \"name\": \"crate\"},\n"
              "      \"params\": {\"angle_deg\": -87.137595},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0]\n"
              "          ],\n"
              "          \"end_facing_deg\": 92.862405\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_sidestep(void **state)
{
    (void)state;
    expect_ir("sidestep right 25 cm.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"sidestep\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"sidestep right 25 cm.\"},\n"
              "      \"params\": {\"distance_cm\": 25, \"direction\": \"right\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, 0],\n"
              "            [25, null, 0]\n"
              "          ],\n"
              "          \"end_facing_deg\": 180\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_pick_walks_first(void **state)
{
    (void)state;
    expect_ir("pick cup 1.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"walk\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, \"text\": \"pick cup 1.\"},\n"
              TABLE_WALK_FROM_START_JSON
              "    },\n"
              "    {\n"
              "      \"action\": \"pick\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, \"text\": \"pick cup 1.\"},\n"
              "      \"object\": {\"id\": \"2\", \"name\": \"cup 1\"},\n"
              "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_R", "contact", "[14, 95, -90]", "[-1, 0, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"2\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_pick_up_from_with_left(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick up cup 2 from the table with the left hand.", 1,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"pick\",\n"
              "      \"hand\": \"left\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 2, \"column\": 1, "
              "\"text\": \"pick up cup 2 from the table with the left hand.\"},\n"
              "      \"object\": {\"id\": \"3\", \"name\": \"cup 2\"},\n"
              "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_L", "contact", "[-15, 96, -90]", "[1, 0, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"3\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

/* The crate picked with both hands, after its action's "source" line: a contact keyframe on each of the
 * crate's two-hand grasps and an attach for each hand. */
#define CRATE_BOTH_HANDS_PICK_JSON \
    "      \"object\": {\"id\": \"4\", \"name\": \"crate\"},\n" \
    "      \"constraints\": [\n" \
    KEYFRAME_JSON("Hand_L", "contact", "[170, 25, -10]", "[1, 0, 0]") ",\n" \
    KEYFRAME_JSON("Hand_R", "contact", "[230, 25, -10]", "[-1, 0, 0]") "\n" \
    "      ],\n" \
    "      \"events\": [\n" \
    "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"4\"},\n" \
    "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"4\"}\n" \
    "      ]\n"

static void test_ir_pick_both_hands(void **state)
{
    (void)state;
    expect_ir("walk to the crate.\npick the crate.", 1,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"pick\",\n"
              "      \"hand\": \"both\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 2, \"column\": 1, \"text\": \"pick the crate.\"},\n"
              CRATE_BOTH_HANDS_PICK_JSON
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_place(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick cup 1.\nplace it on the table.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"place\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"place it on the table.\"},\n"
              "      \"object\": {\"id\": \"2\", \"name\": \"cup 1\"},\n"
              "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_R", "contact", "[4, 95, -79]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"2\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_place_them(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick cup 1.\npick cup 2.\nplace them on the table.", 3,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"place\",\n"
              "      \"hand\": \"left\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 4, \"column\": 1, "
              "\"text\": \"place them on the table.\"},\n"
              "      \"object\": {\"id\": \"3\", \"name\": \"cup 2\"},\n"
              "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_L", "contact", "[-5, 96, -80]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"3\"}\n"
              "      ]\n"
              "    },\n"
              "    {\n"
              "      \"action\": \"place\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 4, \"column\": 1, "
              "\"text\": \"place them on the table.\"},\n"
              "      \"object\": {\"id\": \"2\", \"name\": \"cup 1\"},\n"
              "      \"target\": {\"id\": \"1\", \"name\": \"table\"},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_R", "contact", "[-6, 95, -79]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"2\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_carry_via(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick cup 1.\ncarry it to the crate via the door.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"carry\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"carry it to the crate via the door.\"},\n"
              "      \"object\": {\"id\": \"2\", \"name\": \"cup 1\"},\n"
              "      \"target\": {\"id\": \"4\", \"name\": \"crate\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [0, null, -50],\n"
              "            [0, null, 100],\n"
              "            [200, null, 35]\n"
              "          ],\n"
              "          \"end_facing_deg\": 180\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_walk_holding_is_carry(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick the crate with both hands.\nwalk to the door.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"pick\",\n"
              "      \"hand\": \"both\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 2, \"column\": 1, "
              "\"text\": \"pick the crate with both hands.\"},\n"
              CRATE_BOTH_HANDS_PICK_JSON
              "    },\n"
              "    {\n"
              "      \"action\": \"carry\",\n"
              "      \"hand\": \"both\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"walk to the door.\"},\n"
              "      \"object\": {\"id\": \"4\", \"name\": \"crate\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"trajectory\",\n"
              "          \"joint\": \"Hips\",\n"
              "          \"points\": [\n"
              "            [200, null, 35],\n"
              "            [0, null, 100]\n"
              "          ],\n"
              "          \"end_facing_deg\": 180\n"
              "        }\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_insert(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick the pin.\ninsert it into the plate.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"insert\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"insert it into the plate.\"},\n"
              "      \"object\": {\"id\": \"7\", \"name\": \"pin\"},\n"
              "      \"target\": {\"id\": \"5\", \"name\": \"plate\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"keyframe\",\n"
              "          \"joint\": \"Hand_R\",\n"
              "          \"label\": \"start_contact\",\n"
              "          \"position\": [-5, 95, -110]\n"
              "        },\n"
              KEYFRAME_JSON("Hand_R", "contact", "[-5, 93, -110]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"7\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_screw_by_hand(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick the bolt M5.\nscrew it into the plate.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"screw\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"screw it into the plate.\"},\n"
              "      \"object\": {\"id\": \"6\", \"name\": \"bolt M5\"},\n"
              "      \"target\": {\"id\": \"5\", \"name\": \"plate\"},\n"
              "      \"params\": {\"turns\": 5},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"keyframe\",\n"
              "          \"joint\": \"Hand_R\",\n"
              "          \"label\": \"start_contact\",\n"
              "          \"position\": [5, 94, -110]\n"
              "        },\n"
              KEYFRAME_JSON("Hand_R", "contact", "[5, 93, -110]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"6\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_screw_part_and_tool(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick up the screwdriver with the right hand.\n"
              "pick the bolt M5 with the left hand.\n"
              "screw the bolt M5 into the plate using the driver with 3 turns.",
              3,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"screw\",\n"
              "      \"hand\": \"both\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 4, \"column\": 1, "
              "\"text\": \"screw the bolt M5 into the plate using the driver with 3 turns.\"},\n"
              "      \"object\": {\"id\": \"6\", \"name\": \"bolt M5\"},\n"
              "      \"target\": {\"id\": \"5\", \"name\": \"plate\"},\n"
              "      \"tool\": {\"id\": \"8\", \"name\": \"screwdriver\"},\n"
              "      \"params\": {\"turns\": 3},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"keyframe\",\n"
              "          \"joint\": \"Hand_L\",\n"
              "          \"label\": \"start_contact\",\n"
              "          \"position\": [5, 94, -110]\n"
              "        },\n"
              KEYFRAME_JSON("Hand_R", "contact", "[5, 108.033296, -110]", "[0, -1, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"6\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_screw_inserted_with_tool(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick the pin.\ninsert it into the plate.\npick the bolt M5.\n"
              "insert it into the plate.\npick up the screwdriver.\n"
              "screw the bolt M5 into the plate using the screwdriver.", 6,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"screw\",\n"
              "      \"hand\": \"right\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 7, \"column\": 1, "
              "\"text\": \"screw the bolt M5 into the plate using the screwdriver.\"},\n"
              "      \"object\": {\"id\": \"6\", \"name\": \"bolt M5\"},\n"
              "      \"target\": {\"id\": \"5\", \"name\": \"plate\"},\n"
              "      \"tool\": {\"id\": \"8\", \"name\": \"screwdriver\"},\n"
              "      \"params\": {\"turns\": 5},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_R", "contact", "[5, 108.033296, -110]", "[0, -1, 0]") "\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_screw_inserted_by_hand(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick the pin.\ninsert it into the plate.\npick the bolt M5.\n"
              "insert it into the plate.\nscrew the bolt M5 into the plate with the left hand.", 5,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"screw\",\n"
              "      \"hand\": \"left\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 6, \"column\": 1, "
              "\"text\": \"screw the bolt M5 into the plate with the left hand.\"},\n"
              "      \"object\": {\"id\": \"6\", \"name\": \"bolt M5\"},\n"
              "      \"target\": {\"id\": \"5\", \"name\": \"plate\"},\n"
              "      \"params\": {\"turns\": 5},\n"
              "      \"constraints\": [\n"
              KEYFRAME_JSON("Hand_L", "contact", "[5, 93, -110]", "[0, -1, 0]") "\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_transfer(void **state)
{
    (void)state;
    expect_ir("walk to the table.\npick cup 1.\ntransfer it to the left hand.", 2,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"transfer\",\n"
              "      \"hand\": \"left\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 3, \"column\": 1, "
              "\"text\": \"transfer it to the left hand.\"},\n"
              "      \"object\": {\"id\": \"2\", \"name\": \"cup 1\"},\n"
              "      \"constraints\": [\n"
              "        {\n"
              "          \"type\": \"keyframe\",\n"
              "          \"joint\": \"Hand_R\",\n"
              "          \"label\": \"contact\",\n"
              "          \"position\": [0, 100, -85]\n"
              "        },\n"
              KEYFRAME_JSON("Hand_L", "contact", "[-8, 100, -85]", "[1, 0, 0]") "\n"
              "      ],\n"
              "      \"events\": [\n"
              "        {\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_L\", \"object\": \"2\"},\n"
              "        {\"event\": \"detach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"2\"}\n"
              "      ]\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

static void test_ir_look_and_wait(void **state)
{
    (void)state;
    expect_ir("look at the lamp.\nwait 1.5 s.", 0,
              "  \"actions\": [\n"
              "    {\n"
              "      \"action\": \"look_at\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 1, \"column\": 1, "
              "\"text\": \"look at the lamp.\"},\n"
              "      \"object\": {\"id\": \"12\", \"name\": \"lamp\"},\n"
              "      \"params\": {\"look_at\": [0, 210, -250]}\n"
              "    },\n"
              "    {\n"
              "      \"action\": \"wait\",\n"
              "      \"source\": {\"file\": \"plan.wi\", \"line\": 2, \"column\": 1, \"text\": \"wait 1.5 s.\"},\n"
              "      \"params\": {\"duration_s\": 1.5}\n"
              "    }\n"
              "  ]\n"
              "}\n");
}

/* Every semantic diagnostic, exact text: a plan and all the diagnostics it gets. */
typedef struct {
    const char *name, *plan, *want;
} diag_case;

static const diag_case diag_cases[] = {
    {"unknown_with_suggestion", "pick the cupp 1.",
     "plan.wi:1:6: error: unknown object 'the cupp 1'; did you mean 'cup 1'?\n"},
    {"unknown", "pick the unicorn.",
     "plan.wi:1:6: error: unknown object 'the unicorn'\n"},
    {"unknown_place", "walk to the dor.",
     "plan.wi:1:9: error: unknown object or place 'the dor'; did you mean 'door'?\n"},
    {"no_attribute_match", "pick the green cup.",
     "plan.wi:1:6: error: no cup matches 'the green cup': the scene has 'cup 1' (id 2, "
     "red) and 'cup 2' (id 3, blue)\n"},
    {"ambiguous_type", "pick the cup.",
     "plan.wi:1:6: error: 'the cup' is ambiguous: it could be 'cup 1' (id 2) or 'cup 2' (id 3)\n"},
    {"ambiguous_alias", "pick the mug.",
     "plan.wi:1:6: error: 'the mug' is ambiguous: it could be 'cup 1' (id 2) or 'cup 2' (id 3)\n"},
    {"it_with_empty_hands", "place it on the table.",
     "plan.wi:1:7: error: 'it' refers to what the worker holds, but both hands are empty\n"},
    {"it_with_two_objects", "walk to the table.\npick cup 1.\npick cup 2.\nplace it on the table.",
     "plan.wi:4:7: error: 'it' is ambiguous: the left hand holds 'cup 2' and the right hand holds 'cup "
     "1'\n"},
    {"place_unheld", "place cup 1 on the table.",
     "plan.wi:1:7: error: cannot place 'cup 1': no hand holds it\n"},
    {"pick_into_full_hand", "walk to the table.\npick cup 1.\npick cup 2 with the right hand.",
     "plan.wi:3:12: error: the right hand already holds 'cup 1'\n"},
    {"pick_with_both_hands_full", "walk to the table.\npick cup 1.\npick cup 2.\npick the bolt M5.",
     "plan.wi:4:1: error: both hands are full: the left hand holds 'cup 2', the right 'cup 1'\n"},
    {"one_hand_too_heavy", "walk to the crate.\npick the crate with the right hand.",
     "plan.wi:2:16: error: 'crate' needs both hands: 8.0 kg is more than the 5.0 kg one hand may lift\n"},
    {"one_hand_too_wide", "walk to the table.\npick the board with the left hand.",
     "plan.wi:2:16: error: 'board' needs both hands: 0.80 m across is more than the 0.45 m one hand can "
     "hold\n"},
    {"two_hands_needed_one_busy", "walk to the table.\npick cup 1.\npick the crate.",
     "plan.wi:3:1: error: 'crate' needs both hands, but the right hand holds 'cup 1'\n"},
    {"pick_held", "walk to the table.\npick cup 1.\npick cup 1.",
     "plan.wi:3:6: error: 'cup 1' is already in the right hand\n"},
    {"pick_ungraspable", "walk to the table.\npick the table.",
     "plan.wi:2:6: error: 'table' cannot be picked: the scene gives it no grasp points\n"},
    {"no_grasp_for_hand", "walk to the table.\npick the pin with the left hand.",
     "plan.wi:2:14: error: 'pin' has no grasp point for the left hand\n"},
    {"no_two_hand_grip", "walk to the table.\npick cup 1 with both hands.",
     "plan.wi:2:12: error: 'cup 1' has no two-hand grasp points\n"},
    {"pick_from_wrong_place", "walk to the table.\npick cup 1 from the shelf.",
     "plan.wi:2:17: error: 'cup 1' is not on 'shelf' (it is on 'table')\n"},
    {"place_without_surface", "walk to the table.\npick cup 1.\nplace it on the crate.",
     "plan.wi:3:13: error: 'crate' has no surface to place things on\n"},
    {"place_at_a_place", "walk to the table.\npick cup 1.\nplace it at the door.",
     "plan.wi:3:13: error: 'door' is a place to stand; place things on an object with a surface\n"},
    {"place_with_wrong_hand", "walk to the table.\npick cup 1.\nplace it on the table with the left hand.",
     "plan.wi:3:23: error: 'cup 1' is in the right hand, not the left hand\n"},
    {"carry_unheld", "carry cup 1 to the door.",
     "plan.wi:1:7: error: cannot carry 'cup 1': no hand holds it\n"},
    {"insert_unheld", "insert the pin into the plate.",
     "plan.wi:1:8: error: cannot insert 'pin': no hand holds it\n"},
    {"insert_without_hole", "walk to the table.\npick cup 1.\ninsert it into the table.",
     "plan.wi:3:16: error: 'table' has no hole or socket\n"},
    {"holes_taken", "walk to the table.\npick the pin.\ninsert it into the plate.\npick the bolt M5.\n"
     "insert it into the plate.\npick cup 1.\ninsert it into the plate.",
     "plan.wi:7:16: error: every hole or socket of 'plate' is taken\n"},
    {"screw_with_non_tool", "walk to the table.\npick the bolt M5.\nscrew it into the plate using cup 1.",
     "plan.wi:3:31: error: 'cup 1' is not a tool\n"},
    {"screw_with_unheld_tool", "walk to the table.\npick the bolt M5.\nscrew it into the plate using the screwdriver.",
     "plan.wi:3:31: error: no hand holds 'screwdriver' (pick it first)\n"},
    {"screw_unheld_part", "screw the bolt M5 into the plate.",
     "plan.wi:1:7: error: cannot screw 'bolt M5': no hand holds it and it is not in 'plate'\n"},
    {"screw_without_thread", "walk to the table.\npick the bolt M5.\nscrew it into the table.",
     "plan.wi:3:15: error: 'table' has no threaded hole\n"},
    {"screw_in_plain_hole", "walk to the table.\npick the pin.\ninsert it into the plate.\npick up the screwdriver.\n"
     "screw the pin into the plate using the screwdriver.",
     "plan.wi:5:7: error: 'pin' sits in a plain hole of 'plate'; screws need a thread\n"},
    {"screw_by_hand_hands_full", "walk to the table.\npick the pin.\ninsert it into the plate.\npick the bolt M5.\n"
     "insert it into the plate.\npick cup 1.\npick cup 2.\nscrew the bolt M5 into the plate.",
     "plan.wi:8:1: error: no free hand to turn 'bolt M5': both hands are full\n"},
    {"transfer_two_hand_grip", "walk to the crate.\npick the crate.\ntransfer it to the left hand.",
     "plan.wi:3:10: error: 'crate' is held with both hands; place it to change the grip\n"},
    {"transfer_to_same_hand", "walk to the table.\npick cup 1 with the left hand.\ntransfer it to the left hand.",
     "plan.wi:3:20: error: 'cup 1' is already in the left hand\n"},
    {"transfer_to_full_hand", "walk to the table.\npick cup 1.\npick cup 2.\ntransfer cup 1 to the left hand.",
     "plan.wi:4:23: error: the left hand already holds 'cup 2'\n"},
    {"transfer_unheld", "transfer cup 1 to the left hand.",
     "plan.wi:1:10: error: cannot transfer 'cup 1': no hand holds it\n"},
    {"sidestep_too_long", "sidestep left 3 m.",
     "plan.wi:1:15: error: a side step of 3 m is longer than 2.0 m; walk instead\n"},
    {"walk_to_held_object", "walk to the table.\npick cup 1.\nwalk to cup 1.",
     "plan.wi:3:9: error: cannot walk to 'cup 1': it is in the right hand\n"},
    {"walk_to_object_without_place", "walk to the lamp.",
     "plan.wi:1:9: error: the scene gives no place to stand at 'lamp'\n"},
    {"too_many_via", "walk to the table via the door, the door, the door, the door, the door, the door, the door, "
     "the door, the door, the door, the door, the door, the door, the door, the door, the door, the door.",
     "plan.wi:1:183: error: at most 16 'via' places\n"},
    {"them_for_one_object", "walk to the table.\npick cup 1.\npick cup 2.\npick them.",
     "plan.wi:4:6: error: 'them' names 2 objects here; 'pick' handles one at a time\n"},
    {"walk_to_them", "walk to the table.\npick cup 1.\npick cup 2.\nwalk to them.",
     "plan.wi:4:9: error: 'them' names 2 objects; walk to one place\n"},
    {"turn_to_own_place", "walk to the door.\nturn to the door.",
     "plan.wi:2:9: error: the worker stands on 'the door'; there is no direction to turn to\n"},
    {"note_already_there", "walk to the table.\nwalk to the table.",
     "plan.wi:2:1: note: already at 'table'\n"},
    {"note_already_facing", "walk to the table.\nturn to the lamp.",
     "plan.wi:2:1: note: already facing 'the lamp'\n"},
    {"note_implicit_walk", "walk to the door.\npick cup 1.",
     "plan.wi:2:1: note: walking to 'table' first\n"},
    {"warn_too_high", "walk to the shelf.\npick the top box.",
     "plan.wi:2:1: warning: the right hand's target in 'pick the top box' is outside the reach envelope "
     "(2.00 m high, above the highest reach of 1.80 m)\n"},
    {"warn_too_far", "walk to the table.\npick the board with both hands.",
     "plan.wi:2:1: warning: the left hand's target in 'pick the board with both hands' is outside the "
     "reach envelope (0.96 m from the shoulder, 0.66 m reachable at 0.91 m high)\n"
     "plan.wi:2:1: warning: the right hand's target in 'pick the board with both hands' is outside the "
     "reach envelope (0.70 m from the shoulder, 0.66 m reachable at 0.91 m high)\n"},
    {"warn_path_crosses_obstacle", "walk to the table.\nwalk to the crate.",
     "plan.wi:2:1: warning: the path to 'crate' crosses obstacle 'crate'; add a 'via' place to walk "
     "around it\n"},
    {"warn_sidestep_into_obstacle", "walk to the crate.\nturn right 90°.\nsidestep left 30 cm.",
     "plan.wi:3:1: warning: the side step runs into obstacle 'crate'\n"},
};

static void test_diagnostics(void **state)
{
    (void)state;
    int mismatches = 0;
    for (size_t i = 0; i < sizeof diag_cases / sizeof diag_cases[0]; i++)
        if (!diags_match(diag_cases[i].plan, diag_cases[i].want)) {
            print_error("in case %s\n", diag_cases[i].name);
            mismatches++;
        }
    assert_int_equal(mismatches, 0);
}

static void test_diag_no_cascade_after_error(void **state)
{
    (void)state;
    /* errors that follow from the first are not reported; independent ones still are */
    expect_diags("pick the cupp 1.\nplace it on the table.\ncarry it to the door.\npick cup 2 with the right hand.\n"
                 "insert cup 2 into the plate.\npick cup 1.\npick the crate with the left hand.\npick the bolt M5.",
                 "plan.wi:1:6: error: unknown object 'the cupp 1'; did you mean 'cup 1'?\n"
                 "plan.wi:4:1: note: walking to 'table' first\n"
                 "plan.wi:7:16: error: 'crate' needs both hands: 8.0 kg is more than the 5.0 kg one hand may lift\n");
}

/* The KB id of the object step k handles. */
static long long step_object_id(const run *r, size_t k)
{
    assert_true(k < r->sp.nsteps);
    assert_true(r->sp.steps[k].object >= 0);
    return (long long)r->sp.objects[r->sp.steps[k].object].id;
}

static void test_phrases_resolve(void **state)
{
    (void)state;
    static const struct {
        const char *phrase;
        long long id;
    } cases[] = {
        {"cup 1", 2},      {"Cup 2", 3},       {"the red cup", 2},    {"the small cup", 2}, {"the large cup", 3},
        {"the heavy cup", 3}, {"the M5 bolt", 6}, {"the bolt", 6},     {"\"BOLT M5\"", 6},   {"the driver", 8},
        {"the silver pin", 7}, {"the blue mug", 3}, {"the lighter mug", 2},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char plan[128];
        snprintf(plan, sizeof plan, "walk to the table.\npick %s with the left hand.", cases[i].phrase);
        if (cases[i].id == 7) snprintf(plan, sizeof plan, "walk to the table.\npick %s.", cases[i].phrase);
        run r;
        compile(&r, plan);
        if (r.sema_rc) diag_print(&r.d, stderr);
        assert_int_equal(r.sema_rc, 0);
        assert_int_equal(step_object_id(&r, 1), cases[i].id);
        run_free(&r);
    }
}

/* The actions' JSON without their "source" lines (which quote the plan). */
static char *without_source(const run *r, size_t first)
{
    char *j = actions_json(r, first), *o = j;
    for (char *line = j; *line;) {
        char *end = strchr(line, '\n');
        size_t n = end ? (size_t)(end - line + 1) : strlen(line);
        if (!strstr(line, "\"source\"") || (end && strstr(line, "\"source\"") > end)) {
            memmove(o, line, n);
            o += n;
        }
        line += n;
    }
    *o = 0;
    return j;
}

static void test_place_put_on_in_at_agree(void **state)
{
    (void)state;
    static const char *const forms[] = {"place it on the table.", "put it in the table.", "put cup 1 at the table.",
                                        "place it on the table with the right hand."};
    char *first = NULL;
    for (size_t i = 0; i < 4; i++) {
        char plan[128];
        snprintf(plan, sizeof plan, "walk to the table.\npick cup 1.\n%s", forms[i]);
        run r;
        compile(&r, plan);
        assert_int_equal(r.lower_rc, 0);
        char *j = without_source(&r, 2);
        if (!first)
            first = j;
        else {
            assert_string_equal(j, first);
            free(j);
        }
        run_free(&r);
    }
    free(first);
}

static void test_scene_header_must_match(void **state)
{
    (void)state;
    char want[512];
    snprintf(want, sizeof want, "plan.wi:1:1: error: the plan is for scene 'other', but '%s' holds scene 'test cell'\n",
             scene_db);
    expect_diags("scene \"other\".\nwalk to the table.", want);
    expect_diags("scene \"TEST CELL\".\nwalk to the table.", "");
}

static void test_model_envelope_is_used(void **state)
{
    (void)state;
    /* an envelope a model might supply: short arms, table height only */
    sema_options opt = sema_options_default();
    opt.envelope.nlevels = 2;
    opt.envelope.height_m[0] = 0.8;
    opt.envelope.height_m[1] = 1.0;
    opt.envelope.radius_m[0] = opt.envelope.radius_m[1] = 0.3;
    run r;
    memset(&r, 0, sizeof r);
    diag_sink_init(&r.d);
    const char *plan = "walk to the table.\npick cup 1.";
    assert_int_equal(grammar_parse("plan.wi", plan, strlen(plan), &r.d, &r.ast), 0);
    assert_int_equal(kb_open(&r.k, scene_db, &r.d), 0);
    assert_int_equal(sema_analyze(r.ast, r.k, &opt, &r.sp, &r.d), 0);
    char *got = diagnostics(&r);
    assert_string_equal(got, "plan.wi:2:1: warning: the right hand's target in 'pick cup 1' is outside the reach "
                             "envelope (0.40 m from the shoulder, 0.30 m reachable at 0.95 m high)\n");
    free(got);
    sema_plan_free(&r.sp);
    /* and a malformed one is refused */
    opt.envelope.height_m[1] = 0.5;
    diag_sink_free(&r.d);
    diag_sink_init(&r.d);
    assert_int_equal(sema_analyze(r.ast, r.k, &opt, &r.sp, &r.d), -1);
    got = diagnostics(&r);
    assert_string_equal(got, "plan.wi: error: invalid reach envelope: level heights must increase\n");
    free(got);
    run_free(&r);
}

static void test_syntax_errors_do_not_cascade(void **state)
{
    (void)state;
    /* line 2 does not parse: the pick is lost, so "place it" must not complain;
     * errors about the scene's names still are reported */
    const char *plan = "walk to the table.\npick cup 1 with the the hand.\nplace it on the table.\nlook at the lamq.";
    run r;
    memset(&r, 0, sizeof r);
    diag_sink_init(&r.d);
    assert_int_equal(grammar_parse("plan.wi", plan, strlen(plan), &r.d, &r.ast), -1);
    size_t syntax = r.d.count;
    assert_int_equal(kb_open(&r.k, scene_db, &r.d), 0);
    sema_options opt = sema_options_default();
    opt.incomplete = 1;
    assert_int_equal(sema_analyze(r.ast, r.k, &opt, &r.sp, &r.d), -1);
    assert_int_equal(r.d.count, syntax + 1);
    char got[512];
    diag_format(&r.d.items[syntax], got, sizeof got);
    assert_string_equal(got, "plan.wi:4:9: error: unknown object or place 'the lamq'; did you mean 'lamp'?");
    run_free(&r);
}

static void test_examples_check_and_lower(void **state)
{
    (void)state;
    static const struct {
        const char *dir;
        const char *notes; /* the only diagnostics expected */
    } examples[] = {
        {"examples/pick-place-cell", "examples/pick-place-cell/plan.wi:14:1: note: walking to 'bin 3' first\n"},
        {"examples/screw-station", "examples/screw-station/plan.wi:28:1: note: walking to 'trolley' first\n"},
    };
    for (size_t e = 0; e < 2; e++) {
        char sql[128], db[64], plan_path[128];
        snprintf(sql, sizeof sql, "%s/scene.sql", examples[e].dir);
        snprintf(db, sizeof db, "example%zu.db", e);
        snprintf(plan_path, sizeof plan_path, "%s/plan.wi", examples[e].dir);
        diag_sink d;
        diag_sink_init(&d);
        assert_int_equal(kb_load_sql(sql, test_tmp_path(db), &d), 0);
        diag_sink_free(&d);

        run r;
        memset(&r, 0, sizeof r);
        diag_sink_init(&r.d);
        assert_int_equal(grammar_parse_file(plan_path, &r.d, &r.ast), 0);
        assert_int_equal(kb_open(&r.k, test_tmp_path(db), &r.d), 0);
        sema_options opt = sema_options_default();
        assert_int_equal(sema_analyze(r.ast, r.k, &opt, &r.sp, &r.d), 0);
        assert_int_equal(lower_plan(&r.sp, r.ast, &r.ir, &r.d), 0);
        char *got = diagnostics(&r);
        assert_string_equal(got, examples[e].notes);
        free(got);

        /* every elementary action, each carrying its instruction's line */
        int seen[IR_ACTION_KIND_COUNT] = {0};
        for (size_t i = 0; i < r.ir.nactions; i++) {
            seen[r.ir.actions[i].kind] = 1;
            assert_true(r.ir.actions[i].source.line > 0);
        }
        for (int k = 0; k < IR_ACTION_KIND_COUNT; k++)
            if (!seen[k]) fail_msg("%s uses no '%s' action", examples[e].dir, ir_action_name((ir_action_kind)k));

        /* the written IR reads back and writes the same bytes */
        char *a = NULL, *b = NULL;
        size_t alen = 0, blen = 0;
        FILE *fp = open_memstream(&a, &alen);
        assert_int_equal(ir_write(&r.ir, fp), 0);
        fclose(fp);
        ir_plan back;
        assert_int_equal(ir_parse("back.json", a, alen, &back, &r.d), 0);
        fp = open_memstream(&b, &blen);
        assert_int_equal(ir_write(&back, fp), 0);
        fclose(fp);
        assert_string_equal(a, b);
        ir_free(&back);
        free(b);

        /* and a second compile gives the same bytes */
        run again;
        memset(&again, 0, sizeof again);
        diag_sink_init(&again.d);
        assert_int_equal(grammar_parse_file(plan_path, &again.d, &again.ast), 0);
        assert_int_equal(kb_open(&again.k, test_tmp_path(db), &again.d), 0);
        assert_int_equal(sema_analyze(again.ast, again.k, &opt, &again.sp, &again.d), 0);
        assert_int_equal(lower_plan(&again.sp, again.ast, &again.ir, &again.d), 0);
        fp = open_memstream(&b, &blen);
        assert_int_equal(ir_write(&again.ir, fp), 0);
        fclose(fp);
        assert_string_equal(a, b);
        free(a);
        free(b);
        run_free(&again);
        run_free(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ir_walk),
        cmocka_unit_test(test_ir_walk_via_facing_angle),
        cmocka_unit_test(test_ir_walk_facing_object),
        cmocka_unit_test(test_ir_turn_quarter),
        cmocka_unit_test(test_ir_turn_angle),
        cmocka_unit_test(test_ir_turn_to),
        cmocka_unit_test(test_ir_sidestep),
        cmocka_unit_test(test_ir_pick_walks_first),
        cmocka_unit_test(test_ir_pick_up_from_with_left),
        cmocka_unit_test(test_ir_pick_both_hands),
        cmocka_unit_test(test_ir_place),
        cmocka_unit_test(test_ir_place_them),
        cmocka_unit_test(test_ir_carry_via),
        cmocka_unit_test(test_ir_walk_holding_is_carry),
        cmocka_unit_test(test_ir_insert),
        cmocka_unit_test(test_ir_screw_by_hand),
        cmocka_unit_test(test_ir_screw_part_and_tool),
        cmocka_unit_test(test_ir_screw_inserted_with_tool),
        cmocka_unit_test(test_ir_screw_inserted_by_hand),
        cmocka_unit_test(test_ir_transfer),
        cmocka_unit_test(test_ir_look_and_wait),
        cmocka_unit_test(test_diagnostics),
        cmocka_unit_test(test_diag_no_cascade_after_error),
        cmocka_unit_test(test_phrases_resolve),
        cmocka_unit_test(test_place_put_on_in_at_agree),
        cmocka_unit_test(test_scene_header_must_match),
        cmocka_unit_test(test_model_envelope_is_used),
        cmocka_unit_test(test_syntax_errors_do_not_cascade),
        cmocka_unit_test(test_examples_check_and_lower),
    };
    return cmocka_run_group_tests(tests, make_scene, NULL);
}
