/* BVH reader and writer: known FK answers, number syntax, a malformed-input
 * corpus with exact diagnostics, writer exactness and continuity, and the
 * round trip of every BVH file in the shared capture. */
#include "tests/support/testutil.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "runtime/core/bvh.h"
#include "runtime/core/fileio.h"

/* ------------------------------------------------------------------ helpers */

static void assert_vec3_near(vec3 a, vec3 b, double tol)
{
    if (!(vec3_dist(a, b) <= tol)) fail_msg("(%.9g %.9g %.9g) != (%.9g %.9g %.9g)", a.x, a.y, a.z, b.x, b.y, b.z);
}

static void assert_quat_equal(quat a, quat b)
{
    if (!(a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z))
        fail_msg("(%.17g %.17g %.17g %.17g) != (%.17g %.17g %.17g %.17g)", a.w, a.x, a.y, a.z, b.w, b.x, b.y, b.z);
}

static void parse_ok(const char *text, skeleton *s, motion *m)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[1024];
    if (bvh_parse("t.bvh", text, strlen(text), s, m, &d)) fail_msg("parse failed: %s", diag_first_error(&d, msg, sizeof msg));
    assert_int_equal(d.count, 0);
    diag_sink_free(&d);
}

/* Writes to a NUL-terminated memory buffer. */
static char *write_to_memory(const skeleton *s, const motion *m, size_t *len)
{
    char *buf = NULL;
    size_t n = 0;
    FILE *fp = open_memstream(&buf, &n);
    assert_non_null(fp);
    assert_int_equal(bvh_write(fp, s, m), 0);
    assert_int_equal(fclose(fp), 0);
    if (len) *len = n;
    return buf;
}

/* The frame values of a BVH text read independently with strtod: everything
 * after the "Frame Time:" line. */
static double *frame_values(const char *text, size_t *count)
{
    const char *p = strstr(text, "Frame Time:");
    assert_non_null(p);
    p = strchr(p, '\n');
    assert_non_null(p);
    size_t cap = 1024, n = 0;
    double *v = malloc(cap * sizeof *v);
    assert_non_null(v);
    for (;;) {
        char *e;
        double x = strtod(p, &e);
        if (e == p) break;
        if (n == cap) {
            cap *= 2;
            v = realloc(v, cap * sizeof *v);
            assert_non_null(v);
        }
        v[n++] = x;
        p = e;
    }
    *count = n;
    return v;
}

/* ------------------------------------------------------- known FK answers */

#define CHAIN(channels, values)                                                                            \
    "HIERARCHY\nROOT A\n{\n  OFFSET 0 0 0\n  CHANNELS " channels "\n  JOINT B\n  {\n    OFFSET 0 1 0\n" \
    "    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 1\n" values "\n"

static void fk_chain(const char *text, vec3 *b, vec3 *tip)
{
    skeleton s;
    motion m;
    parse_ok(text, &s, &m);
    vec3 p[2];
    quat g[2];
    fk_frame(&s, &m, 0, p, g);
    *b = p[1];
    *tip = fk_end_site(&s, 1, p, g);
    skel_free(&s);
    motion_free(&m);
}

/* Z=90, X=90 applied in the listed order give different poses. */
static void test_channel_order_matters(void **state)
{
    (void)state;
    vec3 b, tip;
    fk_chain(CHAIN("3 Zrotation Xrotation Yrotation", "90 90 0"), &b, &tip); /* Rz(90) Rx(90) */
    assert_vec3_near(b, vec3_make(0, 0, 1), 1e-12);
    assert_vec3_near(tip, vec3_make(0, 0, 2), 1e-12);
    fk_chain(CHAIN("3 Xrotation Zrotation Yrotation", "90 90 0"), &b, &tip); /* Rx(90) Rz(90) */
    assert_vec3_near(b, vec3_make(-1, 0, 0), 1e-12);
    assert_vec3_near(tip, vec3_make(-2, 0, 0), 1e-12);
    /* two rotation channels compose in file order too */
    fk_chain(CHAIN("2 Xrotation Zrotation", "90 90"), &b, &tip);
    assert_vec3_near(b, vec3_make(-1, 0, 0), 1e-12);
    /* a single channel */
    fk_chain(CHAIN("1 Yrotation", "-90"), &b, &tip);
    assert_vec3_near(b, vec3_make(0, 1, 0), 1e-12);
}

/* Rotations equal quat_from_euler of the channel values in the joint's order,
 * for every order; the reader keeps layouts and End Sites. */
static void test_rotation_matches_quat_from_euler(void **state)
{
    (void)state;
    static const char *orders[6] = {"Xrotation Yrotation Zrotation", "Xrotation Zrotation Yrotation",
                                    "Yrotation Xrotation Zrotation", "Yrotation Zrotation Xrotation",
                                    "Zrotation Xrotation Yrotation", "Zrotation Yrotation Xrotation"};
    for (int o = 0; o < 6; o++) {
        char chans[64], text[1024];
        snprintf(chans, sizeof chans, "3 %s", orders[o]);
        /* values listed in channel order: first, second, third axis */
        snprintf(text, sizeof text, CHAIN("%s", "12.5 -33.25 71"), chans);
        skeleton s;
        motion m;
        parse_ok(text, &s, &m);
        assert_int_equal(skel_rotation_order(&s.joints[0]), o);
        int ax[3];
        euler_axes((euler_order)o, ax);
        double deg[3] = {12.5, -33.25, 71};
        vec3 angles = vec3_zero();
        for (int i = 0; i < 3; i++) angles = vec3_set(angles, ax[i], deg[i] * GEOM_DEG);
        quat q = quat_from_euler(angles, (euler_order)o), r = motion_rot(&m, 0)[0];
        assert_quat_equal(q, r);
        assert_int_equal(s.joints[1].nchannels, 0);
        assert_true(s.joints[1].has_end_site);
        assert_vec3_near(s.joints[1].end_site, vec3_make(0, 1, 0), 0);
        skel_free(&s);
        motion_free(&m);
    }
}

