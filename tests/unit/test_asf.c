/* ASF/AMC reader: a malformed-input corpus with exact diagnostics, a pose
 * with a hand-computed answer, and every HDM05 clip checked against the
 * heights SOURCE.md documents for it. */
#include "tests/support/testutil.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/asf.h"
#include "runtime/core/bvh.h"
#include "runtime/core/fileio.h"

/* ------------------------------------------------------------ fixtures */

/* Four bones: a leg (hip with a rotated axis, knee) and a spine with a neck. */
static const char tiny_asf[] =
    "# tiny skeleton\n"
    ":version 1.10\n"
    ":name test\n"
    ":units\n"
    "  mass 1.0\n"
    "  length 0.45\n"
    "  angle deg\n"
    ":documentation\n"
    "  free text: ignored\n"
    ":root\n"
    "   order TX TY TZ RX RY RZ\n"
    "   axis XYZ\n"
    "   position 0 0 0\n"
    "   orientation 0 0 0\n"
    ":bonedata\n"
    "  begin\n"
    "     id 1\n"
    "     name hip\n"
    "     direction 0 -1 0\n"
    "     length 2\n"
    "     axis 0 0 20 XYZ\n"
    "    dof rx ry rz\n"
    "    limits (-160.0 20.0)\n"
    "           (-70.0 70.0)\n"
    "           (-60.0 70.0)\n"
    "  end\n"
    "  begin\n"
    "     id 2\n"
    "     name knee\n"
    "     direction 0 -1 0\n"
    "     length 3\n"
    "     axis 0 0 0 XYZ\n"
    "    dof rx\n"
    "    limits (-10.0 170.0)\n"
    "  end\n"
    "  begin\n"
    "     id 3\n"
    "     name spine\n"
    "     direction 0 1 0\n"
    "     length 2\n"
    "     axis 0 0 0 XYZ\n"
    "  end\n"
    "  begin\n"
    "     id 4\n"
    "     name neck\n"
    "     direction 0 1 0\n"
    "     length 1\n"
    "     axis 0 0 0 XYZ\n"
    "    dof rx ry rz\n"
    "  end\n"
    ":hierarchy\n"
    "  begin\n"
    "    root hip spine\n"
    "    hip knee\n"
    "    spine neck\n"
    "  end\n";

/* Comment with a Latin-1 byte, mixed LF/CRLF, tabs, two frames. */
static const char tiny_amc[] =
    "#!OML:ASF X:\\f\xfcr Bonn\\bjorn.ASF\r\n"
    ":FULLY-SPECIFIED\r\n"
    ":DEGREES\r\n"
    "1\n"
    "root 1 2 3 90 0 90\r\n"
    "hip 90 0 0\r\n"
    "knee\t0\r\n"
    "neck 0 0 0\r\n"
    "2\n"
    "root 0 0 0 0 0 0\r\n"
    "knee 10\r\n"
    "hip 0 0 0\r\n"
    "neck 1e1 -2.5E0 +3\r\n";

/* base with `old` (which must occur exactly once) replaced by `new_text`. */
static char *replace_once(const char *base, const char *old, const char *new_text)
{
    const char *at = strstr(base, old);
    if (!at || strstr(at + 1, old)) fail_msg("fixture text '%s' is not unique in the base", old);
    size_t pre = (size_t)(at - base), n_old = strlen(old), n_new = strlen(new_text);
    char *out = malloc(strlen(base) - n_old + n_new + 1);
    assert_non_null(out);
    memcpy(out, base, pre);
    memcpy(out + pre, new_text, n_new);
    strcpy(out + pre + n_new, at + n_old);
    return out;
}

static void read_tiny(const char *asf_text, const char *amc_text, asf_skeleton *a, motion *m)
{
    diag_sink d;
    diag_sink_init(&d);
    char msg[1024];
    test_write_file(test_tmp_path("tiny.asf"), asf_text);
    test_write_file(test_tmp_path("tiny.amc"), amc_text);
    if (asf_read_file(test_tmp_path("tiny.asf"), 0, a, &d) || amc_read_file(test_tmp_path("tiny.amc"), a, 120, m, &d))
        fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    diag_sink_free(&d);
}

static void assert_near(double a, double b, double tol)
{
    if (!(fabs(a - b) <= tol)) fail_msg("%.6f != %.6f (tolerance %g)", a, b, tol);
}

static void assert_vec3_near(vec3 a, vec3 b, double tol)
{
    if (vec3_dist(a, b) > tol) fail_msg("(%g %g %g) != (%g %g %g)", a.x, a.y, a.z, b.x, b.y, b.z);
}

