/* The language front end: golden syntax trees for every instruction form,
 * golden diagnostics (exact text and position) for every error, recovery,
 * case, units, comments, CRLF, the token dump and the sema-facing API. */
#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "grammar/grammar.h"

/* The AST dump of src, which must parse without any diagnostic. */
static char *ast_of(const char *src)
{
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    int rc = grammar_parse("t.wi", src, strlen(src), &d, &plan);
    if (rc != 0 || d.count) {
        char first[512];
        fail_msg("unexpected diagnostic for \"%s\": %s", src, d.count ? diag_first_error(&d, first, sizeof first) : "");
    }
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    ast_dump(plan, out);
    fclose(out);
    ast_plan_free(plan);
    diag_sink_free(&d);
    return text;
}

/* Every diagnostic of src, one "file:line:col: level: message" per line. */
static char *diags_of_n(const char *src, size_t n, int *rc_out)
{
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    int rc = grammar_parse("t.wi", src, n, &d, &plan);
    if (rc_out) *rc_out = rc;
    assert_int_equal(rc == 0, d.errors == 0);
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    for (size_t i = 0; i < d.count; i++) {
        char line[1200];
        diag_format(&d.items[i], line, sizeof line);
        fprintf(out, "%s\n", line);
    }
    fclose(out);
    ast_plan_free(plan);
    diag_sink_free(&d);
    return text;
}

static char *diags_of(const char *src) { return diags_of_n(src, strlen(src), NULL); }

/* One instruction: the dump holds exactly that line. */
static void expect_instr(const char *src, const char *line)
{
    char want[2048];
    snprintf(want, sizeof want, "(plan \"t.wi\"\n  %s\n)\n", line);
    char *got = ast_of(src);
    assert_string_equal(got, want);
    free(got);
}

static void expect_diags(const char *src, const char *want)
{
    char *got = diags_of(src);
    assert_string_equal(got, want);
    free(got);
}

/* ---------------------------------------------------------------- instruction forms */

static void test_walk_forms(void **state)
{
    (void)state;
    expect_instr("walk to the shelf.", "(walk 1:1 (verb \"walk\") (to (np 1:9 \"the shelf\" the (noun \"shelf\"))))");
    expect_instr("go to bin 3 via the door, the corridor and fixture A facing the bin.",
                 "(walk 1:1 (verb \"go\") (to (np 1:7 \"bin 3\" (noun \"bin\") (id \"3\"))) (via (np 1:17 \"the door\" "
                 "the (noun \"door\")) (np 1:27 \"the corridor\" the (noun \"corridor\")) (np 1:44 \"fixture A\" (noun "
                 "\"fixture\") (id \"A\"))) (facing (np 1:61 \"the bin\" the (noun \"bin\"))))");
    expect_instr("walk to the table facing 90 deg via the door.",
                 "(walk 1:1 (verb \"walk\") (to (np 1:9 \"the table\" the (noun \"table\"))) (via (np 1:37 \"the door\" "
                 "the (noun \"door\"))) (facing (angle 1:26 90 \"90 deg\")))");
}

static void test_turn_and_step_forms(void **state)
{
    (void)state;
    expect_instr("turn left.", "(turn 1:1 (verb \"turn\") (side left))");
    expect_instr("turn right 45°.", "(turn 1:1 (verb \"turn\") (side right) (angle 1:12 45 \"45°\"))");
    expect_instr("turn left by 1.5 degrees.",
                 "(turn 1:1 (verb \"turn\") (side left) (angle 1:14 1.5 \"1.5 degrees\"))");
    expect_instr("turn to the M6 bolt.",
                 "(turn-to 1:1 (verb \"turn\") (to (np 1:9 \"the M6 bolt\" the (adj \"M6\") (noun \"bolt\"))))");
    expect_instr("sidestep right 0.5 m.",
                 "(sidestep 1:1 (verb \"sidestep\") (side right) (distance 1:16 0.5 \"0.5 m\"))");
    expect_instr("side-step left 25 mm.",
                 "(sidestep 1:1 (verb \"side-step\") (side left) (distance 1:16 0.025 \"25 mm\"))");
}

