/* kb.c — reading a scene database: prepared queries with bound parameters. */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "kb/kb.h"
#include "kb/kb_private.h"

#define OBJECT_COLUMNS                                                                                         \
    "o.id, o.name, o.type, o.colour, o.size_x, o.size_y, o.size_z, o.mass_kg, p.x, p.y, p.z, p.yaw_deg, p.qw, " \
    "p.qx, p.qy, p.qz FROM object o JOIN pose p ON p.object_id = o.id"

enum {
    Q_SCENE,
    Q_OBJECT,
    Q_OBJECTS,
    Q_BY_NAME,
    Q_BY_ALIAS,
    Q_BY_TYPE,
    Q_NAMES,
    Q_GRASPS,
    Q_SURFACES,
    Q_HOLES,
    Q_TOOL,
    Q_PLACE_BY_NAME,
    Q_PLACES_OF,
    Q_OBSTACLES,
    Q_COUNT
};

static const char *const query_sql[Q_COUNT] = {
    [Q_SCENE] = "SELECT name, start_x, start_y, start_facing_deg FROM scene WHERE id = 1",
    [Q_OBJECT] = "SELECT " OBJECT_COLUMNS " WHERE o.id = ?1",
    [Q_OBJECTS] = "SELECT " OBJECT_COLUMNS " ORDER BY o.id",
    [Q_BY_NAME] = "SELECT id FROM object WHERE name = ?1 ORDER BY id",
    [Q_BY_ALIAS] = "SELECT object_id FROM alias WHERE alias = ?1 ORDER BY object_id",
    [Q_BY_TYPE] = "SELECT id FROM object WHERE type = ?1 AND (?2 IS NULL OR colour = ?2) ORDER BY id",
    [Q_NAMES] = "SELECT name, 0 AS kind, id FROM object UNION ALL SELECT alias, 1, object_id FROM alias "
                "UNION ALL SELECT name, 2, id FROM place WHERE name IS NOT NULL ORDER BY kind, 3, 1",
    [Q_GRASPS] = "SELECT id, hand, x, y, z, ax, ay, az FROM grasp WHERE object_id = ?1 AND hand = ?2 "
                 "ORDER BY id",
    [Q_SURFACES] = "SELECT id, cx, cy, z, size_x, size_y FROM surface WHERE object_id = ?1 ORDER BY id",
    [Q_HOLES] = "SELECT id, kind, x, y, z, dx, dy, dz, depth_m, diameter_m, turns FROM hole WHERE object_id = ?1 "
                "ORDER BY id",
    [Q_TOOL] = "SELECT object_id, tip_x, tip_y, tip_z FROM tool WHERE object_id = ?1",
    [Q_PLACE_BY_NAME] = "SELECT id, name, object_id, x, y, facing_deg FROM place WHERE name = ?1",
    [Q_PLACES_OF] = "SELECT id, name, object_id, x, y, facing_deg FROM place WHERE object_id = ?1 ORDER BY id",
    [Q_OBSTACLES] = "SELECT id, name, object_id, min_x, min_y, min_z, max_x, max_y, max_z FROM obstacle "
                    "ORDER BY id",
};

struct kb {
    sqlite3 *db;
    char *path;
    sqlite3_stmt *st[Q_COUNT];
};

const char *kb_hand_name(kb_hand h)
{
    return h == KB_HAND_LEFT ? "left" : h == KB_HAND_RIGHT ? "right" : "both";
}

const char *kb_path(const kb *k) { return k->path; }

void kb_close(kb *k)
{
    if (!k) return;
    for (int i = 0; i < Q_COUNT; i++) sqlite3_finalize(k->st[i]);
    sqlite3_close(k->db);
    free(k->path);
    free(k);
}