/* ------------------------------------------------------- known answers */

static void test_tiny_skeleton_layout(void **state)
{
    (void)state;
    asf_skeleton a;
    motion m;
    read_tiny(tiny_asf, tiny_amc, &a, &m);
    const skeleton *s = &a.skel;
    double u = 2.54 / 0.45;
    assert_near(a.cm_per_unit, u, 1e-12);
    assert_int_equal(s->njoints, 5);
    const char *names[5] = {"root", "hip", "knee", "spine", "neck"};
    const int parents[5] = {-1, 0, 1, 0, 3};
    const int nchannels[5] = {6, 3, 3, 0, 3};
    for (int j = 0; j < 5; j++) {
        assert_string_equal(s->joints[j].name, names[j]);
        assert_int_equal(s->joints[j].parent, parents[j]);
        assert_int_equal(s->joints[j].nchannels, nchannels[j]);
    }
    assert_int_equal(skel_rotation_order(&s->joints[1]), EULER_ZYX);
    /* offsets: below the root zero, else the parent bone; End Sites on leaves */
    assert_vec3_near(s->joints[1].offset, vec3_zero(), 0);
    assert_vec3_near(s->joints[2].offset, vec3_make(0, -2 * u, 0), 1e-12);
    assert_vec3_near(s->joints[4].offset, vec3_make(0, 2 * u, 0), 1e-12);
    assert_true(s->joints[2].has_end_site && s->joints[4].has_end_site);
    assert_false(s->joints[1].has_end_site || s->joints[3].has_end_site);
    assert_vec3_near(s->joints[2].end_site, vec3_make(0, -3 * u, 0), 1e-12);
    assert_int_equal(a.ndof[0], 6);
    assert_int_equal(a.ndof[3], 0);
    assert_int_equal(m.nframes, 2);
    motion_free(&m);
    asf_free(&a);
}

/* Frame 1: root at (1,2,3) units turned rx=90 then rz=90; hip rx=90 about
 * its axis C = Rz(20°), i.e. about (cos20, sin20, 0) in the rest frame. */
static void test_tiny_pose_known_answer(void **state)
{
    (void)state;
    asf_skeleton a;
    motion m;
    read_tiny(tiny_asf, tiny_amc, &a, &m);
    double u = a.cm_per_unit;
    vec3 g[5];
    quat q[5];
    fk_frame(&a.skel, &m, 0, g, q);
    vec3 root = vec3_make(1 * u, 2 * u, 3 * u);
    assert_vec3_near(g[0], root, 1e-9);
    /* neck = spine end (0,2u,0): x first sends it to +z, z then keeps it there */
    assert_vec3_near(g[4], vec3_add(root, vec3_make(0, 0, 2 * u)), 1e-9);
    /* hip: Rodrigues on (0,-1,0) about a = (c, s, 0) by 90°: a x v + a (a.v),
     * then the root rotation: Rx90 (x, y, z) -> (x, -z, y), Rz90 (x, y, z) -> (-y, x, z) */
    double c = cos(20 * GEOM_DEG), sn = sin(20 * GEOM_DEG);
    vec3 v = vec3_scale(vec3_make(-sn * c, -sn * sn, -c), 2 * u);
    vec3 after_x = vec3_make(v.x, -v.z, v.y);
    vec3 after_z = vec3_make(-after_x.y, after_x.x, after_x.z);
    assert_vec3_near(g[2], vec3_add(root, after_z), 1e-9);
    /* frame 2: scientific notation read, knee bends 10° about x */
    assert_true(quat_angle_between(motion_rot(&m, 1)[2], quat_from_axis_angle(vec3_make(1, 0, 0), 10 * GEOM_DEG)) <
                1e-12);
    vec3 neck = quat_to_euler(motion_rot(&m, 1)[4], EULER_ZYX);
    assert_vec3_near(neck, vec3_make(10 * GEOM_DEG, -2.5 * GEOM_DEG, 3 * GEOM_DEG), 1e-12);
    motion_free(&m);
    asf_free(&a);
}

