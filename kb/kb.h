/* kb.h — the scene knowledge base (SQLite; the schema is kb/schema.sql).
 *
 * A scene is SQL text that inserts rows into the schema's tables; kb_load_sql
 * turns it into a database file, kb_open opens one for the compiler's lookups.
 * SQLite is used only inside kb/.  Every query binds its parameters.
 *
 * Units and frames are the schema's: metres, floor-plan frame (x, y on the
 * floor, z up), angles in degrees counter-clockwise about +z from +x.  Grasp
 * points, surfaces, holes and tool tips are in the object's frame (origin at
 * the bottom centre of its bounding box); kb_object_to_world maps them.
 *
 * List lookups write at most max entries into a caller-owned array and return
 * how many rows there are (which may exceed max), or -1 after reporting an
 * error (a database that cannot be read). */
#ifndef MC_KB_H
#define MC_KB_H

#include <stdint.h>

#include "runtime/core/diag.h"
#include "runtime/core/geom.h"

#define KB_TEXT_MAX 64 /* names, types, colours: at most 63 bytes (the schema checks) */

/* Largest scene.sql kb_load_sql reads. */
#define KB_MAX_SQL_BYTES (16u << 20)

typedef struct kb kb;

typedef enum { KB_HAND_LEFT, KB_HAND_RIGHT, KB_HAND_BOTH } kb_hand;
typedef enum { KB_HOLE_PLAIN, KB_HOLE_SOCKET, KB_HOLE_THREAD } kb_hole_kind;

typedef struct {
    char name[KB_TEXT_MAX];
    double start_x, start_y, start_facing_deg;
} kb_scene;

typedef struct {
    int64_t id;
    char name[KB_TEXT_MAX];
    char type[KB_TEXT_MAX];
    char colour[KB_TEXT_MAX]; /* "" when the scene gives none */
    vec3 size;                /* bounding box edges along the object's x, y, z */
    double mass_kg;           /* 0 when the scene gives none (fixed furniture) */
    vec3 position;            /* object origin in the floor plan */
    quat orientation;         /* object frame -> floor plan */
} kb_object;

typedef struct {
    int64_t id;
    kb_hand hand;  /* the grip this point serves (a two-hand grip has two points) */
    vec3 position; /* object frame */
    vec3 approach; /* object frame, unit */
} kb_grasp;

typedef struct {
    int64_t id;
    vec3 centre;   /* object frame: rectangle centre at the surface height */
    double size_x, size_y;
} kb_surface;

typedef struct {
    int64_t id;
    kb_hole_kind kind;
    vec3 mouth;    /* object frame */
    vec3 axis;     /* object frame, unit: into the material */
    double depth_m;
    double diameter_m; /* 0 when not given */
    double turns;      /* 0 when not given */
} kb_hole;

typedef struct {
    int64_t object_id;
    vec3 tip;      /* object frame */
} kb_tool;

typedef struct {
    int64_t id;
    char name[KB_TEXT_MAX]; /* "" for a place known only by its object */
    int64_t object_id;      /* 0 when it serves no object */
    double x, y, facing_deg;
} kb_place;

typedef struct {
    int64_t id;
    char name[KB_TEXT_MAX]; /* "" when it is only an object's volume */
    int64_t object_id;      /* 0 when none */
    vec3 min, max;          /* floor plan */
} kb_obstacle;

/* What a name in kb_each_name denotes. */
typedef enum { KB_NAME_OBJECT, KB_NAME_ALIAS, KB_NAME_PLACE } kb_name_kind;

/* ---- building a database from scene SQL.
 * Creates db_path (atomically: a failed load leaves no file and does not touch
 * an existing one) with the schema, then runs scene.sql, which may only insert,
 * update and delete rows.  Reports every SQL error as sql_path:line:col (with
 * the source line), then checks what the schema cannot express (one scene row,
 * a pose for every object, two-hand grips of exactly two points, word-only
 * names, aliases and place names that do not shadow object names, places
 * outside obstacles, a mass for everything that can be picked), naming the line
 * of the offending row's statement.  0 or -1. */