int kb_open(kb **out, const char *db_path, diag_sink *d)
{
    *out = NULL;
    struct stat sb;
    if (stat(db_path, &sb) != 0) return diag_error(d, db_path, 0, 0, "cannot open: %s", strerror(errno));
    if (!S_ISREG(sb.st_mode)) return diag_error(d, db_path, 0, 0, "not a regular file");
    int want_app, want_version;
    if (kb_schema_identity(&want_app, &want_version, d, db_path) != 0) return -1;

    kb *k = calloc(1, sizeof *k);
    if (!k || !(k->path = strdup(db_path))) {
        free(k);
        return diag_error(d, db_path, 0, 0, "out of memory");
    }
    int app, version;
    if (sqlite3_open_v2(db_path, &k->db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK) {
        diag_error(d, db_path, 0, 0, "cannot open: %s", sqlite3_errmsg(k->db));
    } else if (kb_read_identity(k->db, &app, &version) != 0) {
        diag_error(d, db_path, 0, 0, "not a scene database: %s", sqlite3_errmsg(k->db));
    } else if (app != want_app) {
        diag_error(d, db_path, 0, 0, "not a motionc scene database (make one with 'motionc kb load SCENE.sql -o %s')",
                   db_path);
    } else if (version != want_version) {
        diag_error(d, db_path, 0, 0,
                   "scene database has schema version %d, this motionc reads version %d (load its scene SQL again)",
                   version, want_version);
    } else {
        int i = 0;
        while (i < Q_COUNT && sqlite3_prepare_v3(k->db, query_sql[i], -1, SQLITE_PREPARE_PERSISTENT, &k->st[i],
                                                 NULL) == SQLITE_OK)
            i++;
        if (i == Q_COUNT) {
            *out = k;
            return 0;
        }
        diag_error(d, db_path, 0, 0, "scene database does not match the schema: %s", sqlite3_errmsg(k->db));
    }
    kb_close(k);
    return -1;
}

/* ---------------------------------------------------------------- rows */
static sqlite3_stmt *query(kb *k, int q)
{
    sqlite3_stmt *st = k->st[q];
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    return st;
}

/* After the last sqlite3_step: rc must be SQLITE_DONE.  Returns n or -1. */
static int finish(kb *k, sqlite3_stmt *st, int rc, int n, diag_sink *d)
{
    sqlite3_reset(st);
    if (rc == SQLITE_DONE) return n;
    return diag_error(d, k->path, 0, 0, "cannot read the scene database: %s", sqlite3_errmsg(k->db));
}

static void column_text(sqlite3_stmt *st, int col, char dst[KB_TEXT_MAX])
{
    const unsigned char *t = sqlite3_column_text(st, col);
    snprintf(dst, KB_TEXT_MAX, "%s", t ? (const char *)t : "");
}

static double column_real(sqlite3_stmt *st, int col) { return sqlite3_column_double(st, col); }

static vec3 column_vec3(sqlite3_stmt *st, int col)
{
    return vec3_make(column_real(st, col), column_real(st, col + 1), column_real(st, col + 2));
}

static int is_null(sqlite3_stmt *st, int col) { return sqlite3_column_type(st, col) == SQLITE_NULL; }

static kb_hand hand_of(const unsigned char *t)
{
    if (t && strcmp((const char *)t, "left") == 0) return KB_HAND_LEFT;
    if (t && strcmp((const char *)t, "right") == 0) return KB_HAND_RIGHT;
    return KB_HAND_BOTH;
}

/* Reads the current row into one element of a caller's array. */
typedef void (*row_reader)(sqlite3_stmt *st, void *row);

static void read_object(sqlite3_stmt *st, void *row)
{
    kb_object *o = row;
    memset(o, 0, sizeof *o);
    o->id = sqlite3_column_int64(st, 0);
    column_text(st, 1, o->name);
    column_text(st, 2, o->type);
    column_text(st, 3, o->colour);
    o->size = column_vec3(st, 4);
    o->mass_kg = column_real(st, 7); /* NULL reads as 0 */
    o->position = column_vec3(st, 8);
    if (!is_null(st, 12))
        o->orientation = quat_normalize(
            quat_make(column_real(st, 12), column_real(st, 13), column_real(st, 14), column_real(st, 15)));
    else
        o->orientation = quat_from_axis_angle(vec3_make(0, 0, 1), column_real(st, 11) * GEOM_DEG);
}

static void read_place(sqlite3_stmt *st, void *row)
{
    kb_place *p = row;
    memset(p, 0, sizeof *p);
    p->id = sqlite3_column_int64(st, 0);
    column_text(st, 1, p->name);
    p->object_id = sqlite3_column_int64(st, 2);
    p->x = column_real(st, 3);
    p->y = column_real(st, 4);
    p->facing_deg = column_real(st, 5);
}

static void read_id(sqlite3_stmt *st, void *row) { *(int64_t *)row = sqlite3_column_int64(st, 0); }

static void read_grasp(sqlite3_stmt *st, void *row)
{
    kb_grasp *g = row;
    g->id = sqlite3_column_int64(st, 0);
    g->hand = hand_of(sqlite3_column_text(st, 1));
    g->position = column_vec3(st, 2);
    g->approach = vec3_norm(column_vec3(st, 5));
}

static void read_surface(sqlite3_stmt *st, void *row)
{
    kb_surface *f = row;
    f->id = sqlite3_column_int64(st, 0);
    f->centre = column_vec3(st, 1);
    f->size_x = column_real(st, 4);
    f->size_y = column_real(st, 5);
}

static void read_hole(sqlite3_stmt *st, void *row)
{
    kb_hole *h = row;
    const char *kind = (const char *)sqlite3_column_text(st, 1);
    h->id = sqlite3_column_int64(st, 0);
    h->kind = strcmp(kind, "thread") == 0   ? KB_HOLE_THREAD
              : strcmp(kind, "socket") == 0 ? KB_HOLE_SOCKET
                                            : KB_HOLE_PLAIN;
    h->mouth = column_vec3(st, 2);
    h->axis = vec3_norm(column_vec3(st, 5));
    h->depth_m = column_real(st, 8);
    h->diameter_m = column_real(st, 9);
    h->turns = column_real(st, 10);
}

static void read_tool(sqlite3_stmt *st, void *row)
{
    kb_tool *t = row;
    t->object_id = sqlite3_column_int64(st, 0);
    t->tip = column_vec3(st, 1);
}

static void read_obstacle(sqlite3_stmt *st, void *row)
{
    kb_obstacle *b = row;
    b->id = sqlite3_column_int64(st, 0);
    column_text(st, 1, b->name);
    b->object_id = sqlite3_column_int64(st, 2);
    b->min = column_vec3(st, 3);
    b->max = column_vec3(st, 6);
}

/* Reads the first max rows into out (elements of elem bytes) and returns the
 * number of rows there are, so a caller can tell when max was too small. */
static int read_rows(kb *k, sqlite3_stmt *st, void *out, size_t elem, int max, row_reader read, diag_sink *d)
{
    int rc, n = 0;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (n < max) read(st, (char *)out + (size_t)n * elem);
        n++;
    }
    return finish(k, st, rc, n, d);
}