/* The same pose written in radians (ASF "angle rad", AMC without :DEGREES). */
static void test_radians_give_same_pose(void **state)
{
    (void)state;
    asf_skeleton a, b;
    motion m, n;
    read_tiny(tiny_asf, tiny_amc, &a, &m);
    char *asf_rad = replace_once(tiny_asf, "angle deg", "angle rad");
    char *asf_rad2 = replace_once(asf_rad, "axis 0 0 20 XYZ", "axis 0 0 0.3490658503988659 XYZ");
    char *amc_rad = replace_once(tiny_amc, ":DEGREES\r\n", "");
    char *amc_rad2 = replace_once(amc_rad, "root 1 2 3 90 0 90", "root 1 2 3 1.5707963267948966 0 1.5707963267948966");
    char *amc_rad3 = replace_once(amc_rad2, "hip 90 0 0", "hip 1.5707963267948966 0 0");
    read_tiny(asf_rad2, amc_rad3, &b, &n);
    vec3 ga[5], gb[5];
    fk_frame(&a.skel, &m, 0, ga, NULL);
    fk_frame(&b.skel, &n, 0, gb, NULL);
    for (int j = 0; j < 5; j++) assert_vec3_near(ga[j], gb[j], 1e-9);
    free(asf_rad);
    free(asf_rad2);
    free(amc_rad);
    free(amc_rad2);
    free(amc_rad3);
    motion_free(&m);
    motion_free(&n);
    asf_free(&a);
    asf_free(&b);
}

/* ----------------------------------------------------- malformed input */

typedef struct {
    const char *old, *new_text; /* edit of the fixture */
    const char *expect;         /* diagnostic after "path:" */
} bad_case;

static const bad_case bad_asf[] = {
    {"    hip knee\n", "    hip kne\n", "54:9: error: unknown bone 'kne' in hierarchy"},
    {"    spine neck\n", "    spine neck\n    hip neck\n", "56:9: error: bone 'neck' already has parent 'spine'"},
    {"    root hip spine\n", "    root hip\n    neck spine\n", "56:11: error: cyclic hierarchy: bone 'neck' is its own ancestor"},
    {"    hip knee\n", "", "29:11: error: bone 'knee' has no parent in ':hierarchy'"},
    {"    dof rx\n", "    dof rw\n", "33:9: error: unknown dof 'rw' (expected rx, ry or rz)"},
    {"    dof rx\n", "    dof tx\n", "33:9: error: bone translation dof 'tx' is not supported"},
    {"           (-60.0 70.0)\n", "", "25:3: error: expected '(' to start limit 3 of 3, got 'end'"},
    {"    limits (-10.0 170.0)\n", "    limits (-10.0 170.0) (0 1)\n", "34:26: error: unexpected '(0' after the limits"},
    {"     direction 0 -1 0\n     length 3", "     direction 0 nan 0\n     length 3",
     "30:18: error: 'nan' is not a finite number"},
    {"     length 3\n", "     length\n", "31:12: error: 'length' needs 1 value, got 0"},
    {"     length 3\n", "     length 3 4\n", "31:15: error: unexpected '4' after the values"},
    {"     axis 0 0 20 XYZ\n", "     axis 0 0 20 XYY\n", "21:18: error: bad rotation order 'XYY' (expected a permutation of XYZ)"},
    {"     name spine\n", "     name knee\n", "38:11: error: duplicate bone name 'knee'"},
    {"     name spine\n", "     name root\n", "38:11: error: a bone cannot be named 'root'"},
    {"     id 3\n", "     id 3\n     bodymass 2\n", "38:6: error: unknown bone field 'bodymass'"},
    {":documentation\n", ":skin body.obj\n:documentation\n", "8:1: error: unknown section ':skin'"},
    {"  angle deg\n", "  angle grad\n", "7:9: error: unknown angle unit 'grad' (expected deg or rad)"},
    {"   order TX TY TZ RX RY RZ\n", "   order TX TY TZ RX RY RW\n",
     "11:25: error: unknown root channel 'RW' (expected tx ty tz rx ry rz)"},
    {"   order TX TY TZ RX RY RZ\n", "", "10:1: error: ':root' has no 'order'"},
    {"  end\n  begin\n     id 3\n", "  begin\n     id 3\n", "35:3: error: missing 'end' of the bone begun on line 27"},
    {"  free text: ignored\n", "  free \x01text\n", "9:8: error: unexpected control byte 0x01"},
    {":hierarchy\n  begin\n", ":hierarchy\n", "52:5: error: expected 'begin' after ':hierarchy', got 'root'"},
    {"    spine neck\n  end\n", "    spine neck\n", "55:15: error: end of file inside ':hierarchy' (missing 'end')"},
    {"    root hip spine\n", "    root hip spine\n    knee\n", "54:5: error: no children listed for 'knee'"},
    {"    hip knee\n", "    hip knee\n    neck root\n", "55:10: error: 'root' cannot be a child"},
};