static void test_pick_forms(void **state)
{
    (void)state;
    expect_instr("pick the box.", "(pick 1:1 (verb \"pick\") (object (np 1:6 \"the box\" the (noun \"box\"))))");
    expect_instr("pick up bolt M6 from bin 3 with the right hand.",
                 "(pick 1:1 (verb \"pick up\") (object (np 1:9 \"bolt M6\" (noun \"bolt\") (id \"M6\"))) (from (np 1:22 "
                 "\"bin 3\" (noun \"bin\") (id \"3\"))) (hand right))");
    /* modifiers in either order */
    expect_instr("pick the tray with both hands from the shelf.",
                 "(pick 1:1 (verb \"pick\") (object (np 1:6 \"the tray\" the (noun \"tray\"))) (from (np 1:36 \"the "
                 "shelf\" the (noun \"shelf\"))) (hand both))");
    expect_instr("pick the box up from the shelf.",
                 "(pick 1:1 (verb \"pick up\") (object (np 1:6 \"the box\" the (noun \"box\"))) (from (np 1:22 \"the "
                 "shelf\" the (noun \"shelf\"))))");
    expect_instr("pick \"Box 1\" with left hand.",
                 "(pick 1:1 (verb \"pick\") (object (np 1:6 (name \"Box 1\"))) (hand left))");
}

static void test_place_carry_forms(void **state)
{
    (void)state;
    expect_instr("place it on the table.",
                 "(place 1:1 (verb \"place\") (object (np 1:7 it)) (on (np 1:13 \"the table\" the (noun \"table\"))))");
    expect_instr("put them in the left bin with left hand.",
                 "(place 1:1 (verb \"put\") (object (np 1:5 them)) (in (np 1:13 \"the left bin\" the (adj \"left\") "
                 "(noun \"bin\"))) (hand left))");
    expect_instr("place the box onto the shelf.",
                 "(place 1:1 (verb \"place\") (object (np 1:7 \"the box\" the (noun \"box\"))) (on (np 1:20 \"the "
                 "shelf\" the (noun \"shelf\"))))");
    expect_instr("put the screw at the place.",
                 "(place 1:1 (verb \"put\") (object (np 1:5 \"the screw\" the (noun \"screw\"))) (at (np 1:18 \"the "
                 "place\" the (noun \"place\"))))");
    expect_instr("carry the hand drill to the bench via the door with the left hand.",
                 "(carry 1:1 (verb \"carry\") (object (np 1:7 \"the hand drill\" the (adj \"hand\") (noun \"drill\"))) "
                 "(to (np 1:25 \"the bench\" the (noun \"bench\"))) (via (np 1:39 \"the door\" the (noun \"door\"))) "
                 "(hand left))");
}

static void test_insert_screw_forms(void **state)
{
    (void)state;
    expect_instr("insert the pin into socket 2 with the right hand.",
                 "(insert 1:1 (verb \"insert\") (object (np 1:8 \"the pin\" the (noun \"pin\"))) (into (np 1:21 "
                 "\"socket 2\" (noun \"socket\") (id \"2\"))) (hand right))");
    expect_instr("screw it into the hole with 1 turn using \"Driver 2\" with the left hand.",
                 "(screw 1:1 (verb \"screw\") (object (np 1:7 it)) (into (np 1:15 \"the hole\" the (noun \"hole\"))) "
                 "(hand left) (using (np 1:42 (name \"Driver 2\"))) (turns 1))");
    expect_instr("screw the screw M6 into the hole using the screwdriver with 2.5 turns.",
                 "(screw 1:1 (verb \"screw\") (object (np 1:7 \"the screw M6\" the (noun \"screw\") (id \"M6\"))) (into "
                 "(np 1:25 \"the hole\" the (noun \"hole\"))) (using (np 1:40 \"the screwdriver\" the (noun "
                 "\"screwdriver\"))) (turns 2.5))");
}