/* Reads the first row, if any; returns 1 when there was one, 0 when not. */
static int read_first(kb *k, sqlite3_stmt *st, void *out, row_reader read, diag_sink *d)
{
    int rc = sqlite3_step(st), n = 0;
    if (rc == SQLITE_ROW) {
        read(st, out);
        n = 1;
        rc = SQLITE_DONE;
    }
    return finish(k, st, rc, n, d);
}

/* ---------------------------------------------------------------- lookups */
int kb_scene_get(kb *k, kb_scene *out, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_SCENE);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        column_text(st, 0, out->name);
        out->start_x = column_real(st, 1);
        out->start_y = column_real(st, 2);
        out->start_facing_deg = column_real(st, 3);
        sqlite3_reset(st);
        return 0;
    }
    if (finish(k, st, rc, 0, d) < 0) return -1;
    return diag_error(d, k->path, 0, 0, "scene database has no scene row");
}

int kb_object_get(kb *k, int64_t id, kb_object *out, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_OBJECT);
    sqlite3_bind_int64(st, 1, id);
    return read_first(k, st, out, read_object, d);
}

int kb_objects(kb *k, kb_object *out, int max, diag_sink *d)
{
    return read_rows(k, query(k, Q_OBJECTS), out, sizeof *out, max, read_object, d);
}