/* Cuts the fixture right after `upto` (a truncated file). */
static char *truncated_after(const char *base, const char *upto)
{
    const char *at = strstr(base, upto);
    assert_non_null(at);
    size_t n = (size_t)(at - base) + strlen(upto);
    char *out = malloc(n + 1);
    assert_non_null(out);
    memcpy(out, base, n);
    out[n] = 0;
    return out;
}

/* Reports a mismatch and counts it, so one run lists every wrong case. */
static int mismatches;

static void expect_one_error(const char *path, int rc, const diag_sink *d, const char *expect)
{
    char got[1024], want[1200];
    snprintf(want, sizeof want, "%s:%s", path, expect);
    diag_first_error(d, got, sizeof got);
    if (rc != -1 || d->errors != 1 || d->count != 1 || strcmp(got, want) != 0) {
        print_error("rc %d, %zu errors\n  got:  %s\n  want: %s\n", rc, d->errors, got, want);
        mismatches++;
    }
}

/* A reader's check of one malformed text against its expected message. */
typedef void bad_text_check(const char *text, const char *expect);

/* Each case's edit of base fails the check with its message. */
static void check_bad_cases(const char *base, const bad_case *cases, size_t ncases, bad_text_check *check)
{
    for (size_t i = 0; i < ncases; i++) {
        char *text = replace_once(base, cases[i].old, cases[i].new_text);
        check(text, cases[i].expect);
        free(text);
    }
}

/* base cut right after upto fails the check with expect. */
static void check_truncated(const char *base, const char *upto, bad_text_check *check, const char *expect)
{
    char *cut = truncated_after(base, upto);
    check(cut, expect);
    free(cut);
}

static void check_bad_asf_text(const char *text, const char *expect)
{
    const char *path = test_tmp_path("bad.asf");
    test_write_file(path, text);
    diag_sink d;
    diag_sink_init(&d);
    asf_skeleton a;
    int rc = asf_read_file(path, 0, &a, &d);
    expect_one_error(path, rc, &d, expect);
    assert_null(a.skel.joints);
    assert_null(a.axis);
    diag_sink_free(&d);
}

static void test_malformed_asf(void **state)
{
    (void)state;
    check_bad_cases(tiny_asf, bad_asf, sizeof bad_asf / sizeof *bad_asf, check_bad_asf_text);
    check_truncated(tiny_asf, "     name knee\n     direction 0 -1 0\n     len", check_bad_asf_text,
                    "31:6: error: unknown bone field 'len'");
    check_truncated(tiny_asf, "     name knee\n", check_bad_asf_text,
                    "29:15: error: end of file inside the bone begun on line 27");
    check_truncated(tiny_asf, "    dof rx ry rz\n  end\n", check_bad_asf_text,
                    "50:6: error: end of file: no ':hierarchy' section");
    check_bad_asf_text("", "1:1: error: end of file: no ':root' section");
    check_bad_asf_text("1\nroot 0 0 0 0 0 0\n", "1:1: error: expected a section keyword such as ':bonedata', got '1'");
    assert_int_equal(mismatches, 0);
}

/* A chain deeper than SKEL_MAX_DEPTH, and more bones than SKEL_MAX_JOINTS. */
static char *chain_asf(int nbones)
{
    size_t cap = 256 + (size_t)nbones * 160;
    char *t = malloc(cap);
    assert_non_null(t);
    size_t n = (size_t)snprintf(t, cap, ":root\n order TX TY TZ RX RY RZ\n:bonedata\n");
    for (int i = 0; i < nbones; i++)
        n += (size_t)snprintf(t + n, cap - n, " begin\n  name b%d\n  direction 0 1 0\n  length 1\n  axis 0 0 0 XYZ\n end\n", i);
    n += (size_t)snprintf(t + n, cap - n, ":hierarchy\n begin\n  root b0\n");
    for (int i = 0; i + 1 < nbones; i++) n += (size_t)snprintf(t + n, cap - n, "  b%d b%d\n", i, i + 1);
    snprintf(t + n, cap - n, " end\n");
    return t;
}