static void test_transfer_look_wait_forms(void **state)
{
    (void)state;
    expect_instr("transfer the box to right hand.",
                 "(transfer 1:1 (verb \"transfer\") (object (np 1:10 \"the box\" the (noun \"box\"))) (hand right))");
    expect_instr("transfer it to the left hand.", "(transfer 1:1 (verb \"transfer\") (object (np 1:10 it)) (hand left))");
    expect_instr("look at the 3a.", "(look 1:1 (verb \"look\") (at (np 1:9 \"the 3a\" the (noun \"3a\"))))");
    expect_instr("wait 2 seconds.", "(wait 1:1 (verb \"wait\") (duration 1:6 2 \"2 seconds\"))");
    expect_instr("wait for 500 ms.", "(wait 1:1 (verb \"wait\") (duration 1:10 0.5 \"500 ms\"))");
}

static void test_scene_header_and_spans(void **state)
{
    (void)state;
    char *got = ast_of("scene \"Pick \\\"A\\\" cell\".\nwait 1 s.\n");
    assert_string_equal(got, "(plan \"t.wi\"\n  (scene 1:1 \"Pick \\\"A\\\" cell\")\n"
                             "  (wait 2:1 (verb \"wait\") (duration 2:6 1 \"1 s\"))\n)\n");
    free(got);

    const char *src = "# header\nwalk to\n  the shelf .\n";
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    assert_int_equal(grammar_parse("t.wi", src, strlen(src), &d, &plan), 0);
    assert_int_equal(plan->count, 1);
    ast_instr *in = plan->items[0];
    /* the instruction spans lines, from the verb through the '.' */
    assert_int_equal(in->span.line, 2);
    assert_int_equal(in->span.offset, 9);
    assert_int_equal(in->span.length, strlen("walk to\n  the shelf ."));
    assert_string_equal(in->target->text, "the shelf");
    assert_int_equal(in->target->span.line, 3);
    assert_int_equal(in->target->span.col, 3);
    assert_string_equal(plan->file, "t.wi");
    assert_ptr_equal(in->target->span.file, plan->file);
    ast_plan_free(plan);
    diag_sink_free(&d);
}

/* ---------------------------------------------------------------- noun phrases */

static void test_noun_phrase_split(void **state)
{
    (void)state;
    static const struct {
        const char *src;
        const char *noun, *ident;
        size_t nadj;
    } cases[] = {
        {"pick the red box.", "box", NULL, 1},    {"pick bolt M6.", "bolt", "M6", 0},
        {"pick the M6 bolt.", "bolt", NULL, 1},   {"pick bin 3.", "bin", "3", 0},
        {"pick fixture A.", "fixture", "A", 0},   {"pick the big red box 2.", "box", "2", 2},
        {"pick M6.", "M6", NULL, 0},              {"pick the left bin.", "bin", NULL, 1},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        diag_sink d;
        diag_sink_init(&d);
        ast_plan *plan;
        assert_int_equal(grammar_parse("t.wi", cases[i].src, strlen(cases[i].src), &d, &plan), 0);
        const ast_np *np = plan->items[0]->object;
        assert_int_equal(np->kind, AST_NP_WORDS);
        assert_string_equal(np->words[np->noun].text, cases[i].noun);
        assert_int_equal(np->noun, cases[i].nadj);
        if (cases[i].ident) assert_string_equal(np->words[np->ident].text, cases[i].ident);
        else assert_int_equal(np->ident, -1);
        ast_plan_free(plan);
        diag_sink_free(&d);
    }
}

static void test_word_flags_and_case(void **state)
{
    (void)state;
    const char *src = "PICK UP The Red BOX 3 WITH THE LEFT HAND.";
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    assert_int_equal(grammar_parse("t.wi", src, strlen(src), &d, &plan), 0);
    const ast_instr *in = plan->items[0];
    assert_int_equal(in->kind, AST_PICK);
    assert_string_equal(in->verb, "pick up");
    assert_int_equal(in->hand, AST_HAND_LEFT);
    assert_int_equal(in->hand_span.col, 23);
    const ast_np *np = in->object;
    assert_string_equal(np->text, "The Red BOX 3");
    assert_true(np->has_article);
    assert_int_equal(np->nwords, 3);
    assert_string_equal(np->words[0].lower, "red");
    assert_string_equal(np->words[1].lower, "box");
    assert_true(np->words[2].is_number && np->words[2].looks_like_id);
    assert_false(np->words[1].looks_like_id);
    ast_plan_free(plan);
    diag_sink_free(&d);
}

