/* test_kb.c — the scene knowledge base: loading scene SQL (errors located by
 * line, nothing written on failure), opening (schema identity), lookups. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "kb/kb.h"
#include "runtime/core/fileio.h"
#include "tests/support/testutil.h"

static const char small_scene[] =
    "INSERT INTO scene VALUES (1, 'Test Cell', 0.5, -1.0, 90);\n"
    "INSERT INTO object (id, name, type, colour, size_x, size_y, size_z, mass_kg) VALUES\n"
    "  (1, 'workbench', 'table', 'grey', 1.6, 0.8, 0.9, NULL),\n"
    "  (2, 'bin 3', 'bin', 'red', 0.3, 0.4, 0.15, 0.6),\n"
    "  (3, 'bin 4', 'bin', 'blue', 0.3, 0.4, 0.15, 0.6),\n"
    "  (4, 'screwdriver', 'screwdriver', NULL, 0.03, 0.2, 0.03, 0.15);\n"
    "INSERT INTO alias VALUES (1, 'bench'), (2, 'tote'), (3, 'tote'), (4, 'driver');\n"
    "INSERT INTO pose (object_id, x, y, z, yaw_deg) VALUES (1, 1, 2, 0, 90), (2, 1.2, 2.0, 0.9, NULL);\n"
    "INSERT INTO pose (object_id, x, y, z, qw, qx, qy, qz) VALUES (3, 0.8, 2, 0.9, 0, 0, 0, 1),\n"
    "  (4, 0.5, 2, 0.9, 0.7071068, 0, 0, 0.7071068);\n"
    "INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES\n"
    "  (2, 'right', 0, -0.2, 0.15, 0, 3, -4), (2, 'both', -0.15, 0, 0.1, 1, 0, 0),"
    " (2, 'both', 0.15, 0, 0.1, -1, 0, 0),\n"
    "  (3, 'left', 0, -0.2, 0.15, 0, 1, 0), (4, 'right', 0, -0.05, 0.03, 0, 0, -1);\n"
    "INSERT INTO surface (object_id, cx, cy, z, size_x, size_y) VALUES (1, 0, 0, 0.9, 1.5, 0.7), (2, 0, 0, 0.01, 0.26, "
    "0.36);\n"
    "INSERT INTO hole (object_id, kind, x, y, z, dx, dy, dz, depth_m, diameter_m, turns) VALUES\n"
    "  (1, 'thread', 0.1, 0, 0.9, 0, 0, -2, 0.01, 0.004, 6), (1, 'socket', -0.1, 0, 0.9, 0, 0, -1, 0.02, NULL, NULL);\n"
    "INSERT INTO tool VALUES (4, 0, 0.1, 0.015);\n"
    "INSERT INTO place (name, object_id, x, y, facing_deg) VALUES ('door', NULL, 0, 0, 90), (NULL, 1, 1, 1.0, 90),\n"
    "  (NULL, 1, 2, 2, 180);\n"
    "INSERT INTO obstacle (name, object_id, min_x, min_y, min_z, max_x, max_y, max_z) VALUES\n"
    "  (NULL, 1, 0.6, 1.2, 0, 1.4, 2.8, 0.9);\n"
    "UPDATE object SET colour = 'dark grey' WHERE id = 1;\n";

/* Loads text as a scene into name.db; returns the load's result, the sink keeps the messages. */
static int load(const char *text, const char *name, diag_sink *d)
{
    char sql[64], db[64];
    snprintf(sql, sizeof sql, "%s.sql", name);
    snprintf(db, sizeof db, "%s.db", name);
    test_write_file(test_tmp_path(sql), text);
    return kb_load_sql(test_tmp_path(sql), test_tmp_path(db), d);
}

static kb *open_small(void)
{
    diag_sink d;
    diag_sink_init(&d);
    load(small_scene, "small", &d);
    diag_print(&d, stderr);
    assert_int_equal(d.count, 0);
    kb *k = NULL;
    assert_int_equal(kb_open(&k, test_tmp_path("small.db"), &d), 0);
    assert_int_equal(d.count, 0);
    diag_sink_free(&d);
    return k;
}