static void test_asf_limits(void **state)
{
    (void)state;
    char *t = chain_asf(SKEL_MAX_DEPTH - 1); /* root + 63 bones: exactly the limit */
    diag_sink d;
    diag_sink_init(&d);
    asf_skeleton a;
    assert_int_equal(asf_parse("chain", t, strlen(t), 0, &a, &d), 0);
    assert_int_equal(a.skel.njoints, SKEL_MAX_DEPTH);
    asf_free(&a);
    diag_sink_free(&d);
    free(t);
    t = chain_asf(SKEL_MAX_DEPTH);
    char expect[128];
    snprintf(expect, sizeof expect, "%d:7: error: hierarchy is deeper than %d levels at bone 'b%d'",
             3 + 6 * SKEL_MAX_DEPTH + 3 + SKEL_MAX_DEPTH - 1, SKEL_MAX_DEPTH, SKEL_MAX_DEPTH - 1);
    check_bad_asf_text(t, expect);
    free(t);
    t = chain_asf(SKEL_MAX_JOINTS);
    snprintf(expect, sizeof expect, "%d:2: error: too many bones (the limit is %d)", 4 + 6 * (SKEL_MAX_JOINTS - 1),
             SKEL_MAX_JOINTS - 1);
    check_bad_asf_text(t, expect);
    free(t);
    assert_int_equal(mismatches, 0);
}

static const bad_case bad_amc[] = {
    {"knee\t0\r\n", "knee\t0 1\r\n", "7:8: error: too many values for bone 'knee' (it has 1)"},
    {"hip 90 0 0\r\n", "hip 90 0\r\n", "6:9: error: bone 'hip' needs 3 values, got 2"},
    {"knee 10\r\n", "knee\r\n", "11:5: error: bone 'knee' needs 1 value, got 0"},
    {"knee\t0\r\n", "elbow 0\r\n", "7:1: error: unknown bone 'elbow'"},
    {"knee\t0\r\n", "", "8:1: error: frame 1: bone 'knee' is missing"},
    {"neck 1e1 -2.5E0 +3\r\n", "", "12:10: error: end of file: frame 2: bone 'neck' is missing"},
    {"2\n", "3\n", "9:1: error: frame number 3 follows frame 1 (expected 2)"},
    {"knee 10\r\n", "knee nan\r\n", "11:6: error: 'nan' is not a finite number"},
    {"knee 10\r\n", "knee 1e999\r\n", "11:6: error: number '1e999' is out of range"},
    {"knee 10\r\n", "knee 4x5\r\n", "11:6: error: expected a number, got '4x5'"},
    {"knee 10\r\n", "knee -inf\r\n", "11:6: error: '-inf' is not a finite number"},
    {"hip 0 0 0\r\n", "hip 0 0 0\r\nknee 3\r\n", "13:1: error: bone 'knee' appears twice in frame 2"},
    {":DEGREES\r\n1\n", ":DEGREES\r\nroot 0 0 0 0 0 0\r\n1\n", "4:1: error: 'root' before the first frame number"},
    {":DEGREES\r\n", ":SPEED 120\r\n", "3:1: error: unknown AMC keyword ':SPEED'"},
    {"2\n", ":DEGREES\n2\n", "9:1: error: ':DEGREES' after the first frame"},
    {"knee\t0\r\n", "knee\t0\r\nspine 1\r\n", "8:7: error: too many values for bone 'spine' (it has 0)"},
    {"2\n", "1234567890\n", "9:1: error: number '1234567890' is too large"},
    {"hip 0 0 0\r\n", "hip 0 0 \x1b\r\n", "12:9: error: unexpected control byte 0x1b"},
};

static void check_bad_amc_text(const char *text, const char *expect)
{
    diag_sink d;
    diag_sink_init(&d);
    asf_skeleton a;
    test_write_file(test_tmp_path("good.asf"), tiny_asf);
    assert_int_equal(asf_read_file(test_tmp_path("good.asf"), 0, &a, &d), 0);
    const char *path = test_tmp_path("bad.amc");
    test_write_file(path, text);
    motion m;
    int rc = amc_read_file(path, &a, 120, &m, &d);
    expect_one_error(path, rc, &d, expect);
    assert_int_equal(m.nframes, 0);
    assert_null(m.trans);
    assert_null(m.rot);
    asf_free(&a);
    diag_sink_free(&d);
}

static void test_malformed_amc(void **state)
{
    (void)state;
    check_bad_cases(tiny_amc, bad_amc, sizeof bad_amc / sizeof *bad_amc, check_bad_amc_text);
    check_truncated(tiny_amc, "neck 1e1 -2.5E0 +", check_bad_amc_text, "13:17: error: expected a number, got '+'");
    check_truncated(tiny_amc, ":DEGREES\r\n", check_bad_amc_text, "3:9: error: end of file: no frames");
    assert_int_equal(mismatches, 0);
}