/* ---------------------------------------------------------------- units, comments, CRLF */

static void test_units_normalised(void **state)
{
    (void)state;
    static const struct {
        const char *src;
        ast_qty_kind kind;
        double value;
    } cases[] = {
        {"sidestep left 2 m.", AST_QTY_DISTANCE, 2},        {"sidestep left 30cm.", AST_QTY_DISTANCE, 0.3},
        {"sidestep left 12 mm.", AST_QTY_DISTANCE, 0.012},  {"sidestep left 1.5 metres.", AST_QTY_DISTANCE, 1.5},
        {"turn left 90 deg.", AST_QTY_ANGLE, 90},           {"turn left 30°.", AST_QTY_ANGLE, 30},
        {"turn left 180 Degrees.", AST_QTY_ANGLE, 180},     {"wait 2 s.", AST_QTY_DURATION, 2},
        {"wait 1.25 seconds.", AST_QTY_DURATION, 1.25},     {"wait 250 ms.", AST_QTY_DURATION, 0.25},
        {"wait 3 SEC.", AST_QTY_DURATION, 3},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        diag_sink d;
        diag_sink_init(&d);
        ast_plan *plan;
        assert_int_equal(grammar_parse("t.wi", cases[i].src, strlen(cases[i].src), &d, &plan), 0);
        const ast_quantity *q = plan->items[0]->amount;
        assert_int_equal(q->kind, cases[i].kind);
        assert_float_equal(q->value, cases[i].value, 1e-12);
        ast_plan_free(plan);
        diag_sink_free(&d);
    }
}

static void test_comments_and_crlf(void **state)
{
    (void)state;
    char *got = ast_of("# a plan\r\nwait 1 s. # short\r\n\r\n  # indented comment\r\nturn left # half\r\n 90 deg.\r\n");
    assert_string_equal(got, "(plan \"t.wi\"\n  (wait 2:1 (verb \"wait\") (duration 2:6 1 \"1 s\"))\n"
                             "  (turn 5:1 (verb \"turn\") (side left) (angle 6:2 90 \"90 deg\"))\n)\n");
    free(got);
    /* a CRLF source line is echoed without its '\r' */
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    const char *src = "wait 1 s.\r\nwalk to .\r\n";
    assert_int_equal(grammar_parse("t.wi", src, strlen(src), &d, &plan), -1);
    assert_int_equal(d.count, 1);
    assert_string_equal(d.items[0].source_line, "walk to .");
    assert_int_equal(d.items[0].col, 9);
    ast_plan_free(plan);
    diag_sink_free(&d);
}

/* ---------------------------------------------------------------- diagnostics */