/* Every diagnostic, formatted, one per line, with the scratch directory
 * replaced by "T" so expectations are fixed text. */
static void messages(const diag_sink *d, char *out, size_t size)
{
    size_t o = 0, dir = strlen(test_tmp_dir());
    out[0] = 0;
    for (size_t i = 0; i < d->count && o < size; i++) {
        char line[1400];
        diag_format(&d->items[i], line, sizeof line);
        const char *p = strncmp(line, test_tmp_dir(), dir) == 0 ? line + dir : line;
        o += (size_t)snprintf(out + o, size - o, "%s%s\n", p == line ? "" : "T", p);
    }
}

/* Loading scene as NAME.sql fails with exactly the messages want (the temporary directory shown as T). */
static void expect_load_messages(const char *scene, const char *name, diag_sink *d, const char *want)
{
    assert_int_equal(load(scene, name, d), -1);
    char got[4096];
    messages(d, got, sizeof got);
    assert_string_equal(got, want);
}

static void test_lookups(void **state)
{
    (void)state;
    kb *k = open_small();
    diag_sink d;
    diag_sink_init(&d);

    kb_scene sc;
    assert_int_equal(kb_scene_get(k, &sc, &d), 0);
    assert_string_equal(sc.name, "Test Cell");
    assert_true(sc.start_x == 0.5 && sc.start_y == -1.0 && sc.start_facing_deg == 90);

    kb_object objs[8];
    assert_int_equal(kb_objects(k, objs, 8, &d), 4);
    assert_int_equal(kb_objects(k, objs, 1, &d), 4); /* the count exceeds max */
    kb_object o;
    assert_int_equal(kb_object_get(k, 1, &o, &d), 1);
    assert_string_equal(o.name, "workbench");
    assert_string_equal(o.colour, "dark grey"); /* the scene's UPDATE ran */
    assert_true(o.mass_kg == 0);                /* NULL mass */
    vec3 x = quat_rotate(o.orientation, vec3_make(1, 0, 0));
    assert_true(fabs(x.x) < 1e-12 && fabs(x.y - 1) < 1e-12); /* yaw 90: x -> y */
    assert_int_equal(kb_object_get(k, 2, &o, &d), 1);
    assert_true(o.orientation.w == 1 && o.mass_kg == 0.6); /* neither yaw nor quaternion: identity */
    assert_int_equal(kb_object_get(k, 3, &o, &d), 1);
    x = quat_rotate(o.orientation, vec3_make(1, 0, 0));
    assert_true(fabs(x.x + 1) < 1e-12); /* quaternion (0,0,0,1): half a turn about z */
    assert_int_equal(kb_object_get(k, 4, &o, &d), 1);
    assert_string_equal(o.colour, "");
    assert_true(fabs(quat_dot(o.orientation, o.orientation) - 1) < 1e-12); /* normalised */
    assert_int_equal(kb_object_get(k, 99, &o, &d), 0);

    int64_t ids[4];
    assert_int_equal(kb_find_by_name(k, "BIN 3", ids, 4, &d), 1);
    assert_int_equal(ids[0], 2);
    assert_int_equal(kb_find_by_name(k, "bin", ids, 4, &d), 0);
    assert_int_equal(kb_find_by_alias(k, "Tote", ids, 4, &d), 2);
    assert_true(ids[0] == 2 && ids[1] == 3);
    assert_int_equal(kb_find_by_type(k, "bin", NULL, ids, 4, &d), 2);
    assert_int_equal(kb_find_by_type(k, "bin", "BLUE", ids, 4, &d), 1);
    assert_int_equal(ids[0], 3);
    assert_int_equal(kb_find_by_type(k, "bin", "green", ids, 4, &d), 0);

    kb_grasp g[4];
    assert_int_equal(kb_grasps(k, 2, KB_HAND_RIGHT, g, 4, &d), 1);
    assert_true(fabs(g[0].approach.y - 0.6) < 1e-12 && fabs(g[0].approach.z + 0.8) < 1e-12); /* unit */
    assert_true(g[0].hand == KB_HAND_RIGHT && g[0].position.z == 0.15);
    assert_int_equal(kb_grasps(k, 2, KB_HAND_BOTH, g, 4, &d), 2);
    assert_true(g[0].position.x == -0.15 && g[1].position.x == 0.15);
    assert_int_equal(kb_grasps(k, 2, KB_HAND_LEFT, g, 4, &d), 0);

    kb_surface s[2];
    assert_int_equal(kb_surfaces(k, 1, s, 2, &d), 1);
    assert_true(s[0].centre.z == 0.9 && s[0].size_x == 1.5 && s[0].size_y == 0.7);
    kb_hole h[4];
    assert_int_equal(kb_holes(k, 1, h, 4, &d), 2);
    assert_true(h[0].kind == KB_HOLE_THREAD && h[0].axis.z == -1 && h[0].turns == 6 && h[0].diameter_m == 0.004);
    assert_true(h[1].kind == KB_HOLE_SOCKET && h[1].turns == 0 && h[1].diameter_m == 0);
    kb_tool t;
    assert_int_equal(kb_tool_get(k, 4, &t, &d), 1);
    assert_true(t.tip.y == 0.1);
    assert_int_equal(kb_tool_get(k, 2, &t, &d), 0);

    kb_place p[4];
    assert_int_equal(kb_place_by_name(k, "DOOR", p, &d), 1);
    assert_true(p[0].object_id == 0 && p[0].facing_deg == 90);
    assert_int_equal(kb_place_by_name(k, "workbench", p, &d), 0);
    assert_int_equal(kb_places_of(k, 1, p, 4, &d), 2);
    assert_true(p[0].name[0] == 0 && p[0].y == 1.0 && p[1].facing_deg == 180);
    kb_obstacle b[2];
    assert_int_equal(kb_obstacles(k, b, 2, &d), 1);
    assert_true(b[0].object_id == 1 && b[0].max.y == 2.8);
    assert_int_equal(d.count, 0);
    diag_sink_free(&d);
    kb_close(k);
}