/* ----------------------------------------------- HDM05 against SOURCE.md */

typedef struct {
    char file[128]; /* e.g. grabHighR/HDM_bd_grabHighR_001_120.amc */
    char actor[8];
    int frames;
    double rhand_max, rhand_min, head_max, pelvis_min, foot_displacement; /* metres */
} table_row;

/* The per-file table of hdm05/SOURCE.md: "| file | class | actor | take | frames | dur | R-hand max | R-hand min |
 * head max | pelvis min | max foot displacement | root travel |". */
static int read_source_table(table_row *rows, int max_rows)
{
    char *text;
    size_t len;
    diag_sink d;
    diag_sink_init(&d);
    if (file_read_all(test_mocap_path("hdm05/SOURCE.md"), 1 << 20, &text, &len, &d)) fail_msg("cannot read SOURCE.md");
    diag_sink_free(&d);
    int n = 0;
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        if (strncmp(line, "| grabHighR/", 12) != 0 && strncmp(line, "| depositFloorR/", 16) != 0) continue;
        assert_true(n < max_rows);
        table_row *r = &rows[n];
        char cls[32];
        int take;
        double dur, travel;
        int got = sscanf(line, "| %127s | %31s | %7s | %d | %d | %lf | %lf | %lf | %lf | %lf | %lf | %lf |", r->file, cls,
                         r->actor, &take, &r->frames, &dur, &r->rhand_max, &r->rhand_min, &r->head_max, &r->pelvis_min,
                         &r->foot_displacement, &travel);
        if (got != 12) fail_msg("unexpected SOURCE.md row: %s", line);
        n++;
    }
    free(text);
    return n;
}

/* Acclaim places a bone's "joint" at its end: the first child's position, or the End Site. */
static vec3 bone_end(const skeleton *s, int j, const vec3 *g, const quat *q)
{
    if (s->joints[j].has_end_site) return fk_end_site(s, j, g, q);
    for (int c = j + 1; c < s->njoints; c++)
        if (s->joints[c].parent == j) return g[c];
    return g[j];
}

typedef struct {
    double rhand_max, rhand_min, head_max, pelvis_min; /* above the clip's lowest foot point, metres */
    double foot_low;       /* the lowest foot point itself (metres above y = 0) */
    double foot_low_range; /* max - min over frames of each frame's lowest foot point, metres */
} clip_heights;

/* Foot points: ankles and toe bases (the lfoot/ltoes/rfoot/rtoes joints), plus
 * toe tips when asked (what the bonn-course SOURCE.md measured against). */
static clip_heights measure(const asf_skeleton *a, const motion *m, int with_toe_tips)
{
    const skeleton *s = &a->skel;
    int feet[4] = {skel_find(s, "lfoot"), skel_find(s, "ltoes"), skel_find(s, "rfoot"), skel_find(s, "rtoes")};
    int rhand = skel_find(s, "rhand"), head = skel_find(s, "head");
    for (int k = 0; k < 4; k++) assert_true(feet[k] >= 0);
    assert_true(rhand >= 0 && head >= 0);
    vec3 g[SKEL_MAX_JOINTS];
    quat q[SKEL_MAX_JOINTS];
    double hand_hi = -1e30, hand_lo = 1e30, head_hi = -1e30, pelvis_lo = 1e30, low = 1e30, low_hi = -1e30;
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(s, m, f, g, q);
        double fl = 1e30;
        for (int k = 0; k < 4; k++) {
            fl = fmin(fl, g[feet[k]].y);
            if (with_toe_tips && s->joints[feet[k]].has_end_site) fl = fmin(fl, fk_end_site(s, feet[k], g, q).y);
        }
        low = fmin(low, fl);
        low_hi = fmax(low_hi, fl);
        double hy = bone_end(s, rhand, g, q).y;
        hand_hi = fmax(hand_hi, hy);
        hand_lo = fmin(hand_lo, hy);
        head_hi = fmax(head_hi, bone_end(s, head, g, q).y);
        pelvis_lo = fmin(pelvis_lo, g[0].y);
    }
    clip_heights h = {(hand_hi - low) / 100, (hand_lo - low) / 100, (head_hi - low) / 100, (pelvis_lo - low) / 100,
                      low / 100, (low_hi - low) / 100};
    return h;
}