/* Position channels replace the offset components they name; joints without
 * channels keep their offset and no rotation. */
static void test_translation_sources(void **state)
{
    (void)state;
    const char *text = "HIERARCHY\nROOT R\n{\n OFFSET 1 2 3\n CHANNELS 3 Xposition Yposition Zposition\n"
                       " JOINT P\n {\n  OFFSET 4 10 6\n  CHANNELS 1 Yposition\n"
                       "  JOINT N\n  {\n   OFFSET 5 0 0\n   End Site\n   {\n    OFFSET 0 0 1\n   }\n  }\n }\n}\n"
                       "MOTION\nFrames: 2\nFrame Time: 0.5\n10 20 30 7\n0 0 0 0\n";
    skeleton s;
    motion m;
    parse_ok(text, &s, &m);
    assert_int_equal(s.njoints, 3);
    assert_int_equal(m.nframes, 2);
    assert_true(m.fps == 2.0);
    assert_int_equal(s.joints[2].parent, 1);
    assert_vec3_near(motion_trans(&m, 0)[0], vec3_make(10, 20, 30), 0);
    assert_vec3_near(motion_trans(&m, 0)[1], vec3_make(4, 7, 6), 0);
    assert_vec3_near(motion_trans(&m, 0)[2], vec3_make(5, 0, 0), 0);
    vec3 p[3];
    quat g[3];
    fk_frame(&s, &m, 0, p, g);
    assert_vec3_near(p[1], vec3_make(14, 27, 36), 1e-12);
    assert_vec3_near(p[2], vec3_make(19, 27, 36), 1e-12);
    assert_vec3_near(fk_end_site(&s, 2, p, g), vec3_make(19, 27, 37), 1e-12);
    assert_quat_equal(motion_rot(&m, 1)[2], quat_identity());
    skel_free(&s);
    motion_free(&m);
}

/* Scientific notation, signs, tabs, CRLF, a byte-order mark, braces on the
 * name line and ragged white space read the same as plain text. */