typedef struct {
    char text[512];
    int stop_after;
    int seen;
} name_list;

static int collect_name(void *ctx, const char *name, kb_name_kind kind, int64_t id)
{
    name_list *l = ctx;
    size_t o = strlen(l->text);
    snprintf(l->text + o, sizeof l->text - o, "%s%s/%d/%lld", o ? " " : "", name, (int)kind, (long long)id);
    return ++l->seen == l->stop_after;
}

static void test_each_name(void **state)
{
    (void)state;
    kb *k = open_small();
    diag_sink d;
    diag_sink_init(&d);
    name_list l = {"", 0, 0};
    assert_int_equal(kb_each_name(k, collect_name, &l, &d), 0);
    assert_string_equal(l.text, "workbench/0/1 bin 3/0/2 bin 4/0/3 screwdriver/0/4 bench/1/1 tote/1/2 tote/1/3 "
                                "driver/1/4 door/2/1");
    name_list first = {"", 2, 0};
    assert_int_equal(kb_each_name(k, collect_name, &first, &d), 0);
    assert_string_equal(first.text, "workbench/0/1 bin 3/0/2");
    diag_sink_free(&d);
    kb_close(k);
}

static void test_sql_errors_are_located(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    const char *scene = "INSERT INTO scene VALUES (1, 'x', 0, 0, 0);\n"
                        "-- a comment; with a semicolon\n"
                        "INSERT INTO object (id, name, type, size_x, size_y, size_z)\n"
                        "  VALUES (1, 'box', 'box', 0.1, 0.1, -0.1);\n"
                        "INSERT INTO objekt VALUES (1);\n"
                        "INSERT INTO object VALUES (3, 'a;b', 'x',\n"
                        "   1, 1, 1 1);\n"
                        "INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES"
                        " (9, 'left', 0, 0, 0, 0, 0, 1);\n"
                        "INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES (1, 'middle', 0, 0, 0, 0, 0, "
                        "1);\n"
                        "INSERT INTO object (id, name, type, size_x, size_y, size_z) VALUES"
                        " (2, 'box', 'box', 1, 1, 1), (5, 'Box', 'box', 1, 1, 1);\n"
                        "INSERT INTO pose (object_id, x, y, z) VALUES (1, 'left', 0, 0);\n";
    expect_load_messages(scene, "syntax", &d,
        "T/syntax.sql:3:1: error: CHECK constraint failed: size_z > 0\n"
        "T/syntax.sql:5:1: error: no such table: objekt\n"
        "T/syntax.sql:7:12: error: near \"1\": syntax error\n"
        "T/syntax.sql:8:1: error: FOREIGN KEY constraint failed\n"
        "T/syntax.sql:9:1: error: CHECK constraint failed: hand IN ('left', 'right', 'both')\n"
        "T/syntax.sql:10:1: error: UNIQUE constraint failed: object.name\n"
        "T/syntax.sql:11:1: error: cannot store TEXT value in REAL column pose.x\n");
    /* the caret line of the syntax error */
    assert_string_equal(d.items[2].source_line, "   1, 1, 1 1);");
    assert_false(access(test_tmp_path("syntax.db"), F_OK) == 0);
    diag_sink_free(&d);
}