int kb_load_sql(const char *sql_path, const char *db_path, diag_sink *d);

/* The embedded schema (kb/schema.sql). */
const char *kb_schema_sql(void);

/* ---- reading.  kb_open opens read-only and refuses files that are not scene
 * databases of this schema version. */
int kb_open(kb **out, const char *db_path, diag_sink *d);
void kb_close(kb *k);
const char *kb_path(const kb *k);

int kb_scene_get(kb *k, kb_scene *out, diag_sink *d);                 /* 0 or -1 */
/* 1 found, 0 no object with that id, -1 error. */
int kb_object_get(kb *k, int64_t id, kb_object *out, diag_sink *d);
/* Every object, in id order. */
int kb_objects(kb *k, kb_object *out, int max, diag_sink *d);

/* Object ids, in id order, whose name / one of whose aliases equals text
 * (case-insensitively), and whose type equals type and, when colour is not
 * NULL, whose colour equals colour. */
int kb_find_by_name(kb *k, const char *text, int64_t *ids, int max, diag_sink *d);
int kb_find_by_alias(kb *k, const char *text, int64_t *ids, int max, diag_sink *d);
int kb_find_by_type(kb *k, const char *type, const char *colour, int64_t *ids, int max, diag_sink *d);

/* Calls fn for every object name, alias and place name (objects first, each
 * kind in id order) until fn returns non-zero.  id is the object named (for
 * KB_NAME_PLACE the place's id).  0 or -1. */
int kb_each_name(kb *k, int (*fn)(void *ctx, const char *name, kb_name_kind kind, int64_t id), void *ctx,
                 diag_sink *d);

/* Grasp points of an object serving the given grip, in id order. */
int kb_grasps(kb *k, int64_t object_id, kb_hand grip, kb_grasp *out, int max, diag_sink *d);
int kb_surfaces(kb *k, int64_t object_id, kb_surface *out, int max, diag_sink *d);
int kb_holes(kb *k, int64_t object_id, kb_hole *out, int max, diag_sink *d);
/* 1 when the object is a tool, 0 when not, -1 error. */
int kb_tool_get(kb *k, int64_t object_id, kb_tool *out, diag_sink *d);

/* 1 and *out when a place has this name, 0 when none does, -1 error. */
int kb_place_by_name(kb *k, const char *name, kb_place *out, diag_sink *d);
/* The places serving an object, in id order. */
int kb_places_of(kb *k, int64_t object_id, kb_place *out, int max, diag_sink *d);
int kb_obstacles(kb *k, kb_obstacle *out, int max, diag_sink *d);

/* An object-frame point / direction in the floor plan, for the object at
 * position p with orientation q. */
static inline vec3 kb_point_to_world(vec3 p, quat q, vec3 local) { return vec3_add(p, quat_rotate(q, local)); }
static inline vec3 kb_dir_to_world(quat q, vec3 local) { return quat_rotate(q, local); }

/* Floor-plan metres (z up) -> BVH/model centimetres (Y up): (x, z, -y) * 100. */
static inline vec3 kb_to_model_cm(vec3 p) { return vec3_make(100.0 * p.x, 100.0 * p.z, -100.0 * p.y); }
/* A floor-plan direction (unit, no scaling) in model space. */
static inline vec3 kb_dir_to_model(vec3 v) { return vec3_make(v.x, v.z, -v.y); }
/* A floor-plan facing (degrees CCW from +x) as a model facing (degrees about +Y
 * from +Z toward +X, as the IR measures it): the floor direction (cos f, sin f)
 * is model (cos f, 0, -sin f) = (sin a, 0, cos a) for a = f + 90. */
static inline double kb_facing_to_model_deg(double facing_deg) { return facing_deg + 90.0; }

const char *kb_hand_name(kb_hand h); /* "left" "right" "both" */

#endif