static void test_syntax_variants(void **state)
{
    (void)state;
    const char *plain = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
                        " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                        " JOINT Left Leg\n {\n  OFFSET 1 -2 0.5\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                        "  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\n"
                        "MOTION\nFrames: 2\nFrame Time: 0.008333\n"
                        "15 -0.25 0.5 5 3 100 0.001 -1200 0\n0 0 0 0 0 0 0 0 0\n";
    const char *odd = "\xEF\xBB\xBFHIERARCHY\r\nROOT\tHips {\r\n\t OFFSET\t0 0 0 \r\n"
                      "\tCHANNELS\t6 Xposition Yposition\tZposition Zrotation Xrotation Yrotation\r\n"
                      "\tJOINT   Left Leg  \r\n\t{\r\n\t\tOFFSET 1e0 -2.0E+0 .5\r\n\r\n"
                      "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\r\n"
                      "\t\tEnd Site { OFFSET 0 -1e-0 0 }\r\n\t}\r\n}\r\n"
                      "MOTION\r\nFrames:\t2\r\nFrame   Time:\t8.333e-3\r\n"
                      "1.5e1\t-2.5E-1  .5\t5.  +3 1e+2 1E-3 -1.2e3 -0 \r\n 0 0 0 0 0 0 0 0 0";
    skeleton s1, s2;
    motion m1, m2;
    parse_ok(plain, &s1, &m1);
    parse_ok(odd, &s2, &m2);
    assert_int_equal(s1.njoints, 2);
    assert_int_equal(s2.njoints, 2);
    assert_string_equal(s2.joints[1].name, "Left Leg");
    assert_vec3_near(s2.joints[1].offset, s1.joints[1].offset, 0);
    assert_vec3_near(s2.joints[1].end_site, s1.joints[1].end_site, 0);
    assert_true(m1.fps == m2.fps);
    for (int f = 0; f < 2; f++)
        for (int j = 0; j < 2; j++) {
            assert_vec3_near(motion_trans(&m1, f)[j], motion_trans(&m2, f)[j], 0);
            assert_quat_equal(motion_rot(&m1, f)[j], motion_rot(&m2, f)[j]);
        }
    assert_vec3_near(motion_trans(&m1, 0)[0], vec3_make(15, -0.25, 0.5), 0);
    skel_free(&s1);
    skel_free(&s2);
    motion_free(&m1);
    motion_free(&m2);
}

static uint64_t rng_state = 0x9E3779B97F4A7C15u;
static uint64_t next_random(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}
static double random_unit(void) { return (double)(next_random() >> 11) / 9007199254740992.0; }

/* The fast decimal reader gives strtod's double, bit for bit, on every form. */
static void test_numbers_match_strtod(void **state)
{
    (void)state;
    enum { N = 6000 };
    static const char *fixed[] = {"0.1", "0.2", "0.3", "1e23", "8.98846567431158e307", "1.7976931348623157e308",
                                  "4.9e-324", "2.2250738585072014e-308", "9007199254740993", "9007199254740992",
                                  "123456789012345678901234567890", "0.000000000000000000000000000000001234",
                                  "1.00000000000000000000000000000000000001", "0000.5", "-0", "5.", ".5e-3",
                                  "2.47032822920623272e-324", "7.2057594037927933e16", "1e-22", "1e22",
                                  "3.0000000000000000001", "0.0083333", "-452.225", "5.1072e-06"};
    size_t nfixed = sizeof fixed / sizeof fixed[0];
    char *text = malloc(N * 48 + 512);
    char **tokens = malloc(N * sizeof *tokens);
    assert_non_null(text);
    assert_non_null(tokens);
    char *o = text + sprintf(text, "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
                                   "}\nMOTION\nFrames: %d\nFrame Time: 1\n", N / 3);
    for (int i = 0; i < N; i++) {
        double v = (random_unit() - 0.5) * pow(10.0, (double)(int)(next_random() % 40) - 20);
        tokens[i] = o;
        switch (i < (int)nfixed ? -1 : (int)(next_random() % 6)) {
        case -1: o += sprintf(o, "%s", fixed[i]); break;
        case 0: o += sprintf(o, "%.17g", v); break;
        case 1: o += sprintf(o, "%.6f", v); break;
        case 2: o += sprintf(o, "%e", v); break;
        case 3: o += sprintf(o, "%.3E", v); break;
        case 4: o += sprintf(o, "%.20g", v * 1e-280); break;
        default: o += sprintf(o, "%.25f", v); break;
        }
        *o++ = i % 3 == 2 ? '\n' : ' ';
    }
    *o = 0;
    skeleton s;
    motion m;
    parse_ok(text, &s, &m);
    for (int i = 0; i < N; i++) {
        double expect = strtod(tokens[i], NULL);
        double got = vec3_get(motion_trans(&m, i / 3)[0], i % 3);
        if (memcmp(&expect, &got, sizeof got) != 0)
            fail_msg("'%.*s' read as %.17g, strtod says %.17g", (int)strcspn(tokens[i], " \n"), tokens[i], got, expect);
    }
    skel_free(&s);
    motion_free(&m);
    free(tokens);
    free(text);
}

/* --------------------------------------------------------- malformed input */

#define L01 "HIERARCHY\n"
#define L02 "ROOT Hips\n"
#define L03 "{\n"
#define L04 "\tOFFSET 0 0 0\n"
#define L05 "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
#define L06 "\tJOINT Spine\n"
#define L07 "\t{\n"
#define L08 "\t\tOFFSET 0 10 0\n"
#define L09 "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
#define L10_13 "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n"
#define L10_14 L10_13 "\t}\n"
#define L10_15 L10_14 "}\n"
#define L16 "MOTION\n"
#define L17 "Frames: 2\n"
#define L18 "Frame Time: 0.04\n"
#define L19 "0 90 0 0 0 0 0 0 0\n"
#define L20 "1 90 0 10 0 0 0 0 0\n"
#define HIER_TO(n) L01 L02 L03 L04 L05 L06 L07 L08 n
#define HIER HIER_TO(L09) L10_15
#define GOOD HIER L16 L17 L18 L19 L20

typedef struct {
    const char *what, *text, *expect;
} bad_case;

static const bad_case bad_cases[] = {
    {"empty file", "", "bad.bvh:1:1: error: expected 'HIERARCHY', found end of file"},
    {"not a BVH", "HIERARCHY_\n", "bad.bvh:1:1: error: expected 'HIERARCHY', found 'HIERARCHY_'"},
    {"no ROOT", L01 "JOINT Hips\n", "bad.bvh:2:1: error: expected 'ROOT', found 'JOINT'"},
    {"truncated hierarchy", L01 L02 L03 L04, "bad.bvh:5:1: error: unexpected end of file inside joint 'Hips'"},
    {"truncated in OFFSET", L01 L02 L03 "\tOFFSET 0 0", "bad.bvh:4:12: error: OFFSET: expected a number, found end of file"},
    {"missing name", L01 "ROOT \n{\n", "bad.bvh:2:6: error: expected a joint name after 'ROOT'"},
    {"missing opening brace", L01 L02 L04, "bad.bvh:3:2: error: expected '{' after joint name 'Hips', found 'OFFSET'"},
    {"missing closing brace", HIER_TO(L09) L10_13 "}\n" L16 L17 L18 L19 L20,
     "bad.bvh:15:1: error: missing '}' to close joint 'Hips' (opened at line 3)"},
    {"extra closing brace", HIER "}\n" L16, "bad.bvh:16:1: error: expected 'MOTION' after the hierarchy, found '}'"},
    {"unknown keyword", HIER_TO(L09) "\t\tJOINTS Neck\n", "bad.bvh:10:3: error: unknown keyword 'JOINTS'"},
    {"missing OFFSET", L01 L02 L03 L05 L06, "bad.bvh:5:2: error: expected 'OFFSET' in joint 'Hips', found 'JOINT'"},
    {"OFFSET after children", HIER_TO(L09) L10_14 "\tOFFSET 1 1 1\n}\n",
     "bad.bvh:15:2: error: OFFSET of joint 'Hips' must come before its children"},
    {"bad channel name", L01 L02 L03 L04 "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrot Yrotation\n",
     "bad.bvh:5:53: error: unknown channel 'Xrot'"},
    {"channel count", HIER_TO("\t\tCHANNELS 7 Zrotation\n"),
     "bad.bvh:9:12: error: CHANNELS: expected a channel count from 0 to 6, found '7'"},
    {"too few channel names", HIER_TO("\t\tCHANNELS 3 Zrotation Xrotation\n") L10_15,
     "bad.bvh:10:3: error: CHANNELS: expected 3 channel names, found 2 before 'End'"},
    {"duplicate channel", HIER_TO("\t\tCHANNELS 3 Zrotation Xrotation Zrotation\n"),
     "bad.bvh:9:34: error: duplicate channel 'Zrotation' in joint 'Spine'"},
    {"End without Site", HIER_TO(L09) "\t\tEnd Sight\n", "bad.bvh:10:7: error: expected 'Site' after 'End', found 'Sight'"},
    {"duplicate joint name", L01 L02 L03 L04 "\tJOINT Hips\n", "bad.bvh:5:8: error: duplicate joint name 'Hips'"},
    {"two roots", HIER L02, "bad.bvh:16:1: error: more than one ROOT (only one skeleton per file is supported)"},
    {"missing MOTION", HIER L17, "bad.bvh:16:1: error: expected 'MOTION' after the hierarchy, found 'Frames:'"},
    {"negative frame count", HIER L16 "Frames: -2\n",
     "bad.bvh:17:9: error: expected a frame count after 'Frames:', found '-2'"},
    {"frame count over the limit", HIER L16 "Frames: 20000000\n" L18,
     "bad.bvh:17:9: error: frame count '20000000' exceeds the limit of 10000000"},
    {"absurd frame count", HIER L16 "Frames: 5000000\n" L18 L19 L20,
     "bad.bvh:17:9: error: 'Frames: 5000000' needs at least 89999999 bytes of frame data but only 39 follow"},
    {"zero frame time", HIER L16 L17 "Frame Time: 0\n" L19 L20,
     "bad.bvh:18:13: error: frame time must be positive, found '0'"},
    {"negative frame time", HIER L16 L17 "Frame Time: -0.04\n" L19 L20,
     "bad.bvh:18:13: error: frame time must be positive, found '-0.04'"},
    {"data on the frame time line", HIER L16 L17 "Frame Time: 0.04 0 90\n" L19 L20,
     "bad.bvh:18:18: error: unexpected '0' after the frame time (frames start on the next line)"},
    {"too few values", HIER L16 L17 L18 L19 "1 90 0 10 0 0 0 0\n",
     "bad.bvh:20:18: error: frame 2 of 2: expected 9 values, found 8"},
    {"too many values", HIER L16 L17 L18 "0 90 0 0 0 0 0 0 0 7 8\n" L20,
     "bad.bvh:19:20: error: frame 1 of 2: expected 9 values, found 11"},
    {"empty frame line", HIER L16 L17 L18 "\n" "0.0000000 90.0000000 0 0 0 0 0 0 0\n", "bad.bvh:19:1: error: frame 1 of 2: expected 9 values, found 0"},
    {"NaN value", HIER L16 L17 L18 L19 "1 90 0 10 nan 0 0 0 0\n",
     "bad.bvh:20:11: error: frame 2 of 2: value 'nan' is not finite"},
    {"Inf in OFFSET", L01 L02 L03 "\tOFFSET 0 -inf 0\n", "bad.bvh:4:11: error: OFFSET: value '-inf' is not finite"},
    {"overflowing value", HIER L16 L17 L18 "0 90 0 1e999 0 0 0 0 0\n" L20,
     "bad.bvh:19:8: error: frame 1 of 2: value '1e999' is out of range"},
    {"malformed number", HIER L16 L17 L18 L19 "1 90 0 10 0 0 1.2.3 0 0\n",
     "bad.bvh:20:15: error: frame 2 of 2: malformed number '1.2.3'"},
    {"number glued to text", HIER L16 L17 L18 "0 90 0 0 0 0 0 0 0x1\n" L20,
     "bad.bvh:19:18: error: frame 1 of 2: malformed number '0x1'"},
    {"word among the values", HIER L16 L17 L18 L19 "1 90 0 10 0 0 0 0 zero\n",
     "bad.bvh:20:19: error: frame 2 of 2: expected a number, found 'zero'"},
    {"truncated frames", HIER L16 "Frames: 3\n" L18 "0.000000 90.000000 0 0 0 0 0 0 0\n1 90 0 10 0 0 0 0 0\n",
     "bad.bvh:21:1: error: file ends after 2 of 3 frames"},
    {"truncated frame line", HIER L16 L17 L18 "0.000000 90.000000 0 0 0 0 0 0 0\n" "1 90 0 1", "bad.bvh:20:9: error: frame 2 of 2: expected 9 values, found 4"},
    {"more frames than declared", HIER L16 "Frames: 1\n" L18 L19 L20,
     "bad.bvh:20:1: error: more frame lines than the 1 given by 'Frames:'"},
    {"long joint name", L01 "ROOT A123456789012345678901234567890123456789012345678901234567890123\n",
     "bad.bvh:2:6: error: joint name is longer than 63 characters"},
};

static void expect_diagnostic(const char *what, const char *text, size_t len, const char *expect)
{
    diag_sink d;
    diag_sink_init(&d);
    skeleton s;
    motion m;
    int rc = bvh_parse("bad.bvh", text, len, &s, &m, &d);
    char msg[1024];
    diag_first_error(&d, msg, sizeof msg);
    if (rc != -1 || d.count != 1 || d.errors != 1 || strcmp(msg, expect) != 0)
        fail_msg("%s: rc %d, %zu diagnostics, first:\n  %s\nexpected:\n  %s", what, rc, d.count, msg, expect);
    assert_null(s.joints);
    assert_null(m.rot);
    diag_sink_free(&d);
}

static void test_malformed_corpus(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof bad_cases / sizeof bad_cases[0]; i++) {
        const bad_case *c = &bad_cases[i];
        expect_diagnostic(c->what, c->text, strlen(c->text), c->expect);
        /* the same text not NUL-terminated: nothing may read past len */
        size_t n = strlen(c->text);
        char *copy = malloc(n ? n : 1);
        assert_non_null(copy);
        memcpy(copy, c->text, n);
        expect_diagnostic(c->what, copy, n, c->expect);
        free(copy);
    }
    /* the good text the corpus is made from parses */
    skeleton s;
    motion m;
    parse_ok(GOOD, &s, &m);
    assert_int_equal(m.nframes, 2);
    skel_free(&s);
    motion_free(&m);
}