static void test_only_row_changes_allowed(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    const char *scene = "CREATE TABLE extra (a);\n"
                        "PRAGMA user_version = 7;\n"
                        "ATTACH 'other.db' AS other;\n"
                        "BEGIN;\n"
                        "DROP TABLE grasp;\n"
                        "INSERT INTO mc_row_line VALUES ('object', 1, 1);\n"
                        "DELETE FROM object;\n";
    expect_load_messages(scene, "denied", &d,
        "T/denied.sql:1:1: error: scene files may only insert, update and delete rows (found a schema change: the "
        "schema comes from motionc)\n"
        "T/denied.sql:2:1: error: scene files may only insert, update and delete rows (found a PRAGMA)\n"
        "T/denied.sql:3:1: error: scene files may only insert, update and delete rows (found ATTACH or DETACH)\n"
        "T/denied.sql:4:1: error: scene files may only insert, update and delete rows (found a transaction "
        "statement: the loader runs the whole scene as one)\n"
        "T/denied.sql:5:1: error: scene files may only insert, update and delete rows (found a schema change: the "
        "schema comes from motionc)\n"
        "T/denied.sql:6:1: error: scene files may only insert, update and delete rows (found a change to the "
        "loader's own table)\n");
    assert_false(access(test_tmp_path("other.db"), F_OK) == 0);
    diag_sink_free(&d);
}

static void test_scene_checks(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    const char *scene =
        "INSERT INTO object (id, name, type, size_x, size_y, size_z, mass_kg) VALUES"
        " (2, 'bin  3', 'bin', 1, 1, 1, 1);\n"
        "INSERT INTO object (id, name, type, size_x, size_y, size_z) VALUES (3, 'it', 'the bin', 1, 1, 1);\n"
        "INSERT INTO pose (object_id, x, y, z) VALUES (3, 0, 0, 0);\n"
        "INSERT INTO alias VALUES (3, 'bin  3'), (2, 'bin#2');\n"
        "INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES (3, 'both', 0, 0, 0, 0, 0, 1);\n"
        "INSERT INTO tool VALUES (2, 0, 0, 0.1);\n"
        "INSERT INTO place (name, x, y, facing_deg) VALUES ('it', 0.5, 0.5, 0), ('dock', 5, 5, 0);\n"
        "INSERT INTO obstacle (name, min_x, min_y, min_z, max_x, max_y, max_z) VALUES ('wall', 0, 0, 0, 1, 1, 2);\n"
        "UPDATE place SET x = 0.2 WHERE name = 'dock';\n"
        "UPDATE place SET y = 0.2 WHERE name = 'dock';\n";
    expect_load_messages(scene, "checks", &d,
        "T/checks.sql: error: the scene table needs exactly one row (it has 0)\n"
        "T/checks.sql:1: error: object 2 'bin  3' has no pose\n"
        "T/checks.sql:1: error: object 2: name 'bin  3' has an empty word (leading or doubled space)\n"
        "T/checks.sql:2: error: object 3: name 'it' is a pronoun plans use for what the worker holds\n"
        "T/checks.sql:2: error: object 3: type 'the bin' starts with 'the', which plans may omit\n"
        "T/checks.sql:4: error: alias 'bin  3' has an empty word (leading or doubled space)\n"
        "T/checks.sql:4: error: alias 'bin#2' may only hold letters, digits, '-' and '_' in words separated by "
        "single spaces\n"
        "T/checks.sql:7: error: place 1: name 'it' is a pronoun plans use for what the worker holds\n"
        "T/checks.sql:4: error: alias 'bin  3' of object 3 is the name of object 2 'bin  3'\n"
        "T/checks.sql:7: error: place 1 'it' has the name of object 3\n"
        "T/checks.sql:5: error: object 3 'it': a two-hand grip needs exactly two points (it has 1)\n"
        "T/checks.sql:2: error: object 3 'it' has grasp points but no mass_kg\n"
        "T/checks.sql:6: error: tool 'bin  3' has no grasp point to hold it by\n"
        "T/checks.sql:7: error: place 1 stands inside obstacle 1 'wall'\n"
        "T/checks.sql:10: error: place 2 stands inside obstacle 1 'wall'\n");
    diag_sink_free(&d);
}