static void read_hdm05(const char *actor, const char *file, asf_skeleton *a, motion *m)
{
    char rel[256], msg[1024];
    diag_sink d;
    diag_sink_init(&d);
    snprintf(rel, sizeof rel, "hdm05/asf/HDM_%s.asf", actor);
    if (asf_read_file(test_mocap_path(rel), 0, a, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    snprintf(rel, sizeof rel, "hdm05/%s", file);
    if (amc_read_file(test_mocap_path(rel), a, 120, m, &d)) fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    assert_int_equal(d.count, 0);
    diag_sink_free(&d);
}

static int cmp_name(const void *a, const void *b) { return strcmp((const char *)a, (const char *)b); }

/* The AMC files on disk, as "class/name", sorted. */
static int list_amc(char names[][300], int max)
{
    const char *classes[2] = {"depositFloorR", "grabHighR"};
    int n = 0;
    for (int c = 0; c < 2; c++) {
        char rel[64];
        snprintf(rel, sizeof rel, "hdm05/%s", classes[c]);
        DIR *dir = opendir(test_mocap_path(rel));
        if (!dir) fail_msg("cannot list %s", test_mocap_path(rel));
        for (struct dirent *e; (e = readdir(dir));) {
            size_t len = strlen(e->d_name);
            if (len < 5 || strcmp(e->d_name + len - 4, ".amc") != 0) continue;
            assert_true(n < max);
            snprintf(names[n++], sizeof *names, "%s/%s", classes[c], e->d_name);
        }
        closedir(dir);
    }
    qsort(names, (size_t)n, sizeof *names, cmp_name);
    return n;
}

/* Every clip: frame count and the four heights of SOURCE.md within 2 cm;
 * the floor of the capture at y = 0 within 5 cm; and for clips that do not
 * step (feet move <= 2 cm) the lowest foot point stays put over time. */
static void test_hdm05_clips_match_source_table(void **state)
{
    (void)state;
    static table_row rows[128];
    static char files[128][300];
    int nrows = read_source_table(rows, 128);
    int nfiles = list_amc(files, 128);
    assert_int_equal(nfiles, 61);
    assert_int_equal(nrows, nfiles);
    double worst = 0;
    int standing = 0;
    for (int i = 0; i < nfiles; i++) {
        const table_row *r = NULL;
        for (int k = 0; k < nrows && !r; k++)
            if (strcmp(rows[k].file, files[i]) == 0) r = &rows[k];
        if (!r) fail_msg("%s is not in SOURCE.md's table", files[i]);
        asf_skeleton a;
        motion m;
        read_hdm05(r->actor, r->file, &a, &m);
        assert_int_equal(m.nframes, r->frames);
        clip_heights h = measure(&a, &m, 0);
        double err[4] = {h.rhand_max - r->rhand_max, h.rhand_min - r->rhand_min, h.head_max - r->head_max,
                         h.pelvis_min - r->pelvis_min};
        for (int k = 0; k < 4; k++) {
            if (fabs(err[k]) > 0.02)
                fail_msg("%s: measure %d is %.3f m, SOURCE.md says %.2f", r->file, k, err[k] + (&r->rhand_max)[k],
                         (&r->rhand_max)[k]);
            worst = fmax(worst, fabs(err[k]));
        }
        if (fabs(h.foot_low) > 0.05) fail_msg("%s: lowest foot point %.3f m from the floor", r->file, h.foot_low);
        if (r->foot_displacement <= 0.02) {
            standing++;
            if (h.foot_low_range > 0.02) fail_msg("%s: lowest foot point moves %.3f m while standing", r->file, h.foot_low_range);
        }
        motion_free(&m);
        asf_free(&a);
    }
    assert_true(standing >= 8);
    print_message("61 clips, worst height difference to SOURCE.md %.4f m\n", worst);
}

/* Bonn-course walk: lengths pre-scaled by 0.45, so 1 unit = 2.54/0.45/0.45 cm;
 * with that scale its skeleton is the released HDM_bk.asf and its heights are
 * those SOURCE.md gives (head top 1.81 m, pelvis from 1.08 m). */
static void test_bonn_walk_prescaled(void **state)
{
    (void)state;
    char msg[1024];
    diag_sink d;
    diag_sink_init(&d);
    asf_skeleton walk_skel, bk;
    motion m;
    double scale = 2.54 / 0.45 / 0.45;
    if (asf_read_file(test_mocap_path("hdm05/bonn-course-walkRightCircle/HDM_bk.asf"), scale, &walk_skel, &d) ||
        asf_read_file(test_mocap_path("hdm05/asf/HDM_bk.asf"), 0, &bk, &d) ||
        amc_read_file(test_mocap_path("hdm05/bonn-course-walkRightCircle/HDM_bk_walk.amc"), &walk_skel, 120, &m, &d))
        fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
    assert_int_equal(m.nframes, 542);
    assert_int_equal(walk_skel.skel.njoints, bk.skel.njoints);
    for (int j = 0; j < bk.skel.njoints; j++) {
        assert_string_equal(walk_skel.skel.joints[j].name, bk.skel.joints[j].name);
        assert_vec3_near(walk_skel.skel.joints[j].offset, bk.skel.joints[j].offset, 1e-3);
        assert_true(quat_angle_between(walk_skel.axis[j], bk.axis[j]) < 1e-9);
    }
    clip_heights h = measure(&walk_skel, &m, 1);
    assert_near(h.head_max, 1.81, 0.02);
    assert_near(h.pelvis_min, 1.08, 0.02);
    assert_true(fabs(h.foot_low) < 0.05);
    /* it walks: the root travels about 2.9 m (SOURCE.md: displacement 2.90 m) */
    vec3 first = motion_trans(&m, 0)[0], last = motion_trans(&m, m.nframes - 1)[0];
    first.y = last.y = 0;
    assert_near(vec3_dist(first, last) / 100, 2.90, 0.05);
    motion_free(&m);
    asf_free(&walk_skel);
    asf_free(&bk);
    diag_sink_free(&d);
}

/* AMC -> BVH (cm) -> BVH reader: the same skeleton and, for every frame,
 * every joint and End Site where forward kinematics of the AMC puts it. */
static void test_hdm05_to_bvh_round_trip(void **state)
{
    (void)state;
    const char *clips[2][2] = {{"bk", "grabHighR/HDM_bk_grabHighR_005_120.amc"},
                               {"mm", "depositFloorR/HDM_mm_depositFloorR_024_120.amc"}};
    for (int c = 0; c < 2; c++) {
        asf_skeleton a;
        motion m;
        read_hdm05(clips[c][0], clips[c][1], &a, &m);
        char msg[1024];
        diag_sink d;
        diag_sink_init(&d);
        const char *path = test_tmp_path("hdm05.bvh");
        skeleton s;
        motion back;
        if (bvh_write_file(path, &a.skel, &m, &d) || bvh_read_file(path, &s, &back, &d))
            fail_msg("%s", diag_first_error(&d, msg, sizeof msg));
        assert_int_equal(s.njoints, a.skel.njoints);
        assert_int_equal(back.nframes, m.nframes);
        assert_near(back.fps, 120, 1e-6);
        for (int j = 0; j < s.njoints; j++) {
            assert_string_equal(s.joints[j].name, a.skel.joints[j].name);
            assert_int_equal(s.joints[j].parent, a.skel.joints[j].parent);
            assert_int_equal(s.joints[j].has_end_site, a.skel.joints[j].has_end_site);
        }
        double worst = 0;
        vec3 ga[SKEL_MAX_JOINTS], gb[SKEL_MAX_JOINTS];
        quat qa[SKEL_MAX_JOINTS], qb[SKEL_MAX_JOINTS];
        for (int f = 0; f < m.nframes; f++) {
            fk_frame(&a.skel, &m, f, ga, qa);
            fk_frame(&s, &back, f, gb, qb);
            for (int j = 0; j < s.njoints; j++) {
                worst = fmax(worst, vec3_dist(ga[j], gb[j]));
                worst = fmax(worst, vec3_dist(fk_end_site(&a.skel, j, ga, qa), fk_end_site(&s, j, gb, qb)));
            }
        }
        if (worst > 1e-3) fail_msg("%s: BVH joint positions differ by %g cm", clips[c][1], worst);
        print_message("%s: BVH round trip worst position difference %.2e cm\n", clips[c][1], worst);
        skel_free(&s);
        motion_free(&back);
        motion_free(&m);
        asf_free(&a);
        diag_sink_free(&d);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tiny_skeleton_layout),
        cmocka_unit_test(test_tiny_pose_known_answer),
        cmocka_unit_test(test_radians_give_same_pose),
        cmocka_unit_test(test_malformed_asf),
        cmocka_unit_test(test_asf_limits),
        cmocka_unit_test(test_malformed_amc),
        cmocka_unit_test(test_hdm05_clips_match_source_table),
        cmocka_unit_test(test_bonn_walk_prescaled),
        cmocka_unit_test(test_hdm05_to_bvh_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