/* Nesting depth and joint count limits, at the limit and one past it. */
static char *chain_text(int depth, int siblings)
{
    size_t cap = (size_t)(depth + siblings) * 64 + 256, n = 0;
    char *t = malloc(cap);
    assert_non_null(t);
    n += (size_t)sprintf(t + n, "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for (int i = 1; i < depth; i++) n += (size_t)sprintf(t + n, "JOINT J%d\n{\nOFFSET 0 1 0\n", i);
    for (int i = 0; i < siblings; i++) n += (size_t)sprintf(t + n, "JOINT S%d\n{\nOFFSET 1 0 0\n}\n", i);
    for (int i = 1; i < depth; i++) n += (size_t)sprintf(t + n, "}\n");
    sprintf(t + n, "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
    return t;
}

static void test_limits(void **state)
{
    (void)state;
    char expect[256];
    skeleton s;
    motion m;
    char *t = chain_text(SKEL_MAX_DEPTH, 0);
    parse_ok(t, &s, &m);
    assert_int_equal(s.njoints, SKEL_MAX_DEPTH);
    skel_free(&s);
    motion_free(&m);
    free(t);
    /* joint J64 is one too deep: its JOINT line is line 5 + 3 * 63 + 1 */
    t = chain_text(SKEL_MAX_DEPTH + 1, 0);
    snprintf(expect, sizeof expect, "bad.bvh:%d:1: error: joints nested more than %d deep", 6 + 3 * (SKEL_MAX_DEPTH - 1),
             SKEL_MAX_DEPTH);
    expect_diagnostic("too deep", t, strlen(t), expect);
    free(t);

    t = chain_text(1, SKEL_MAX_JOINTS - 1);
    parse_ok(t, &s, &m);
    assert_int_equal(s.njoints, SKEL_MAX_JOINTS);
    skel_free(&s);
    motion_free(&m);
    free(t);
    t = chain_text(1, SKEL_MAX_JOINTS);
    snprintf(expect, sizeof expect, "bad.bvh:%d:1: error: more than %d joints", 6 + 4 * (SKEL_MAX_JOINTS - 1),
             SKEL_MAX_JOINTS);
    expect_diagnostic("too many joints", t, strlen(t), expect);
    free(t);
}

/* ------------------------------------------------------------------ writer */

/* A one-joint skeleton whose frames hold the given translations. */
static void position_motion(skeleton *s, motion *m, const vec3 *values, int n)
{
    assert_int_equal(skel_init(s, 1), 0);
    strcpy(s->joints[0].name, "R");
    s->joints[0].parent = -1;
    s->joints[0].nchannels = 3;
    s->joints[0].channels[0] = CHAN_XPOS;
    s->joints[0].channels[1] = CHAN_YPOS;
    s->joints[0].channels[2] = CHAN_ZPOS;
    assert_int_equal(motion_init(m, n, 1, 30), 0);
    for (int f = 0; f < n; f++) motion_trans(m, f)[0] = values[f];
}

/* Printed digits are exactly printf's %.6f (zeros stripped), ties included;
 * output is byte-for-byte deterministic. */
static void test_writer_number_format(void **state)
{
    (void)state;
    enum { N = 3000 };
    vec3 *v = malloc(N * sizeof *v);
    assert_non_null(v);
    /* 0.0078125 and 0.0234375 are exact binary ties at the sixth decimal: halves go to even */
    static const double special[] = {0.0078125, -0.0078125, 0.0234375, -1.0234375, 0.0000005, 2.5e-7, -4e-7, 1e-7, 123456.0000005,
                                     0.1234565, 2.0000005, 999999.9999995, 5e-324, -0.0, 1e11 + 0.5, 0.5e-6};
    size_t ns = sizeof special / sizeof special[0];
    for (int f = 0; f < N; f++) {
        double r[3];
        for (int k = 0; k < 3; k++) {
            size_t i = (size_t)f * 3 + (size_t)k;
            double x = (random_unit() - 0.5) * pow(10.0, (double)(int)(next_random() % 18) - 6);
            if (f % 5 == 1) x = (double)(int64_t)(x * 1e7) / 1e7 + 5e-7; /* near a rounding tie */
            r[k] = i < ns ? special[i] : x;
        }
        v[f] = vec3_make(r[0], r[1], r[2]);
    }
    skeleton s;
    motion m;
    position_motion(&s, &m, v, N);
    size_t len1, len2;
    char *a = write_to_memory(&s, &m, &len1), *b = write_to_memory(&s, &m, &len2);
    assert_int_equal(len1, len2);
    assert_memory_equal(a, b, len1);
    const char *p = strchr(strstr(a, "Frame Time:"), '\n') + 1;
    for (int f = 0; f < N; f++)
        for (int k = 0; k < 3; k++) {
            double x = vec3_get(v[f], k);
            char expect[64];
            snprintf(expect, sizeof expect, "%.6f", x);
            size_t e = strlen(expect);
            while (expect[e - 1] == '0') e--;
            if (expect[e - 1] == '.') e--;
            expect[e] = 0;
            if (strcmp(expect, "-0") == 0) strcpy(expect, "0");
            size_t tl = strcspn(p, " \n");
            if (tl != strlen(expect) || memcmp(p, expect, tl) != 0)
                fail_msg("%.17g written as '%.*s', printf gives '%s'", x, (int)tl, p, expect);
            p += tl + 1;
        }
    free(a);
    free(b);
    free(v);
    skel_free(&s);
    motion_free(&m);
}

/* Written Euler curves stay continuous: a turn past 180 degrees keeps
 * counting, and a middle-axis rotation past 90 degrees takes the other
 * branch instead of flipping the outer angles by 180. */
static void test_writer_continuity(void **state)
{
    (void)state;
    enum { N = 73 };
    skeleton s;
    motion m;
    assert_int_equal(skel_init(&s, 2), 0);
    strcpy(s.joints[0].name, "Root");
    s.joints[0].parent = -1;
    s.joints[0].nchannels = 3; /* Zrotation Xrotation Yrotation */
    s.joints[0].channels[0] = CHAN_ZROT;
    s.joints[0].channels[1] = CHAN_XROT;
    s.joints[0].channels[2] = CHAN_YROT;
    strcpy(s.joints[1].name, "Free");
    s.joints[1].parent = 0;
    s.joints[1].offset = vec3_make(0, 1, 0); /* no channels: written with ZXY rotations */
    assert_int_equal(motion_init(&m, N, 2, 30), 0);
    motion_apply_rest_offsets(&m, &s);
    for (int f = 0; f < N; f++) {
        motion_rot(&m, f)[0] = quat_from_axis_angle(vec3_make(0, 1, 0), 10.0 * f * GEOM_DEG); /* to 720 */
        motion_rot(&m, f)[1] = quat_from_axis_angle(vec3_make(1, 0, 0), 2.5 * f * GEOM_DEG);  /* to 180 */
    }
    size_t len;
    char *text = write_to_memory(&s, &m, &len);
    assert_non_null(strstr(text, "\tJOINT Free\n\t{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"));
    size_t n;
    double *v = frame_values(text, &n);
    assert_int_equal(n, (size_t)N * 6);
    for (int f = 0; f < N; f++) {
        const double *r = v + 6 * f;
        double expect[6] = {0, 0, 10.0 * f, 0, 2.5 * f, 0};
        for (int k = 0; k < 6; k++)
            if (fabs(r[k] - expect[k]) > 1e-6) fail_msg("frame %d value %d: %.9g, expected %.9g", f, k, r[k], expect[k]);
    }
    /* and it reads back as the same rotations */
    skeleton s2;
    motion m2;
    parse_ok(text, &s2, &m2);
    for (int f = 0; f < N; f++)
        for (int j = 0; j < 2; j++) assert_true(quat_angle_between(motion_rot(&m, f)[j], motion_rot(&m2, f)[j]) < 1e-9);
    free(v);
    free(text);
    skel_free(&s);
    skel_free(&s2);
    motion_free(&m);
    motion_free(&m2);
}

/* The first frame is written as quat_to_euler gives it (middle angle within
 * +-90), as exporters write it: Bandai-Namco's UpperLeg_R at frame 0 comes out
 * as in the file although the other triple is nearer to zero. */
static void test_writer_first_frame_canonical(void **state)
{
    (void)state;
    const char *text = "HIERARCHY\nROOT UpperLeg_R\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
                       "MOTION\nFrames: 1\nFrame Time: 0.0333333\n-177.5 15.7609 172.826\n";
    skeleton s;
    motion m;
    parse_ok(text, &s, &m);
    char *out = write_to_memory(&s, &m, NULL);
    /* the reader takes 0.0333333 for 30 fps, so the exact frame time comes back */
    char *expect = strdup(text);
    char *ft = strstr(expect, "0.0333333\n");
    assert_non_null(ft);
    size_t n = strlen(expect) + 8;
    char *want = malloc(n);
    snprintf(want, n, "%.*s0.0333333333%s", (int)(ft - expect), expect, ft + strlen("0.0333333"));
    assert_string_equal(out, want);
    assert_true(m.fps == 30.0);
    free(want);
    free(expect);
    free(out);
    skel_free(&s);
    motion_free(&m);
}

/* A skeleton listed breadth first is written depth first, each joint's values
 * in its place in the hierarchy text; poses survive by joint name. */
static void test_writer_depth_first_order(void **state)
{
    (void)state;
    static const char *names[4] = {"Root", "A", "B", "A2"};
    static const int parents[4] = {-1, 0, 0, 1};
    static const unsigned char zxy[3] = {CHAN_ZROT, CHAN_XROT, CHAN_YROT};
    skeleton s;
    motion m;
    assert_int_equal(skel_init(&s, 4), 0);
    for (int j = 0; j < 4; j++) {
        strcpy(s.joints[j].name, names[j]);
        s.joints[j].parent = parents[j];
        if (j < 3) {
            s.joints[j].nchannels = 3;
            memcpy(s.joints[j].channels, zxy, 3);
        }
    }
    s.joints[1].offset = vec3_make(1, 0, 0);
    s.joints[2].offset = vec3_make(-1, 0, 0);
    s.joints[3].offset = vec3_make(0, 1, 0);
    s.joints[3].has_end_site = 1;
    s.joints[3].end_site = vec3_make(0, 2, 0);
    assert_int_equal(motion_init(&m, 3, 4, 30), 0);
    motion_apply_rest_offsets(&m, &s);
    for (int f = 0; f < 3; f++)
        for (int j = 0; j < 4; j++)
            motion_rot(&m, f)[j] = quat_from_euler(vec3_make(0.3 * f + 0.1 * j, -0.2 * j, 0.7 - 0.4 * f), EULER_ZXY);
    char *text = write_to_memory(&s, &m, NULL);
    skeleton s2;
    motion m2;
    parse_ok(text, &s2, &m2);
    static const char *written[4] = {"Root", "A", "A2", "B"};
    for (int j = 0; j < 4; j++) assert_string_equal(s2.joints[j].name, written[j]);
    assert_int_equal(s2.joints[2].nchannels, 3);
    vec3 p1[4], p2[4];
    quat g1[4], g2[4];
    for (int f = 0; f < 3; f++) {
        fk_frame(&s, &m, f, p1, g1);
        fk_frame(&s2, &m2, f, p2, g2);
        for (int j = 0; j < 4; j++) {
            int k = skel_find(&s2, names[j]);
            assert_vec3_near(p2[k], p1[j], 1e-6);
            assert_true(quat_angle_between(g1[j], g2[k]) < 1e-7);
        }
        assert_vec3_near(fk_end_site(&s2, 2, p2, g2), fk_end_site(&s, 3, p1, g1), 1e-6);
    }
    free(text);
    skel_free(&s);
    skel_free(&s2);
    motion_free(&m);
    motion_free(&m2);
}

static int file_exists(const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (fp) fclose(fp);
    return fp != NULL;
}

/* Invalid motions are refused with a message and leave no file behind;
 * valid ones are written atomically and read back by bvh_read_file. */
static void test_write_file_atomic(void **state)
{
    (void)state;
    vec3 v[2] = {{1, 2, 3}, {4, 5, 6}};
    skeleton s;
    motion m;
    position_motion(&s, &m, v, 2);
    diag_sink d;
    diag_sink_init(&d);
    char msg[1024], expect[1024];
    const char *path = test_tmp_path("w.bvh");

    m.njoints = 2;
    assert_int_equal(bvh_write_file(path, &s, &m, &d), -1);
    snprintf(expect, sizeof expect, "%s: error: the motion has 2 joints but the skeleton 1", path);
    assert_string_equal(diag_first_error(&d, msg, sizeof msg), expect);
    assert_false(file_exists(path));
    m.njoints = 1;

    assert_int_equal(bvh_write_file(path, &s, &m, &d), 0);
    skeleton s2;
    motion m2;
    assert_int_equal(bvh_read_file(path, &s2, &m2, &d), 0);
    assert_int_equal(m2.nframes, 2);
    assert_vec3_near(motion_trans(&m2, 1)[0], v[1], 0);
    assert_true(fabs(m2.fps - 30) < 1e-6);
    skel_free(&s2);
    motion_free(&m2);

    diag_sink_free(&d);
    diag_sink_init(&d);
    motion_trans(&m, 1)[0].y = NAN;
    assert_int_equal(bvh_write_file(path, &s, &m, &d), -1);
    snprintf(expect, sizeof expect, "%s: error: the motion has non-finite values", path);
    assert_string_equal(diag_first_error(&d, msg, sizeof msg), expect);
    assert_int_equal(bvh_read_file(path, &s2, &m2, &d), 0); /* the earlier file is untouched */
    assert_vec3_near(motion_trans(&m2, 1)[0], v[1], 0);
    skel_free(&s2);
    motion_free(&m2);

    assert_int_equal(bvh_read_file(test_tmp_path("missing.bvh"), &s2, &m2, &d), -1);
    assert_non_null(strstr(d.items[d.count - 1].message, "cannot open"));
    diag_sink_free(&d);
    skel_free(&s);
    motion_free(&m);
}

/* ------------------------------------------------- round trip of real data */

/* Angle difference folded into [-180, 180]. */
static double angle_diff(double a, double b) { return remainder(a - b, 360.0); }

typedef struct {
    int files;
    long frames;
    long other_branch; /* joint-frames written on the other Euler branch than the source */
    double max_chan, max_fk;
} trip_stats;

static void round_trip_file(const char *path, trip_stats *st)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[1024];
    char *text;
    size_t len;
    if (file_read_all(path, BVH_MAX_FILE_BYTES, &text, &len, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    skeleton s1, s2;
    motion m1, m2;
    if (bvh_parse(path, text, len, &s1, &m1, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    size_t len2;
    char *text2 = write_to_memory(&s1, &m1, &len2);
    if (bvh_parse("rewritten", text2, len2, &s2, &m2, &d)) fail_msg("%s: %s", path, diag_first_error(&d, msg, sizeof msg));

    assert_int_equal(s1.njoints, s2.njoints);
    assert_int_equal(m1.nframes, m2.nframes);
    assert_true(fabs(m1.fps - m2.fps) <= 1e-6 * m1.fps);
    for (int j = 0; j < s1.njoints; j++) {
        const skel_joint *a = &s1.joints[j], *b = &s2.joints[j];
        assert_string_equal(a->name, b->name);
        assert_int_equal(a->parent, b->parent);
        assert_int_equal(a->nchannels, b->nchannels);
        assert_memory_equal(a->channels, b->channels, (size_t)a->nchannels);
        assert_int_equal(a->has_end_site, b->has_end_site);
        assert_vec3_near(a->offset, b->offset, 1e-6);
        assert_vec3_near(a->end_site, b->end_site, 1e-6);
    }

    /* channels, read independently with strtod from both texts */
    size_t n1, n2;
    double *v1 = frame_values(text, &n1), *v2 = frame_values(text2, &n2);
    int nchan = skel_channel_count(&s1);
    assert_int_equal(n1, (size_t)m1.nframes * (size_t)nchan);
    assert_int_equal(n2, n1);
    for (int f = 0; f < m1.nframes; f++) {
        const vec3 *t1 = motion_trans(&m1, f);
        const quat *r1 = motion_rot(&m1, f);
        const double *row1 = v1 + (size_t)f * nchan, *row2 = v2 + (size_t)f * nchan;
        int k = 0;
        for (int j = 0; j < s1.njoints; j++) {
            const skel_joint *jt = &s1.joints[j];
            vec3 angles = vec3_zero();
            int rot[3], nrot = 0; /* row indices of the rotation channels, in order of application */
            for (int c = 0; c < jt->nchannels; c++, k++) {
                int ch = jt->channels[c];
                if (ch >= CHAN_XROT) {
                    rot[nrot++] = k;
                    angles = vec3_set(angles, ch - CHAN_XROT, row1[k] * GEOM_DEG);
                    continue;
                }
                double diff = fabs(row1[k] - row2[k]);
                if (diff > 1e-6)
                    fail_msg("%s frame %d joint %s channel %d: %.9g became %.9g", path, f, jt->name, c, row1[k], row2[k]);
                if (diff > st->max_chan) st->max_chan = diff;
                /* the fast reader agrees with strtod exactly */
                assert_true(vec3_get(t1[j], ch) == row1[k]);
            }
            if (quat_angle_between(quat_from_euler(angles, skel_rotation_order(jt)), r1[j]) > 1e-12)
                fail_msg("%s frame %d joint %s: rotation differs from the channels", path, f, jt->name);
            /* Angles agree modulo 360, or (where the source jumps branches
             * and the writer stays continuous) the writer has the other
             * triple (a+180, 180-b, c+180) of the same rotation. */
            double same = 0, other = 0;
            static const double flip_sign[3] = {1, -1, 1};
            for (int i = 0; i < nrot; i++) {
                double a = row1[rot[i]], b = row2[rot[i]];
                same = fmax(same, fabs(angle_diff(a, b)));
                other = fmax(other, fabs(angle_diff(180.0 + flip_sign[i] * a, b)));
            }
            if (nrot == 3 && other < same) {
                same = other;
                st->other_branch++;
            }
            if (same > 1e-6)
                fail_msg("%s frame %d joint %s: angles (%.9g %.9g %.9g) became (%.9g %.9g %.9g)", path, f, jt->name,
                         row1[rot[0]], row1[rot[1 % nrot]], row1[rot[2 % nrot]], row2[rot[0]], row2[rot[1 % nrot]],
                         row2[rot[2 % nrot]]);
            if (same > st->max_chan) st->max_chan = same;
        }
    }

    vec3 p1[SKEL_MAX_JOINTS], p2[SKEL_MAX_JOINTS];
    for (int f = 0; f < m1.nframes; f++) {
        fk_frame(&s1, &m1, f, p1, NULL);
        fk_frame(&s2, &m2, f, p2, NULL);
        for (int j = 0; j < s1.njoints; j++) {
            double e = vec3_dist(p1[j], p2[j]);
            if (!(e <= 1e-4)) fail_msg("%s frame %d joint %s: FK moved by %g", path, f, s1.joints[j].name, e);
            if (e > st->max_fk) st->max_fk = e;
        }
    }
    st->files++;
    st->frames += m1.nframes;
    free(v1);
    free(v2);
    free(text);
    free(text2);
    skel_free(&s1);
    skel_free(&s2);
    motion_free(&m1);
    motion_free(&m2);
    diag_sink_free(&d);
}

static int by_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Every .bvh below dir (sorted, recursively). */
static void round_trip_dir(const char *dir, trip_stats *st)
{
    DIR *dp = opendir(dir);
    if (!dp) fail_msg("cannot open %s", dir);
    char **names = NULL;
    size_t n = 0;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) {
        if (e->d_name[0] == '.') continue;
        names = realloc(names, (n + 1) * sizeof *names);
        assert_non_null(names);
        names[n] = malloc(strlen(dir) + strlen(e->d_name) + 2);
        assert_non_null(names[n]);
        sprintf(names[n++], "%s/%s", dir, e->d_name);
    }
    closedir(dp);
    qsort(names, n, sizeof *names, by_name);
    for (size_t i = 0; i < n; i++) {
        size_t l = strlen(names[i]);
        DIR *sub = opendir(names[i]);
        if (sub) {
            closedir(sub);
            round_trip_dir(names[i], st);
        } else if (l > 4 && strcmp(names[i] + l - 4, ".bvh") == 0) {
            round_trip_file(names[i], st);
        }
        free(names[i]);
    }
    free(names);
}

static void test_round_trip_all_mocap(void **state)
{
    (void)state;
    trip_stats st = {0, 0, 0, 0, 0};
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    round_trip_dir(test_mocap_dir(), &st);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("round trip: %d files, %ld frames, max channel error %.2g, max FK error %.2g, %ld joint-frames on the "
           "other Euler branch (%.1f s)\n", st.files, st.frames, st.max_chan, st.max_fk, st.other_branch, (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    assert_int_equal(st.files, 683 + 4); /* Bandai-Namco and CMU subject 69 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_channel_order_matters),
        cmocka_unit_test(test_rotation_matches_quat_from_euler),
        cmocka_unit_test(test_translation_sources),
        cmocka_unit_test(test_syntax_variants),
        cmocka_unit_test(test_numbers_match_strtod),
        cmocka_unit_test(test_malformed_corpus),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_writer_number_format),
        cmocka_unit_test(test_writer_continuity),
        cmocka_unit_test(test_writer_first_frame_canonical),
        cmocka_unit_test(test_writer_depth_first_order),
        cmocka_unit_test(test_write_file_atomic),
        cmocka_unit_test(test_round_trip_all_mocap),
    };
    return cmocka_run_group_tests_name("bvh", tests, NULL, NULL);
}