static void test_failed_load_keeps_old_database(void **state)
{
    (void)state;
    kb *k = open_small(); /* small.db now holds "Test Cell" */
    kb_close(k);
    diag_sink d;
    diag_sink_init(&d);
    test_write_file(test_tmp_path("broken.sql"), "INSERT INTO scene VALUES (1, 'New', 0, 0, 0);\nINSERT INTO;\n");
    assert_int_equal(kb_load_sql(test_tmp_path("broken.sql"), test_tmp_path("small.db"), &d), -1);
    char got[512];
    assert_string_equal(diag_first_error(&d, got, sizeof got) + strlen(test_tmp_dir()),
                        "/broken.sql:2:12: error: near \";\": syntax error");
    diag_sink_free(&d);
    diag_sink_init(&d);
    assert_int_equal(kb_open(&k, test_tmp_path("small.db"), &d), 0);
    kb_scene sc;
    assert_int_equal(kb_scene_get(k, &sc, &d), 0);
    assert_string_equal(sc.name, "Test Cell");
    kb_close(k);
    /* no temporary file is left beside it */
    char cmd[512];
    snprintf(cmd, sizeof cmd, "ls %s | grep -c tmp > /dev/null", test_tmp_dir());
    assert_int_not_equal(system(cmd), 0);
    assert_int_equal(kb_load_sql(test_tmp_path("no-such.sql"), test_tmp_path("x.db"), &d), -1);
    assert_int_equal(kb_load_sql(test_tmp_path("small.sql"), "-", &d), -1);
    diag_sink_free(&d);
}

/* Rewrites a big-endian 32-bit header field of an SQLite file. */
static void patch_header(const char *path, long offset, unsigned value)
{
    FILE *fp = fopen(path, "r+b");
    assert_non_null(fp);
    unsigned char b[4] = {(unsigned char)(value >> 24), (unsigned char)(value >> 16), (unsigned char)(value >> 8),
                          (unsigned char)value};
    assert_int_equal(fseek(fp, offset, SEEK_SET), 0);
    assert_int_equal(fwrite(b, 1, 4, fp), 4);
    fclose(fp);
}