static void test_syntax_diagnostics(void **state)
{
    (void)state;
    expect_diags("walk to .", "t.wi:1:9: error: expected a place after 'to'\n");
    expect_diags("walk to the shelf", "t.wi:1:18: error: missing '.' at end of instruction\n");
    expect_diags("pick the box\nwalk to the shelf.", "t.wi:1:13: error: missing '.' at end of instruction\n");
    expect_diags("walk to the shelf walk to the bin.", "t.wi:1:18: error: missing '.' at end of instruction\n");
    expect_diags("walk to the shelf to the bin.",
                 "t.wi:1:19: error: expected 'via', 'facing' or '.' after 'shelf', not 'to'\n");
    expect_diags("pick the box to the shelf.",
                 "t.wi:1:14: error: expected 'from', 'up', 'with' or '.' after 'box', not 'to'\n");
    expect_diags("put the box the shelf.", "t.wi:1:13: error: expected 'on', 'in' or 'at' after 'box', not 'the'\n");
    expect_diags("pick the.", "t.wi:1:9: error: expected a noun after 'the'\n");
    expect_diags("insert the pin into.", "t.wi:1:20: error: expected an object after 'into'\n");
    expect_diags("screw the bolt into the hole using.", "t.wi:1:35: error: expected a tool after 'using'\n");
    expect_diags("walk to the door facing.", "t.wi:1:24: error: expected an object or an angle after 'facing'\n");
    expect_diags("walk to the door via the hall,.", "t.wi:1:31: error: expected a place after ','\n");
    expect_diags("pick the box with 2 turns.",
                 "t.wi:1:19: error: expected 'the left hand', 'the right hand' or 'both hands' after 'with'\n");
    expect_diags("screw it into the hole with.",
                 "t.wi:1:28: error: expected 'the left hand', 'the right hand' or 'both hands' or a number of turns "
                 "after 'with'\n");
    expect_diags("pick the box with the left hadn.", "t.wi:1:28: error: expected 'hand' after 'left', not 'hadn'\n");
    expect_diags("transfer it to the left bin.", "t.wi:1:25: error: expected 'hand' after 'left', not 'bin'\n");
    expect_diags("turn.", "t.wi:1:5: error: expected 'to', 'left' or 'right' after 'turn', not '.'\n");
    expect_diags("sidestep left.", "t.wi:1:14: error: expected a distance (such as '30 cm') after 'left'\n");
    expect_diags("wait.", "t.wi:1:5: error: expected a duration (such as '2 s') after 'wait'\n");
    expect_diags("look the box.", "t.wi:1:6: error: expected 'at' after 'look', not 'the'\n");
    expect_diags("scene.", "t.wi:1:6: error: expected a quoted scene name after 'scene', such as \"Assembly cell\"\n");
    expect_diags("wlak to the door.", "t.wi:1:1: error: unknown instruction 'wlak'; did you mean 'walk'?\n");
    expect_diags("grab the box.",
                 "t.wi:1:1: error: unknown instruction 'grab' (expected walk, turn, sidestep, pick, place, put, carry, "
                 "insert, screw, transfer, look or wait)\n");
    expect_diags(". wait 1 s.", "t.wi:1:1: error: expected an instruction before '.'\n");
}

static void test_value_diagnostics(void **state)
{
    (void)state;
    expect_diags("wait 3 kg.", "t.wi:1:8: error: unknown unit 'kg' (m, cm, mm, deg, °, s)\n");
    expect_diags("wait 3kg.", "t.wi:1:6: error: unknown unit 'kg' (m, cm, mm, deg, °, s)\n");
    expect_diags("turn left 90 dg.", "t.wi:1:14: error: unknown unit 'dg'; did you mean 'deg'?\n");
    expect_diags("turn left 90.", "t.wi:1:11: error: missing unit after '90' (m, cm, mm, deg, °, s)\n");
    expect_diags("sidestep left 30 deg.", "t.wi:1:15: error: 'sidestep' needs a distance, not the angle '30 deg'\n");
    expect_diags("turn left 2 s.", "t.wi:1:11: error: 'turn' needs an angle, not the duration '2 s'\n");
    expect_diags("walk to x facing 3 cm.", "t.wi:1:18: error: 'facing' needs an angle, not the distance '3 cm'\n");
    expect_diags("wait 5 m.", "t.wi:1:6: error: 'wait' needs a duration, not the distance '5 m'\n");
    expect_diags("turn left 400 deg.",
                 "t.wi:1:11: error: a turn angle must be more than 0 and at most 360 degrees, not '400 deg'\n");
    expect_diags("wait -2 s.", "t.wi:1:6: error: a wait duration must be positive, not '-2 s'\n");
    expect_diags("sidestep right 0 cm.", "t.wi:1:16: error: a sidestep distance must be positive, not '0 cm'\n");
    expect_diags("screw it into the hole with 0 turns.", "t.wi:1:29: error: the number of turns must be positive\n");
    expect_diags("wait 1111111111111111111111111111111111111111111111111111111111111111111111 s.",
                 "t.wi:1:6: error: number '11111111111111111111...' is too long\n");
    expect_diags("pick \"\".", "t.wi:1:6: error: empty name \"\"\n");
    expect_diags("pick the box with the left hand with both hands.", "t.wi:1:33: error: the hand is given twice\n");
    expect_diags("pick the box from a from b.", "t.wi:1:21: error: 'from' is given twice\n");
    expect_diags("walk to x via a via b.",
                 "t.wi:1:17: error: 'via' is given twice; list every place in one 'via' (A, B and C)\n");
    expect_diags("walk to x facing a facing 3 deg.", "t.wi:1:20: error: 'facing' is given twice\n");
    expect_diags("screw a into b using c using d.", "t.wi:1:24: error: 'using' is given twice\n");
    expect_diags("screw a into b with 1 turn with 2 turns.", "t.wi:1:28: error: the number of turns is given twice\n");
    expect_diags("wait 1 s.\nscene \"A\".", "t.wi:2:1: error: the scene header must come before the first instruction\n");
    expect_diags("scene \"A\".\nscene \"B\".", "t.wi:2:1: error: the scene is already named \"A\" at line 1\n");
    expect_diags("scene \"\".", "t.wi:1:7: error: empty scene name\n");
}