static int ids_of(kb *k, sqlite3_stmt *st, int64_t *ids, int max, diag_sink *d)
{
    return read_rows(k, st, ids, sizeof *ids, max, read_id, d);
}

int kb_find_by_name(kb *k, const char *text, int64_t *ids, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_BY_NAME);
    sqlite3_bind_text(st, 1, text, -1, SQLITE_TRANSIENT);
    return ids_of(k, st, ids, max, d);
}

int kb_find_by_alias(kb *k, const char *text, int64_t *ids, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_BY_ALIAS);
    sqlite3_bind_text(st, 1, text, -1, SQLITE_TRANSIENT);
    return ids_of(k, st, ids, max, d);
}

int kb_find_by_type(kb *k, const char *type, const char *colour, int64_t *ids, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_BY_TYPE);
    sqlite3_bind_text(st, 1, type, -1, SQLITE_TRANSIENT);
    if (colour) sqlite3_bind_text(st, 2, colour, -1, SQLITE_TRANSIENT);
    return ids_of(k, st, ids, max, d);
}

int kb_each_name(kb *k, int (*fn)(void *ctx, const char *name, kb_name_kind kind, int64_t id), void *ctx,
                 diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_NAMES);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        int kind = sqlite3_column_int(st, 1);
        kb_name_kind nk = kind == 0 ? KB_NAME_OBJECT : kind == 1 ? KB_NAME_ALIAS : KB_NAME_PLACE;
        if (fn(ctx, (const char *)sqlite3_column_text(st, 0), nk, sqlite3_column_int64(st, 2))) {
            rc = SQLITE_DONE;
            break;
        }
    }
    return finish(k, st, rc, 0, d) < 0 ? -1 : 0;
}

int kb_grasps(kb *k, int64_t object_id, kb_hand grip, kb_grasp *out, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_GRASPS);
    sqlite3_bind_int64(st, 1, object_id);
    sqlite3_bind_text(st, 2, kb_hand_name(grip), -1, SQLITE_STATIC);
    return read_rows(k, st, out, sizeof *out, max, read_grasp, d);
}

int kb_surfaces(kb *k, int64_t object_id, kb_surface *out, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_SURFACES);
    sqlite3_bind_int64(st, 1, object_id);
    return read_rows(k, st, out, sizeof *out, max, read_surface, d);
}

int kb_holes(kb *k, int64_t object_id, kb_hole *out, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_HOLES);
    sqlite3_bind_int64(st, 1, object_id);
    return read_rows(k, st, out, sizeof *out, max, read_hole, d);
}

int kb_tool_get(kb *k, int64_t object_id, kb_tool *out, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_TOOL);
    sqlite3_bind_int64(st, 1, object_id);
    return read_first(k, st, out, read_tool, d);
}

int kb_place_by_name(kb *k, const char *name, kb_place *out, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_PLACE_BY_NAME);
    sqlite3_bind_text(st, 1, name, -1, SQLITE_TRANSIENT);
    return read_first(k, st, out, read_place, d);
}

int kb_places_of(kb *k, int64_t object_id, kb_place *out, int max, diag_sink *d)
{
    sqlite3_stmt *st = query(k, Q_PLACES_OF);
    sqlite3_bind_int64(st, 1, object_id);
    return read_rows(k, st, out, sizeof *out, max, read_place, d);
}

int kb_obstacles(kb *k, kb_obstacle *out, int max, diag_sink *d)
{
    return read_rows(k, query(k, Q_OBSTACLES), out, sizeof *out, max, read_obstacle, d);
}