static void test_open_refuses_other_files(void **state)
{
    (void)state;
    kb_close(open_small());
    diag_sink d;
    diag_sink_init(&d);
    kb *k = (kb *)&d; /* must be reset to NULL on failure */
    char got[1024];
    assert_int_equal(kb_open(&k, test_tmp_path("missing.db"), &d), -1);
    assert_null(k);
    assert_string_equal(diag_first_error(&d, got, sizeof got) + strlen(test_tmp_dir()),
                        "/missing.db: error: cannot open: No such file or directory");
    diag_sink_free(&d);

    diag_sink_init(&d);
    test_write_file(test_tmp_path("text.db"), "this is a plain text file, long enough to be read as a header......\n"
                                              "................................................................\n");
    assert_int_equal(kb_open(&k, test_tmp_path("text.db"), &d), -1);
    assert_string_equal(diag_first_error(&d, got, sizeof got) + strlen(test_tmp_dir()),
                        "/text.db: error: not a scene database: file is not a database");
    diag_sink_free(&d);

    /* the same database with another schema version, then another application */
    char *bytes;
    size_t len;
    diag_sink_init(&d);
    assert_int_equal(file_read_all(test_tmp_path("small.db"), 1 << 24, &bytes, &len, &d), 0);
    FILE *fp = fopen(test_tmp_path("v99.db"), "wb");
    fwrite(bytes, 1, len, fp);
    fclose(fp);
    free(bytes);
    patch_header(test_tmp_path("v99.db"), 60, 99);
    assert_int_equal(kb_open(&k, test_tmp_path("v99.db"), &d), -1);
    assert_string_equal(diag_first_error(&d, got, sizeof got) + strlen(test_tmp_dir()),
                        "/v99.db: error: scene database has schema version 99, this motionc reads version 1 (load "
                        "its scene SQL again)");
    diag_sink_free(&d);
    diag_sink_init(&d);
    patch_header(test_tmp_path("v99.db"), 68, 7);
    assert_int_equal(kb_open(&k, test_tmp_path("v99.db"), &d), -1);
    snprintf(got, sizeof got, "%s", diag_first_error(&d, got, sizeof got) + strlen(test_tmp_dir()));
    assert_non_null(strstr(got, "/v99.db: error: not a motionc scene database (make one with 'motionc kb load"));
    diag_sink_free(&d);
}

static void test_examples_load(void **state)
{
    (void)state;
    static const struct {
        const char *sql;
        int objects;
        const char *scene;
    } examples[] = {
        {"examples/pick-place-cell/scene.sql", 18, "pick-place cell"},
        {"examples/screw-station/scene.sql", 15, "screw station"},
    };
    for (size_t i = 0; i < 2; i++) {
        diag_sink d;
        diag_sink_init(&d);
        char db[32];
        snprintf(db, sizeof db, "example%zu.db", i);
        assert_int_equal(kb_load_sql(examples[i].sql, test_tmp_path(db), &d), 0);
        kb *k;
        assert_int_equal(kb_open(&k, test_tmp_path(db), &d), 0);
        kb_scene sc;
        assert_int_equal(kb_scene_get(k, &sc, &d), 0);
        assert_string_equal(sc.name, examples[i].scene);
        assert_int_equal(kb_objects(k, NULL, 0, &d), examples[i].objects);
        assert_int_equal(d.count, 0);
        kb_close(k);
        diag_sink_free(&d);
    }
}

static void test_schema_is_embedded_verbatim(void **state)
{
    (void)state;
    char *text;
    size_t len;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(file_read_all("kb/schema.sql", 1 << 20, &text, &len, &d), 0);
    assert_string_equal(kb_schema_sql(), text);
    free(text);
    diag_sink_free(&d);
}

static void test_model_frame(void **state)
{
    (void)state;
    vec3 m = kb_to_model_cm(vec3_make(1.5, 2.0, 0.9));
    assert_true(m.x == 150 && m.y == 90 && m.z == -200);
    /* facing north (+y on the floor) looks along model -z: a = 180 */
    double a = kb_facing_to_model_deg(90) * GEOM_DEG;
    vec3 look = vec3_make(sin(a), 0, cos(a)), north = kb_dir_to_model(vec3_make(0, 1, 0));
    assert_true(vec3_dist(look, north) < 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lookups),
        cmocka_unit_test(test_each_name),
        cmocka_unit_test(test_sql_errors_are_located),
        cmocka_unit_test(test_only_row_changes_allowed),
        cmocka_unit_test(test_scene_checks),
        cmocka_unit_test(test_failed_load_keeps_old_database),
        cmocka_unit_test(test_open_refuses_other_files),
        cmocka_unit_test(test_examples_load),
        cmocka_unit_test(test_schema_is_embedded_verbatim),
        cmocka_unit_test(test_model_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