static void test_lexical_diagnostics(void **state)
{
    (void)state;
    expect_diags("walk to the shelf % now.", "t.wi:1:19: error: unexpected character '%'\n");
    expect_diags("wait 1 s.\x01", "t.wi:1:10: error: unexpected control character 0x01\n");
    expect_diags("walk to the caf\xc3\xa9 \xff.", "t.wi:1:18: error: invalid UTF-8 byte 0xff\n");
    expect_diags("walk to x\xc0\xaf.", "t.wi:1:10: error: invalid UTF-8 byte 0xc0\nt.wi:1:11: error: invalid UTF-8 byte 0xaf\n");
    expect_diags("pick \"a\\qb\".", "t.wi:1:8: error: unknown escape '\\q' in string (only \\\" and \\\\)\n");
    expect_diags("pick \"x\xfe\".", "t.wi:1:8: error: invalid UTF-8 byte 0xfe in string\n");
    /* the string runs to the end of the line, taking the '.' with it */
    expect_diags("scene \"Cell.\nwait 1 s.",
                 "t.wi:1:7: error: unterminated string (missing closing '\"')\n"
                 "t.wi:1:13: error: missing '.' at end of instruction\n");
    int rc;
    char *got = diags_of_n("wait 1 s.\0", 10, &rc);
    assert_string_equal(got, "t.wi:1:10: error: unexpected control character 0x00\n");
    assert_int_equal(rc, -1);
    free(got);
    /* columns count characters, not bytes */
    expect_diags("walk to the café, .", "t.wi:1:17: error: expected 'via', 'facing' or '.' after 'café', not ','\n");
}

static void test_recovery_reports_every_error(void **state)
{
    (void)state;
    const char *src = "walk to .\n"
                      "turn .\n"
                      "turn left 3 kg.\n"
                      "pick the box from\n"
                      "walk to the bin.\n"
                      "put the box the shelf.\n"
                      "place the box\n"
                      "screw it into the hole.\n"
                      "look at the screw";
    expect_diags(src, "t.wi:1:9: error: expected a place after 'to'\n"
                      "t.wi:2:6: error: expected 'to', 'left' or 'right' after 'turn', not '.'\n"
                      "t.wi:3:13: error: unknown unit 'kg' (m, cm, mm, deg, °, s)\n"
                      "t.wi:5:1: error: expected a place after 'from'\n"
                      "t.wi:6:13: error: expected 'on', 'in' or 'at' after 'box', not 'the'\n"
                      /* a line-initial "screw" may continue a name: "the box screw" */
                      "t.wi:8:7: error: expected 'on', 'in' or 'at' after 'screw', not 'it'\n"
                      "t.wi:9:18: error: missing '.' at end of instruction\n");
    /* what is well-formed survives: the walk of line 5 and the look (a turn
     * whose angle is in error does not become a turn without one) */
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    assert_int_equal(grammar_parse("t.wi", src, strlen(src), &d, &plan), -1);
    assert_int_equal(plan->count, 2);
    assert_int_equal(plan->items[0]->kind, AST_WALK);
    assert_int_equal(plan->items[0]->span.line, 5);
    assert_int_equal(plan->items[1]->kind, AST_LOOK);
    ast_plan_free(plan);
    diag_sink_free(&d);
}

static void test_too_many_errors_stop(void **state)
{
    (void)state;
    char src[400];
    memset(src, '%', 300);
    src[300] = 0;
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    assert_int_equal(grammar_parse("t.wi", src, 300, &d, &plan), -1);
    assert_int_equal(d.errors, 100);
    assert_int_equal(d.items[d.count - 1].level, DIAG_NOTE);
    assert_string_equal(d.items[d.count - 1].message, "too many errors; stopping after 100");
    ast_plan_free(plan);
    diag_sink_free(&d);
}

static void test_diagnostic_shows_line_and_caret(void **state)
{
    (void)state;
    const char *src = "wait 1 s.\n\tturn left 90 dgr.\n";
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    grammar_parse("t.wi", src, strlen(src), &d, &plan);
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    diag_print(&d, out);
    fclose(out);
    assert_string_equal(text, "t.wi:2:15: error: unknown unit 'dgr' (m, cm, mm, deg, °, s)\n"
                              "  \tturn left 90 dgr.\n"
                              "  \t             ^~~\n");
    free(text);

    /* sema reports at AST spans the same way */
    diag_sink_free(&d);
    diag_sink_init(&d);
    ast_plan_free(plan);
    src = "pick the red bx.\n";
    assert_int_equal(grammar_parse("t.wi", src, strlen(src), &d, &plan), 0);
    assert_int_equal(ast_diag(&d, plan, DIAG_ERROR, plan->items[0]->object->span, "unknown object '%s'",
                              plan->items[0]->object->text),
                     -1);
    text = NULL;
    out = open_memstream(&text, &len);
    diag_print(&d, out);
    fclose(out);
    assert_string_equal(text, "t.wi:1:6: error: unknown object 'the red bx'\n  pick the red bx.\n       ^~~~~~~~~~\n");
    free(text);
    ast_plan_free(plan);
    diag_sink_free(&d);
}

/* ---------------------------------------------------------------- tokens, files */

static void test_token_dump(void **state)
{
    (void)state;
    const char *src = "Pick up bolt M6 # c\nwith 30cm, 90° \"a b\".";
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(grammar_dump_tokens("t.wi", src, strlen(src), out, &d), 0);
    fclose(out);
    assert_string_equal(text, "1:1 PICK 'Pick'\n1:6 UP 'up'\n1:9 WORD 'bolt'\n1:14 WORD 'M6'\n"
                              "2:1 WITH 'with'\n2:6 NUMBER '30'\n2:8 WORD 'cm'\n2:10 COMMA ','\n"
                              "2:12 NUMBER '90'\n2:14 DEGREE '°'\n2:16 STRING '\"a b\"'\n2:21 DOT '.'\n2:22 EOF\n");
    free(text);
    diag_sink_free(&d);
}

static void test_parse_file(void **state)
{
    (void)state;
    const char *path = test_tmp_path("plan.wi");
    test_write_file(path, "walk to the shelf.\nwait 1 s.\n");
    diag_sink d;
    diag_sink_init(&d);
    ast_plan *plan;
    assert_int_equal(grammar_parse_file(path, &d, &plan), 0);
    assert_int_equal(plan->count, 2);
    assert_string_equal(plan->file, path);
    ast_plan_free(plan);
    assert_int_equal(grammar_parse_file(test_tmp_path("missing.wi"), &d, &plan), -1);
    assert_null(plan);
    assert_int_equal(d.errors, 1);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_forms),
        cmocka_unit_test(test_turn_and_step_forms),
        cmocka_unit_test(test_pick_forms),
        cmocka_unit_test(test_place_carry_forms),
        cmocka_unit_test(test_insert_screw_forms),
        cmocka_unit_test(test_transfer_look_wait_forms),
        cmocka_unit_test(test_scene_header_and_spans),
        cmocka_unit_test(test_noun_phrase_split),
        cmocka_unit_test(test_word_flags_and_case),
        cmocka_unit_test(test_units_normalised),
        cmocka_unit_test(test_comments_and_crlf),
        cmocka_unit_test(test_syntax_diagnostics),
        cmocka_unit_test(test_value_diagnostics),
        cmocka_unit_test(test_lexical_diagnostics),
        cmocka_unit_test(test_recovery_reports_every_error),
        cmocka_unit_test(test_too_many_errors_stop),
        cmocka_unit_test(test_diagnostic_shows_line_and_caret),
        cmocka_unit_test(test_token_dump),
        cmocka_unit_test(test_parse_file),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
