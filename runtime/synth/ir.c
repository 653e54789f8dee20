/* ir.c — the constraint IR: building, JSON reading (motionc-ir and
 * morphablegraphs), validation, joint resolution and deterministic writing.
 * The only user of jansson. */
#include "runtime/synth/ir.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "runtime/core/fileio.h"

/* Coordinates, angles and times beyond this magnitude are input errors (10 km). */
#define IR_MAX_MAGNITUDE 1e6
/* Two keyframe targets closer than this are the same target. */
#define IR_SAME_POSITION_CM 1e-6
#define IR_UNIT_TOLERANCE 1e-3

/* ================================================================ names */

static const char *const action_names[IR_ACTION_KIND_COUNT] = {
    "walk", "carry", "pick", "place", "insert", "screw", "transfer", "look_at", "sidestep", "turn", "wait",
};
static const char *const hand_names[] = {"none", "left", "right", "both"};
static const char *const side_names[] = {"none", "left", "right"};
static const char *const event_names[] = {"attach", "detach"};

const char *ir_action_name(ir_action_kind k)
{
    return (unsigned)k < IR_ACTION_KIND_COUNT ? action_names[k] : "?";
}

int ir_action_from_name(const char *name)
{
    for (int k = 0; k < IR_ACTION_KIND_COUNT; k++)
        if (strcmp(name, action_names[k]) == 0) return k;
    return -1;
}

const char *ir_hand_name(ir_hand h) { return (unsigned)h <= IR_HAND_BOTH ? hand_names[h] : "?"; }
const char *ir_side_name(ir_side s) { return (unsigned)s <= IR_SIDE_RIGHT ? side_names[s] : "?"; }
const char *ir_event_name(ir_event_kind k) { return (unsigned)k <= IR_EVENT_DETACH ? event_names[k] : "?"; }

const char *ir_hand_joint(ir_hand h)
{
    return h == IR_HAND_LEFT ? "Hand_L" : h == IR_HAND_RIGHT ? "Hand_R" : NULL;
}

static int name_index(const char *name, const char *const *names, int n)
{
    for (int i = 0; i < n; i++)
        if (strcmp(name, names[i]) == 0) return i;
    return -1;
}

/* ================================================================ joint aliases */

/* Each row lists names of one joint: the default (Bandai-Namco) model's name
 * first, then generic/morphablegraphs/CMU names, then ASF names. */
static const char *const joint_aliases[][5] = {
    {"Hips", "Pelvis", "root", NULL},
    {"Spine", "lowerback", NULL},
    {"Chest", "Spine1", "Spine_1", "thorax", NULL},
    {"Neck", "lowerneck", NULL},
    {"Head", NULL},
    {"Shoulder_L", "LeftShoulder", "lclavicle", NULL},
    {"UpperArm_L", "LeftArm", "LeftUpperArm", "lhumerus", NULL},
    {"LowerArm_L", "LeftForeArm", "LeftLowerArm", "lradius", NULL},
    {"Hand_L", "LeftHand", "lwrist", "lhand", NULL},
    {"Shoulder_R", "RightShoulder", "rclavicle", NULL},
    {"UpperArm_R", "RightArm", "RightUpperArm", "rhumerus", NULL},
    {"LowerArm_R", "RightForeArm", "RightLowerArm", "rradius", NULL},
    {"Hand_R", "RightHand", "rwrist", "rhand", NULL},
    {"UpperLeg_L", "LeftUpLeg", "LeftUpperLeg", "lfemur", NULL},
    {"LowerLeg_L", "LeftLeg", "LeftLowerLeg", "ltibia", NULL},
    {"Foot_L", "LeftFoot", "lfoot", NULL},
    {"Toes_L", "LeftToeBase", "LeftToe", "ltoes", NULL},
    {"UpperLeg_R", "RightUpLeg", "RightUpperLeg", "rfemur", NULL},
    {"LowerLeg_R", "RightLeg", "RightLowerLeg", "rtibia", NULL},
    {"Foot_R", "RightFoot", "rfoot", NULL},
    {"Toes_R", "RightToeBase", "RightToe", "rtoes", NULL},
};
#define N_ALIAS_ROWS ((int)(sizeof joint_aliases / sizeof joint_aliases[0]))

static int alias_row(const char *name)
{
    for (int r = 0; r < N_ALIAS_ROWS; r++)
        for (int k = 0; joint_aliases[r][k]; k++)
            if (strcasecmp(name, joint_aliases[r][k]) == 0) return r;
    return -1;
}

/* Whether two names denote the same joint of any skeleton. */
static int same_joint_name(const char *a, const char *b)
{
    if (strcasecmp(a, b) == 0) return 1;
    int ra = alias_row(a);
    return ra >= 0 && ra == alias_row(b);
}

static int skel_find_nocase(const skeleton *s, const char *name)
{
    for (int j = 0; j < s->njoints; j++)
        if (strcasecmp(s->joints[j].name, name) == 0) return j;
    return -1;
}

int ir_joint_lookup(const skeleton *s, const char *name)
{
    int j = skel_find(s, name);
    if (j >= 0) return j;
    int r = alias_row(name);
    if (r >= 0)
        for (int k = 0; joint_aliases[r][k]; k++)
            if ((j = skel_find(s, joint_aliases[r][k])) >= 0) return j;
    if ((j = skel_find_nocase(s, name)) >= 0) return j;
    if (r >= 0)
        for (int k = 0; joint_aliases[r][k]; k++)
            if ((j = skel_find_nocase(s, joint_aliases[r][k])) >= 0) return j;
    return -1;
}

/* ================================================================ building */

static char *dup_opt(const char *s) { return s ? strdup(s) : NULL; }

/* Replaces *dst by a copy of src (NULL allowed); -1 on allocation failure. */
static int set_str(char **dst, const char *src)
{
    char *c = dup_opt(src);
    if (src && !c) return -1;
    free(*dst);
    *dst = c;
    return 0;
}

static void *grow(void *items, size_t *cap, size_t count, size_t size)
{
    if (count < *cap) return items;
    size_t ncap = *cap ? 2 * *cap : 4;
    void *n = realloc(items, ncap * size);
    if (n) *cap = ncap;
    return n;
}

void ir_plan_init(ir_plan *p, const char *name)
{
    memset(p, 0, sizeof *p);
    p->name = dup_opt(name);
}

static void free_object_ref(ir_object_ref *r)
{
    free(r->id);
    free(r->name);
}

static void free_constraint(ir_constraint *c)
{
    free(c->joint);
    free(c->traj.points);
    free(c->key.label);
}

static void free_event(ir_event *e)
{
    free(e->label);
    free(e->joint);
    free(e->object);
}

static void free_action(ir_action *a)
{
    free(a->source.file);
    free(a->source.text);
    free_object_ref(&a->object);
    free_object_ref(&a->target);
    free_object_ref(&a->tool);
    for (size_t i = 0; i < a->nconstraints; i++) free_constraint(&a->constraints[i]);
    free(a->constraints);
    for (size_t i = 0; i < a->nevents; i++) free_event(&a->events[i]);
    free(a->events);
}

void ir_free(ir_plan *p)
{
    for (size_t i = 0; i < p->nactions; i++) free_action(&p->actions[i]);
    free(p->actions);
    free(p->name);
    memset(p, 0, sizeof *p);
}

ir_action *ir_add_action(ir_plan *p, ir_action_kind kind)
{
    ir_action *items = grow(p->actions, &p->actions_cap, p->nactions, sizeof *items);
    if (!items) return NULL;
    p->actions = items;
    ir_action *a = &items[p->nactions++];
    memset(a, 0, sizeof *a);
    a->kind = kind;
    return a;
}

int ir_set_source(ir_action *a, const char *file, int line, int col, const char *text)
{
    if (set_str(&a->source.file, file) || set_str(&a->source.text, text)) return -1;
    a->source.line = line;
    a->source.col = col;
    return 0;
}

int ir_set_object_ref(ir_object_ref *r, const char *id, const char *name)
{
    return set_str(&r->id, id) || set_str(&r->name, name) ? -1 : 0;
}

static ir_constraint *add_constraint(ir_action *a, ir_constraint_kind kind, const char *joint)
{
    ir_constraint *items = grow(a->constraints, &a->constraints_cap, a->nconstraints, sizeof *items);
    if (!items) return NULL;
    a->constraints = items;
    ir_constraint *c = &items[a->nconstraints];
    memset(c, 0, sizeof *c);
    c->kind = kind;
    c->joint_index = -1;
    if (!(c->joint = dup_opt(joint)) && joint) return NULL;
    a->nconstraints++;
    return c;
}

ir_constraint *ir_add_trajectory(ir_action *a, const char *joint, const ir_point *points, size_t npoints)
{
    ir_point *copy = NULL;
    if (npoints) {
        if (!(copy = malloc(npoints * sizeof *copy))) return NULL;
        memcpy(copy, points, npoints * sizeof *copy);
    }
    ir_constraint *c = add_constraint(a, IR_TRAJECTORY, joint);
    if (!c) {
        free(copy);
        return NULL;
    }
    c->traj.points = copy;
    c->traj.npoints = npoints;
    return c;
}

ir_constraint *ir_add_keyframe(ir_action *a, const char *joint, const char *label, ir_point position)
{
    char *l = dup_opt(label);
    if (label && !l) return NULL;
    ir_constraint *c = add_constraint(a, IR_KEYFRAME, joint);
    if (!c) {
        free(l);
        return NULL;
    }
    c->key.label = l;
    c->key.position = position;
    c->key.orientation = quat_identity();
    return c;
}

ir_event *ir_add_event(ir_action *a, ir_event_kind kind, const char *label, const char *joint,
                       const char *object)
{
    ir_event *items = grow(a->events, &a->events_cap, a->nevents, sizeof *items);
    if (!items) return NULL;
    a->events = items;
    ir_event *e = &items[a->nevents];
    memset(e, 0, sizeof *e);
    e->kind = kind;
    e->joint_index = -1;
    e->label = dup_opt(label);
    e->joint = dup_opt(joint);
    e->object = dup_opt(object);
    if ((label && !e->label) || (joint && !e->joint) || (object && !e->object)) {
        free_event(e);
        return NULL;
    }
    a->nevents++;
    return e;
}

/* ================================================================ value locations
 *
 * jansson keeps no positions, so after a successful parse one scan of the text
 * walks it in step with the parsed tree and records where every value starts
 * (1-based line and character column, as jansson counts its own errors).
 * Object members are matched by order: jansson keeps insertion order and
 * duplicate keys are rejected. */

typedef struct {
    const json_t *value;
    ir_loc loc;
} loc_slot;

typedef struct {
    loc_slot *slots;
    size_t cap, count; /* cap: power of two */
    int failed;        /* allocation failure: locations become unknown */
} loc_map;

static size_t loc_hash(const json_t *v, size_t cap)
{
    uint64_t h = (uint64_t)(uintptr_t)v * 0x9E3779B97F4A7C15ull;
    return (size_t)(h >> 17) & (cap - 1);
}

static void loc_put(loc_map *m, const json_t *v, ir_loc loc)
{
    if (m->failed) return;
    if (2 * (m->count + 1) > m->cap) {
        size_t ncap = m->cap ? 2 * m->cap : 256;
        loc_slot *ns = calloc(ncap, sizeof *ns);
        if (!ns) {
            m->failed = 1;
            return;
        }
        for (size_t i = 0; i < m->cap; i++)
            if (m->slots[i].value) {
                size_t h = loc_hash(m->slots[i].value, ncap);
                while (ns[h].value) h = (h + 1) & (ncap - 1);
                ns[h] = m->slots[i];
            }
        free(m->slots);
        m->slots = ns;
        m->cap = ncap;
    }
    size_t h = loc_hash(v, m->cap);
    while (m->slots[h].value && m->slots[h].value != v) h = (h + 1) & (m->cap - 1);
    if (!m->slots[h].value) m->count++;
    m->slots[h].value = v;
    m->slots[h].loc = loc;
}

static ir_loc loc_get(const loc_map *m, const json_t *v)
{
    ir_loc none = {0, 0};
    if (!v || !m->cap || m->failed) return none;
    size_t h = loc_hash(v, m->cap);
    while (m->slots[h].value) {
        if (m->slots[h].value == v) return m->slots[h].loc;
        h = (h + 1) & (m->cap - 1);
    }
    return none;
}

typedef struct {
    const char *s;
    size_t n, i;
    int line, col;
    loc_map *map;
} text_scan;

static void scan_advance(text_scan *t)
{
    unsigned char ch = (unsigned char)t->s[t->i++];
    if (ch == '\n') {
        t->line++;
        t->col = 1;
    } else if ((ch & 0xC0) != 0x80) {
        t->col++;
    }
}

static void scan_ws(text_scan *t)
{
    while (t->i < t->n && strchr(" \t\r\n", t->s[t->i]) && t->s[t->i]) scan_advance(t);
}

static void scan_string(text_scan *t)
{
    scan_advance(t); /* opening quote */
    while (t->i < t->n && t->s[t->i] != '"') {
        if (t->s[t->i] == '\\' && t->i + 1 < t->n) scan_advance(t);
        scan_advance(t);
    }
    if (t->i < t->n) scan_advance(t);
}

/* Scans one value starting at the cursor; v is its parsed counterpart (NULL
 * when the tree and the text disagree, which only loses locations). */
static void scan_value(text_scan *t, const json_t *v)
{
    scan_ws(t);
    if (t->i >= t->n) return;
    if (v) loc_put(t->map, v, (ir_loc){t->line, t->col});
    char ch = t->s[t->i];
    if (ch == '{' || ch == '[') {
        /* members pair with the object's iterator (jansson keeps their order), elements with their index */
        const int object = ch == '{';
        const char close = object ? '}' : ']';
        scan_advance(t);
        void *it = object && v ? json_object_iter((json_t *)v) : NULL;
        size_t idx = 0;
        for (;;) {
            scan_ws(t);
            if (t->i >= t->n) return;
            if (t->s[t->i] == close) {
                scan_advance(t);
                return;
            }
            if (t->s[t->i] == ',') {
                scan_advance(t);
                continue;
            }
            const json_t *item = NULL;
            if (object) {
                scan_string(t);
                scan_ws(t);
                if (t->i < t->n && t->s[t->i] == ':') scan_advance(t);
                if (it) {
                    item = json_object_iter_value(it);
                    it = json_object_iter_next((json_t *)v, it);
                }
            } else if (v) {
                item = json_array_get(v, idx);
            }
            idx++;
            scan_value(t, item);
        }
    } else if (ch == '"') {
        scan_string(t);
    } else {
        while (t->i < t->n && !strchr(",]} \t\r\n", t->s[t->i])) scan_advance(t);
    }
}

/* ================================================================ parse context */

typedef struct {
    const char *file;
    diag_sink *d;
    loc_map locs;
    char path[512];
    size_t plen;
    int errors;
    int strict; /* motionc-ir: unknown members are errors; morphablegraphs: ignored */
} pctx;

static size_t path_key(pctx *c, const char *key)
{
    size_t mark = c->plen;
    int n = snprintf(c->path + c->plen, sizeof c->path - c->plen, "%s%s", c->plen ? "." : "", key);
    if (n > 0) c->plen = c->plen + (size_t)n < sizeof c->path ? c->plen + (size_t)n : sizeof c->path - 1;
    return mark;
}

static size_t path_index(pctx *c, size_t i)
{
    size_t mark = c->plen;
    int n = snprintf(c->path + c->plen, sizeof c->path - c->plen, "[%zu]", i);
    if (n > 0) c->plen = c->plen + (size_t)n < sizeof c->path ? c->plen + (size_t)n : sizeof c->path - 1;
    return mark;
}

static void path_restore(pctx *c, size_t mark)
{
    c->plen = mark;
    c->path[mark] = 0;
}

static ir_loc loc_of(const pctx *c, const json_t *v) { return loc_get(&c->locs, v); }

static void report(diag_sink *d, diag_level level, const char *file, ir_loc loc, const char *path,
                   const char *fmt, va_list ap)
{
    char msg[768];
    vsnprintf(msg, sizeof msg, fmt, ap);
    if (path && *path)
        diag_add(d, level, file, loc.line, loc.col, "%s: %s", path, msg);
    else
        diag_add(d, level, file, loc.line, loc.col, "%s", msg);
}

/* Error at value v, naming the current path. Returns -1. */
static int perr(pctx *c, const json_t *v, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int perr(pctx *c, const json_t *v, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c->d, DIAG_ERROR, c->file, loc_of(c, v), c->path, fmt, ap);
    va_end(ap);
    c->errors++;
    return -1;
}

static void pwarn(pctx *c, const json_t *v, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void pwarn(pctx *c, const json_t *v, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    report(c->d, DIAG_WARNING, c->file, loc_of(c, v), c->path, fmt, ap);
    va_end(ap);
}

static int oom(pctx *c) { return perr(c, NULL, "out of memory"); }

/* In strict mode, every member of obj must be in the NULL-terminated list. */
static void check_members(pctx *c, json_t *obj, const char *const *allowed)
{
    if (!c->strict) return;
    const char *key;
    json_t *val;
    json_object_foreach(obj, key, val) {
        int known = 0;
        for (int i = 0; allowed[i] && !known; i++) known = strcmp(key, allowed[i]) == 0;
        if (!known) {
            size_t m = path_key(c, key);
            perr(c, val, "unknown member");
            path_restore(c, m);
        }
    }
}

static int get_number(pctx *c, json_t *v, double *out)
{
    if (!json_is_number(v)) return perr(c, v, "expected a number");
    *out = json_number_value(v);
    return 0;
}

static int get_string(pctx *c, json_t *v, char **out)
{
    if (!json_is_string(v)) return perr(c, v, "expected a string");
    char *s = strdup(json_string_value(v));
    if (!s) return oom(c);
    free(*out);
    *out = s;
    return 0;
}

static int get_count(pctx *c, json_t *v, int *out)
{
    if (!json_is_integer(v) || json_integer_value(v) < 0 || json_integer_value(v) > 100000000)
        return perr(c, v, "expected a non-negative integer");
    *out = (int)json_integer_value(v);
    return 0;
}

static int get_enum(pctx *c, json_t *v, const char *const *names, int n, const char *expected, int *out)
{
    int k = json_is_string(v) ? name_index(json_string_value(v), names, n) : -1;
    if (k < 0) return perr(c, v, "expected %s", expected);
    *out = k;
    return 0;
}

/* [x, y, z]; with allow_null, null components are unconstrained. */
static int get_point(pctx *c, json_t *v, int allow_null, ir_point *out)
{
    const char *expected = allow_null ? "expected an array of 3 numbers (null = unconstrained)"
                                      : "expected an array of 3 numbers";
    if (!json_is_array(v) || json_array_size(v) != 3) return perr(c, v, "%s", expected);
    ir_point p = {vec3_zero(), 0, loc_of(c, v)};
    for (int k = 0; k < 3; k++) {
        json_t *e = json_array_get(v, (size_t)k);
        if (json_is_null(e) && allow_null) continue;
        if (!json_is_number(e)) return perr(c, v, "%s", expected);
        p.p = vec3_set(p.p, k, json_number_value(e));
        p.mask |= 1u << k;
    }
    *out = p;
    return 0;
}

static int get_vec3(pctx *c, json_t *v, vec3 *out, ir_loc *loc)
{
    ir_point p;
    if (get_point(c, v, 0, &p)) return -1;
    *out = p.p;
    if (loc) *loc = p.loc;
    return 0;
}

static int get_quat(pctx *c, json_t *v, quat *out)
{
    double q[4];
    if (!json_is_array(v) || json_array_size(v) != 4)
        return perr(c, v, "expected an array of 4 numbers [w, x, y, z]");
    for (int k = 0; k < 4; k++) {
        json_t *e = json_array_get(v, (size_t)k);
        if (!json_is_number(e)) return perr(c, v, "expected an array of 4 numbers [w, x, y, z]");
        q[k] = json_number_value(e);
    }
    *out = quat_make(q[0], q[1], q[2], q[3]);
    return 0;
}

/* An optional member, NULL when absent. */
static json_t *member(json_t *obj, const char *key) { return json_object_get(obj, key); }

/* Readers for opt_member: read v into *out, or report and return -1. */
typedef int (*member_reader)(pctx *c, json_t *v, void *out);
static int read_number(pctx *c, json_t *v, void *out) { return get_number(c, v, out); }
static int read_string(pctx *c, json_t *v, void *out) { return get_string(c, v, out); }
static int read_count(pctx *c, json_t *v, void *out) { return get_count(c, v, out); }
static int read_vec3(pctx *c, json_t *v, void *out) { return get_vec3(c, v, out, NULL); }
static int read_quat(pctx *c, json_t *v, void *out) { return get_quat(c, v, out); }

/* Reads the optional member key of obj (errors name its path); records where
 * it was in *loc (may be NULL).  1 = read, 0 = absent, -1 = error. */
static int opt_member(pctx *c, json_t *obj, const char *key, member_reader read, void *out, ir_loc *loc)
{
    json_t *m = member(obj, key);
    if (!m) return 0;
    size_t mark = path_key(c, key);
    int rc = read(c, m, out);
    path_restore(c, mark);
    if (rc) return -1;
    if (loc) *loc = loc_of(c, m);
    return 1;
}

static int need_object(pctx *c, json_t *v)
{
    return json_is_object(v) ? 0 : perr(c, v, "expected an object");
}

/* ================================================================ motionc-ir reading */

static void parse_object_ref(pctx *c, json_t *v, ir_object_ref *r)
{
    if (need_object(c, v)) return;
    static const char *const allowed[] = {"id", "name", NULL};
    check_members(c, v, allowed);
    opt_member(c, v, "id", read_string, &r->id, NULL);
    opt_member(c, v, "name", read_string, &r->name, NULL);
}

static void parse_source(pctx *c, json_t *v, ir_source *s)
{
    if (need_object(c, v)) return;
    static const char *const allowed[] = {"file", "line", "column", "text", NULL};
    check_members(c, v, allowed);
    opt_member(c, v, "file", read_string, &s->file, NULL);
    opt_member(c, v, "line", read_count, &s->line, NULL);
    opt_member(c, v, "column", read_count, &s->col, NULL);
    opt_member(c, v, "text", read_string, &s->text, NULL);
}

static void parse_params(pctx *c, json_t *v, ir_params *p)
{
    if (need_object(c, v)) return;
    static const char *const allowed[] = {"duration_s", "turns",     "angle_deg", "distance_cm",
                                          "direction",  "look_at",   NULL};
    check_members(c, v, allowed);
    struct {
        const char *key;
        unsigned bit;
        double *value;
        ir_loc *loc;
    } numbers[] = {
        {"duration_s", IR_PARAM_DURATION, &p->duration_s, &p->duration_loc},
        {"turns", IR_PARAM_TURNS, &p->turns, &p->turns_loc},
        {"angle_deg", IR_PARAM_ANGLE, &p->angle_deg, &p->angle_loc},
        {"distance_cm", IR_PARAM_DISTANCE, &p->distance_cm, &p->distance_loc},
    };
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; i++)
        if (opt_member(c, v, numbers[i].key, read_number, numbers[i].value, numbers[i].loc) == 1)
            p->present |= numbers[i].bit;
    json_t *m;
    if ((m = member(v, "direction"))) {
        size_t mark = path_key(c, "direction");
        int side;
        if (get_enum(c, m, side_names + 1, 2, "left or right", &side) == 0) {
            p->direction = (ir_side)(side + 1);
            p->present |= IR_PARAM_DIRECTION;
            p->direction_loc = loc_of(c, m);
        }
        path_restore(c, mark);
    }
    if (opt_member(c, v, "look_at", read_vec3, &p->look_at, &p->look_at_loc) == 1) p->present |= IR_PARAM_LOOK_AT;
}

static void parse_trajectory_points(pctx *c, json_t *v, ir_trajectory *t)
{
    if (!json_is_array(v)) {
        perr(c, v, "expected an array of points");
        return;
    }
    t->points_loc = loc_of(c, v);
    size_t n = json_array_size(v);
    if (!n) return;
    if (!(t->points = calloc(n, sizeof *t->points))) {
        oom(c);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        size_t mark = path_index(c, i);
        if (get_point(c, json_array_get(v, i), 1, &t->points[t->npoints]) == 0) t->npoints++;
        path_restore(c, mark);
    }
}

static void parse_constraint(pctx *c, json_t *v, void *action)
{
    ir_action *a = action;
    if (need_object(c, v)) return;
    json_t *type = member(v, "type"), *joint = member(v, "joint"), *m;
    int kind;
    size_t mark;
    if (!type) {
        perr(c, v, "missing member \"type\" (trajectory or keyframe)");
        return;
    }
    mark = path_key(c, "type");
    static const char *const kinds[] = {"trajectory", "keyframe"};
    int bad = get_enum(c, type, kinds, 2, "trajectory or keyframe", &kind);
    path_restore(c, mark);
    if (bad) return;
    if (!joint) {
        perr(c, v, "missing member \"joint\"");
        return;
    }
    if (!json_is_string(joint)) {
        mark = path_key(c, "joint");
        perr(c, joint, "expected a string");
        path_restore(c, mark);
        return;
    }
    ir_constraint *k = kind == IR_TRAJECTORY ? ir_add_trajectory(a, json_string_value(joint), NULL, 0)
                                             : ir_add_keyframe(a, json_string_value(joint), NULL,
                                                               (ir_point){vec3_zero(), 0, {0, 0}});
    if (!k) {
        oom(c);
        return;
    }
    k->loc = loc_of(c, v);
    k->joint_loc = loc_of(c, joint);
    if (kind == IR_TRAJECTORY) {
        static const char *const allowed[] = {"type", "joint", "points", "end_facing_deg", NULL};
        check_members(c, v, allowed);
        if (!(m = member(v, "points"))) {
            perr(c, v, "missing member \"points\"");
        } else {
            mark = path_key(c, "points");
            parse_trajectory_points(c, m, &k->traj);
            path_restore(c, mark);
        }
        k->traj.has_end_facing =
            opt_member(c, v, "end_facing_deg", read_number, &k->traj.end_facing_deg, &k->traj.end_facing_loc) == 1;
        return;
    }
    static const char *const allowed[] = {"type",      "joint",  "label",    "position", "orientation",
                                          "direction", "time_s", "approach", NULL};
    check_members(c, v, allowed);
    ir_keyframe *key = &k->key;
    if (!opt_member(c, v, "label", read_string, &key->label, &key->label_loc))
        perr(c, v, "missing member \"label\"");
    if (!(m = member(v, "position"))) {
        perr(c, v, "keyframe constraint without \"position\"");
    } else {
        mark = path_key(c, "position");
        get_point(c, m, 1, &key->position);
        path_restore(c, mark);
    }
    key->has_orientation = opt_member(c, v, "orientation", read_quat, &key->orientation, &key->orientation_loc) == 1;
    key->has_direction = opt_member(c, v, "direction", read_vec3, &key->direction, &key->direction_loc) == 1;
    key->has_time = opt_member(c, v, "time_s", read_number, &key->time_s, &key->time_loc) == 1;
    key->has_approach = opt_member(c, v, "approach", read_vec3, &key->approach, &key->approach_loc) == 1;
}

static void parse_event(pctx *c, json_t *v, void *action)
{
    ir_action *a = action;
    if (need_object(c, v)) return;
    static const char *const allowed[] = {"event", "label", "joint", "object", NULL};
    check_members(c, v, allowed);
    json_t *kind = member(v, "event"), *label = member(v, "label"), *joint = member(v, "joint");
    json_t *object = member(v, "object");
    int k = -1, bad = 0;
    size_t mark;
    if (!kind) {
        bad = perr(c, v, "missing member \"event\" (attach or detach)");
    } else {
        mark = path_key(c, "event");
        bad |= get_enum(c, kind, event_names, 2, "attach or detach", &k);
        path_restore(c, mark);
    }
    const char *names[3] = {"label", "joint", "object"};
    json_t *values[3] = {label, joint, object};
    for (int i = 0; i < 3; i++) {
        if (!values[i]) {
            if (i < 2) bad = perr(c, v, "missing member \"%s\"", names[i]);
            continue;
        }
        if (!json_is_string(values[i])) {
            mark = path_key(c, names[i]);
            bad = perr(c, values[i], "expected a string");
            path_restore(c, mark);
        }
    }
    if (bad) return;
    ir_event *e = ir_add_event(a, (ir_event_kind)k, json_string_value(label), json_string_value(joint),
                               object ? json_string_value(object) : NULL);
    if (!e) {
        oom(c);
        return;
    }
    e->loc = loc_of(c, v);
    e->joint_loc = loc_of(c, joint);
}

/* Reads one array element into what ctx points at (an action or the plan). */
typedef void (*element_reader)(pctx *c, json_t *v, void *ctx);

/* Calls fn for every element of arr (errors name its index), or reports that
 * arr (NULL when absent) is not an array. */
static void each_item(pctx *c, json_t *arr, void *ctx, element_reader fn)
{
    if (!json_is_array(arr)) {
        perr(c, arr, "expected an array");
        return;
    }
    for (size_t i = 0; i < json_array_size(arr); i++) {
        size_t mark = path_index(c, i);
        fn(c, json_array_get(arr, i), ctx);
        path_restore(c, mark);
    }
}

/* Calls fn for every element of the array member key of obj (if present). */
static void each_element(pctx *c, json_t *obj, const char *key, void *ctx, element_reader fn)
{
    json_t *arr = member(obj, key);
    if (!arr) return;
    size_t mark = path_key(c, key);
    each_item(c, arr, ctx, fn);
    path_restore(c, mark);
}

static void parse_action(pctx *c, json_t *v, void *plan)
{
    ir_plan *p = plan;
    if (need_object(c, v)) return;
    json_t *kind = member(v, "action"), *m;
    if (!kind) {
        perr(c, v, "missing member \"action\"");
        return;
    }
    size_t mark = path_key(c, "action");
    int k = json_is_string(kind) ? ir_action_from_name(json_string_value(kind)) : -1;
    if (k < 0) {
        if (json_is_string(kind))
            perr(c, kind, "unknown action \"%s\" (expected walk, carry, pick, place, insert, screw, transfer, "
                          "look_at, sidestep, turn or wait)",
                 json_string_value(kind));
        else
            perr(c, kind, "expected a string");
    }
    path_restore(c, mark);
    if (k < 0) return;
    static const char *const allowed[] = {"action", "hand",   "source",      "object", "target",
                                          "tool",   "params", "constraints", "events", NULL};
    check_members(c, v, allowed);
    ir_action *a = ir_add_action(p, (ir_action_kind)k);
    if (!a) {
        oom(c);
        return;
    }
    a->loc = loc_of(c, v);
    if ((m = member(v, "hand"))) {
        mark = path_key(c, "hand");
        int h;
        if (get_enum(c, m, hand_names, 4, "none, left, right or both", &h) == 0) {
            a->hand = (ir_hand)h;
            a->hand_loc = loc_of(c, m);
        }
        path_restore(c, mark);
    }
    if ((m = member(v, "source"))) {
        mark = path_key(c, "source");
        parse_source(c, m, &a->source);
        path_restore(c, mark);
    }
    struct {
        const char *key;
        ir_object_ref *ref;
    } refs[] = {{"object", &a->object}, {"target", &a->target}, {"tool", &a->tool}};
    for (int i = 0; i < 3; i++)
        if ((m = member(v, refs[i].key))) {
            mark = path_key(c, refs[i].key);
            parse_object_ref(c, m, refs[i].ref);
            path_restore(c, mark);
        }
    if ((m = member(v, "params"))) {
        mark = path_key(c, "params");
        parse_params(c, m, &a->params);
        path_restore(c, mark);
    }
    each_element(c, v, "constraints", a, parse_constraint);
    each_element(c, v, "events", a, parse_event);
}

static void parse_start(pctx *c, json_t *v, ir_plan *p)
{
    if (need_object(c, v)) return;
    static const char *const allowed[] = {"position", "facing_deg", NULL};
    check_members(c, v, allowed);
    p->start_loc = loc_of(c, v);
    opt_member(c, v, "position", read_vec3, &p->start_position, NULL);
    opt_member(c, v, "facing_deg", read_number, &p->start_facing_deg, NULL);
}

/* A required string member with one allowed value. */
static int expect_string_member(pctx *c, json_t *root, const char *key, const char *value, const char *why)
{
    json_t *m = member(root, key);
    if (!m) return perr(c, root, "missing member \"%s\"", key);
    size_t mark = path_key(c, key);
    int rc = 0;
    if (!json_is_string(m) || strcmp(json_string_value(m), value) != 0)
        rc = perr(c, m, "expected \"%s\"%s", value, why);
    path_restore(c, mark);
    return rc;
}

static void parse_motionc(pctx *c, json_t *root, ir_plan *p)
{
    static const char *const allowed[] = {"format", "version", "units", "up", "start", "actions", NULL};
    check_members(c, root, allowed);
    expect_string_member(c, root, "format", IR_FORMAT_NAME, "");
    json_t *version = member(root, "version");
    if (!version) {
        perr(c, root, "missing member \"version\"");
    } else {
        size_t mark = path_key(c, "version");
        if (!json_is_integer(version))
            perr(c, version, "expected an integer");
        else if (json_integer_value(version) != IR_VERSION)
            perr(c, version, "unsupported IR version %lld (this motionc reads version %d)",
                 (long long)json_integer_value(version), IR_VERSION);
        path_restore(c, mark);
    }
    expect_string_member(c, root, "units", "cm", " (IR positions are centimetres)");
    expect_string_member(c, root, "up", "y", " (IR space is Y up)");
    if (c->errors) return; /* not an IR this reader understands: stop before the details */
    json_t *m;
    if ((m = member(root, "start"))) {
        size_t mark = path_key(c, "start");
        parse_start(c, m, p);
        path_restore(c, mark);
    }
    if (!member(root, "actions")) {
        perr(c, root, "missing member \"actions\"");
        return;
    }
    each_element(c, root, "actions", p, parse_action);
}

/* ================================================================ morphablegraphs reading */

/* CAD Z-up -> BVH Y-up: (x, y, z) -> (x, z, -y); the mask follows its axes. */
static ir_point cad_point(ir_point p)
{
    ir_point q = p;
    q.p = vec3_make(p.p.x, p.p.z, p.p.y != 0 ? -p.p.y : 0.0);
    q.mask = (p.mask & IR_AXIS_X) | ((p.mask & IR_AXIS_Z) ? IR_AXIS_Y : 0) | ((p.mask & IR_AXIS_Y) ? IR_AXIS_Z : 0);
    return q;
}

/* The same change of basis applied to a rotation (a proper rotation, so the
 * quaternion's vector part maps like a point). */
static quat cad_quat(quat q) { return quat_make(q.w, q.x, q.z, -q.y); }

typedef struct {
    const char *base;
    ir_action_kind kind;
} mg_action_name;

static const mg_action_name mg_actions[] = {
    {"walk", IR_WALK},         {"carry", IR_CARRY},       {"pick", IR_PICK},         {"place", IR_PLACE},
    {"insert", IR_INSERT},     {"screw", IR_SCREW},       {"transfer", IR_TRANSFER}, {"lookAround", IR_LOOK_AT},
    {"lookAt", IR_LOOK_AT},    {"sidestep", IR_SIDESTEP}, {"turn", IR_TURN},         {"wait", IR_WAIT},
};

/* "pickRight" -> pick, right; "sidestepLeft" -> sidestep, left side. */
static int mg_action(const char *name, ir_action_kind *kind, ir_hand *hand, ir_side *side)
{
    static const struct {
        const char *suffix;
        ir_hand hand;
        ir_side side;
    } suffixes[] = {{"Left", IR_HAND_LEFT, IR_SIDE_LEFT},
                    {"Right", IR_HAND_RIGHT, IR_SIDE_RIGHT},
                    {"Both", IR_HAND_BOTH, IR_SIDE_NONE},
                    {"", IR_HAND_NONE, IR_SIDE_NONE}};
    size_t n = strlen(name);
    for (size_t s = 0; s < sizeof suffixes / sizeof suffixes[0]; s++) {
        size_t sl = strlen(suffixes[s].suffix);
        if (n < sl || strcmp(name + n - sl, suffixes[s].suffix) != 0) continue;
        for (size_t a = 0; a < sizeof mg_actions / sizeof mg_actions[0]; a++) {
            if (strlen(mg_actions[a].base) != n - sl || strncasecmp(name, mg_actions[a].base, n - sl) != 0)
                continue;
            *kind = mg_actions[a].kind;
            int directional = *kind == IR_SIDESTEP || *kind == IR_TURN;
            *hand = directional ? IR_HAND_NONE : suffixes[s].hand;
            *side = directional ? suffixes[s].side : IR_SIDE_NONE;
            return 0;
        }
    }
    return -1;
}

/* morphablegraphs orientations: 4 numbers = quaternion [w, x, y, z]; 3 numbers
 * = Euler degrees about x, y, z, R = Rz·Ry·Rx; all null = none.  CAD frame.
 * Returns 1 when an orientation was read, 0 when none, -1 on error. */
static int mg_orientation(pctx *c, json_t *v, quat *out)
{
    if (!json_is_array(v) || (json_array_size(v) != 3 && json_array_size(v) != 4))
        return perr(c, v, "expected an array of 3 Euler angles or a quaternion [w, x, y, z]");
    size_t n = json_array_size(v), nulls = 0;
    double e[4] = {0};
    for (size_t k = 0; k < n; k++) {
        json_t *x = json_array_get(v, k);
        if (json_is_null(x))
            nulls++;
        else if (json_is_number(x))
            e[k] = json_number_value(x);
        else
            return perr(c, v, "expected an array of 3 Euler angles or a quaternion [w, x, y, z]");
    }
    if (nulls == n) return 0;
    if (nulls) {
        pwarn(c, v, "partially constrained orientation ignored");
        return 0;
    }
    quat q = n == 4 ? quat_make(e[0], e[1], e[2], e[3])
                    : quat_from_euler(vec3_make(e[0] * GEOM_DEG, e[1] * GEOM_DEG, e[2] * GEOM_DEG), EULER_ZYX);
    *out = cad_quat(q);
    return 1;
}

/* The facing (degrees about BVH +Y) of a CAD orientation: its rotation about CAD z. */
static int mg_facing(pctx *c, json_t *v, double *facing)
{
    if (!json_is_array(v) || json_array_size(v) != 3) return 0;
    json_t *rz = json_array_get(v, 2);
    if (json_is_null(rz)) return 0;
    if (!json_is_number(rz)) return perr(c, v, "expected an array of 3 Euler angles");
    *facing = json_number_value(rz);
    return 1;
}

static void mg_trajectory(pctx *c, json_t *arr, const char *joint, json_t *joint_value, ir_action *a)
{
    if (!json_is_array(arr)) {
        perr(c, arr, "expected an array");
        return;
    }
    if (!json_array_size(arr)) return; /* morphablegraphs writes empty lists for "no path" */
    ir_constraint *k = ir_add_trajectory(a, joint, NULL, 0);
    if (!k || !(k->traj.points = calloc(json_array_size(arr), sizeof *k->traj.points))) {
        oom(c);
        return;
    }
    k->loc = loc_of(c, arr);
    k->joint_loc = loc_of(c, joint_value);
    k->traj.points_loc = loc_of(c, arr);
    for (size_t i = 0; i < json_array_size(arr); i++) {
        size_t mark = path_index(c, i);
        json_t *item = json_array_get(arr, i), *pos = json_is_object(item) ? member(item, "position") : NULL;
        if (!json_is_object(item)) {
            perr(c, item, "expected an object");
        } else if (!pos) {
            perr(c, item, "missing member \"position\"");
        } else {
            size_t m2 = path_key(c, "position");
            ir_point p;
            if (get_point(c, pos, 1, &p) == 0) k->traj.points[k->traj.npoints++] = cad_point(p);
            path_restore(c, m2);
            json_t *o = member(item, "orientation");
            if (o && i + 1 == json_array_size(arr)) {
                m2 = path_key(c, "orientation");
                if (mg_facing(c, o, &k->traj.end_facing_deg) == 1) {
                    k->traj.has_end_facing = 1;
                    k->traj.end_facing_loc = loc_of(c, o);
                }
                path_restore(c, m2);
            }
        }
        path_restore(c, mark);
    }
}

static void mg_keyframes(pctx *c, json_t *arr, const char *joint, json_t *joint_value, ir_action *a)
{
    if (!json_is_array(arr)) {
        perr(c, arr, "expected an array");
        return;
    }
    for (size_t i = 0; i < json_array_size(arr); i++) {
        size_t mark = path_index(c, i);
        json_t *item = json_array_get(arr, i);
        if (need_object(c, item)) {
            path_restore(c, mark);
            continue;
        }
        json_t *sem = member(item, "semanticAnnotation");
        json_t *label = json_is_object(sem) ? member(sem, "keyframeLabel") : NULL;
        json_t *pos = member(item, "position"), *m;
        if (!json_is_string(label)) {
            perr(c, label ? label : item, "expected a string semanticAnnotation.keyframeLabel");
        } else if (!pos) {
            perr(c, item, "keyframe constraint without \"position\"");
        } else {
            ir_constraint *k = ir_add_keyframe(a, joint, json_string_value(label), (ir_point){vec3_zero(), 0, {0, 0}});
            if (!k) {
                oom(c);
                path_restore(c, mark);
                return;
            }
            k->loc = loc_of(c, item);
            k->joint_loc = loc_of(c, joint_value);
            k->key.label_loc = loc_of(c, label);
            size_t m2 = path_key(c, "position");
            ir_point p;
            if (get_point(c, pos, 1, &p) == 0) k->key.position = cad_point(p);
            path_restore(c, m2);
            if ((m = member(item, "orientation"))) {
                m2 = path_key(c, "orientation");
                if (mg_orientation(c, m, &k->key.orientation) == 1) {
                    k->key.has_orientation = 1;
                    k->key.orientation_loc = loc_of(c, m);
                }
                path_restore(c, m2);
            }
            k->key.has_time = opt_member(c, item, "time", read_number, &k->key.time_s, &k->key.time_loc) == 1;
        }
        path_restore(c, mark);
    }
}

static void mg_constraint(pctx *c, json_t *v, void *action)
{
    ir_action *a = action;
    if (need_object(c, v)) return;
    json_t *joint = member(v, "joint"), *m;
    if (!json_is_string(joint)) {
        size_t mark = path_key(c, "joint");
        perr(c, joint ? joint : v, joint ? "expected a string" : "missing");
        path_restore(c, mark);
        return;
    }
    const char *name = json_string_value(joint);
    if ((m = member(v, "trajectoryConstraints"))) {
        size_t mark = path_key(c, "trajectoryConstraints");
        mg_trajectory(c, m, name, joint, a);
        path_restore(c, mark);
    }
    if ((m = member(v, "keyframeConstraints"))) {
        size_t mark = path_key(c, "keyframeConstraints");
        mg_keyframes(c, m, name, joint, a);
        path_restore(c, mark);
    }
}

/* An annotation's events: they share its keyframe label. */
typedef struct {
    const char *label;
    ir_action *action;
} mg_labelled;

static void mg_event(pctx *c, json_t *v, void *ctx)
{
    const char *label = ((const mg_labelled *)ctx)->label;
    ir_action *a = ((const mg_labelled *)ctx)->action;
    if (need_object(c, v)) return;
    json_t *name = member(v, "event"), *params = member(v, "parameters");
    int kind = json_is_string(name) ? name_index(json_string_value(name), event_names, 2) : -1;
    if (kind < 0) {
        pwarn(c, v, "event ignored (motionc knows attach and detach)");
        return;
    }
    json_t *joint = json_is_object(params) ? member(params, "joint") : NULL;
    json_t *target = json_is_object(params) ? member(params, "target") : NULL;
    if (target && !json_is_string(target)) {
        size_t mark = path_key(c, "parameters.target");
        perr(c, target, "expected a string");
        path_restore(c, mark);
        return;
    }
    /* the joint is a name or, for two-hand events, a list of names */
    size_t njoints = json_is_array(joint) ? json_array_size(joint) : 1;
    for (size_t i = 0; i < njoints; i++) {
        json_t *j = json_is_array(joint) ? json_array_get(joint, i) : joint;
        if (!json_is_string(j)) {
            size_t mark = path_key(c, "parameters.joint");
            perr(c, j ? j : v, "expected a joint name or a list of joint names");
            path_restore(c, mark);
            return;
        }
        const char *obj = target ? json_string_value(target) : NULL;
        ir_event *e = ir_add_event(a, (ir_event_kind)kind, label, json_string_value(j), obj);
        if (!e) {
            oom(c);
            return;
        }
        e->loc = loc_of(c, v);
        e->joint_loc = loc_of(c, j);
        if (obj && !a->object.id && set_str(&a->object.id, obj)) oom(c);
    }
}

static void mg_annotation(pctx *c, json_t *v, void *action)
{
    ir_action *a = action;
    if (need_object(c, v)) return;
    json_t *label = member(v, "keyframe");
    if (!json_is_string(label)) {
        size_t mark = path_key(c, "keyframe");
        perr(c, label ? label : v, label ? "expected a string" : "missing");
        path_restore(c, mark);
        return;
    }
    mg_labelled events = {json_string_value(label), a};
    each_element(c, v, "annotations", &events, mg_event);
}

static void mg_elementary_action(pctx *c, json_t *v, void *plan)
{
    ir_plan *p = plan;
    if (need_object(c, v)) return;
    json_t *name = member(v, "action");
    ir_action_kind kind;
    ir_hand hand;
    ir_side side;
    size_t mark = path_key(c, "action");
    if (!json_is_string(name)) {
        perr(c, name ? name : v, name ? "expected a string" : "missing");
        path_restore(c, mark);
        return;
    }
    if (mg_action(json_string_value(name), &kind, &hand, &side)) {
        perr(c, name, "unknown morphablegraphs action \"%s\"", json_string_value(name));
        path_restore(c, mark);
        return;
    }
    path_restore(c, mark);
    ir_action *a = ir_add_action(p, kind);
    if (!a) {
        oom(c);
        return;
    }
    a->loc = loc_of(c, v);
    a->hand = hand;
    a->hand_loc = loc_of(c, name);
    if (side != IR_SIDE_NONE && kind == IR_SIDESTEP) {
        a->params.present |= IR_PARAM_DIRECTION;
        a->params.direction = side;
        a->params.direction_loc = loc_of(c, name);
    }
    each_element(c, v, "constraints", a, mg_constraint);
    each_element(c, v, "keyframeAnnotations", a, mg_annotation);
    if (kind == IR_TURN && side != IR_SIDE_NONE) {
        int has_facing = 0;
        for (size_t i = 0; i < a->nconstraints; i++)
            has_facing |= a->constraints[i].kind == IR_TRAJECTORY && a->constraints[i].traj.has_end_facing;
        if (!has_facing) { /* turnLeft / turnRight without a target facing: a quarter turn */
            a->params.present |= IR_PARAM_ANGLE;
            a->params.angle_deg = side == IR_SIDE_LEFT ? 90 : -90;
            a->params.angle_loc = loc_of(c, name);
        }
    }
}

static void parse_mg(pctx *c, json_t *root, ir_plan *p)
{
    json_t *start = member(root, "startPose"), *m;
    if (start) {
        size_t mark = path_key(c, "startPose");
        if (need_object(c, start) == 0) {
            p->start_loc = loc_of(c, start);
            if ((m = member(start, "position"))) {
                size_t m2 = path_key(c, "position");
                ir_point pt;
                if (get_point(c, m, 1, &pt) == 0) {
                    pt = cad_point(pt);
                    p->start_position = vec3_make(pt.p.x, 0, pt.p.z); /* the floor point under the hips */
                }
                path_restore(c, m2);
            }
            if ((m = member(start, "orientation"))) {
                size_t m2 = path_key(c, "orientation");
                mg_facing(c, m, &p->start_facing_deg);
                path_restore(c, m2);
            }
        }
        path_restore(c, mark);
    }
    size_t mark = path_key(c, "elementaryActions");
    each_item(c, member(root, "elementaryActions"), p, mg_elementary_action);
    path_restore(c, mark);
}

/* ================================================================ ir_parse */

/* jansson reports the column of a token's last character; point at its first. */
static int syntax_error_column(const json_error_t *e)
{
    const char *near = strstr(e->text, "near '");
    if (!near || e->column <= 0) return e->column;
    near += 6;
    const char *end = strrchr(near, '\'');
    if (!end || end <= near) return e->column;
    int chars = 0;
    for (const char *q = near; q < end; q++) chars += ((unsigned char)*q & 0xC0) != 0x80;
    int col = e->column - chars + 1;
    return col >= 1 ? col : e->column;
}

int ir_parse(const char *name, const char *text, size_t len, ir_plan *out, diag_sink *d)
{
    ir_plan_init(out, name);
    json_error_t jerr;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
    if (!root) {
        int rc = diag_error(d, name, jerr.line > 0 ? jerr.line : 0, jerr.line > 0 ? syntax_error_column(&jerr) : 0,
                            "invalid JSON: %s", jerr.text);
        ir_free(out);
        return rc;
    }
    pctx c = {.file = name, .d = d};
    text_scan scan = {text, len, 0, 1, 1, &c.locs};
    scan_value(&scan, root);
    if (!json_is_object(root)) {
        perr(&c, root, "expected an object (a motionc-ir plan or morphablegraphs input)");
    } else if (member(root, "elementaryActions")) {
        out->origin = IR_FROM_MORPHABLEGRAPHS;
        parse_mg(&c, root, out);
    } else if (member(root, "format")) {
        out->origin = IR_FROM_MOTIONC;
        c.strict = 1;
        parse_motionc(&c, root, out);
    } else {
        perr(&c, root, "not an IR file: no \"format\": \"%s\" member (nor morphablegraphs' \"elementaryActions\")",
             IR_FORMAT_NAME);
    }
    free(c.locs.slots);
    json_decref(root);
    if (c.errors || ir_validate(out, d)) {
        ir_free(out);
        return -1;
    }
    return 0;
}

int ir_read_file(const char *path, ir_plan *out, diag_sink *d)
{
    char *text;
    size_t len;
    if (file_read_all(path, IR_MAX_FILE_BYTES, &text, &len, d)) {
        ir_plan_init(out, NULL);
        return -1;
    }
    int rc = ir_parse(path, text, len, out, d);
    free(text);
    return rc;
}

/* ================================================================ validation */

typedef struct {
    const ir_plan *plan;
    const ir_action *action;
    diag_sink *d;
    int errors;
} vctx;

/* Error at loc (or, for plans built in code, at the action's instruction). */
static void verr(vctx *v, ir_loc loc, const char *path, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static void verr(vctx *v, ir_loc loc, const char *path, const char *fmt, ...)
{
    const char *file = v->plan->name;
    if (loc.line == 0 && v->action && v->action->source.line > 0) {
        loc = (ir_loc){v->action->source.line, v->action->source.col};
        if (v->action->source.file) file = v->action->source.file;
    }
    va_list ap;
    va_start(ap, fmt);
    report(v->d, DIAG_ERROR, file, loc, path, fmt, ap);
    va_end(ap);
    v->errors++;
}

static ir_loc pick_loc(ir_loc a, ir_loc b) { return a.line ? a : b; }

static int finite_in_range(double x) { return isfinite(x) && fabs(x) <= IR_MAX_MAGNITUDE; }

static int vec3_ok(vec3 p, unsigned mask)
{
    for (int k = 0; k < 3; k++)
        if ((mask & (1u << k)) && !finite_in_range(vec3_get(p, k))) return 0;
    return 1;
}

static const char *number_problem(double x)
{
    return isnan(x) ? "is NaN" : isinf(x) ? "is infinite" : "is out of range (more than 1e6)";
}

/* Checks a number; "what" names it in the message. */
static void check_number(vctx *v, double x, ir_loc loc, const char *path)
{
    if (!finite_in_range(x)) verr(v, loc, path, "%s", number_problem(x));
}

static void check_vector(vctx *v, vec3 p, unsigned mask, ir_loc loc, const char *path, int unit)
{
    if (!vec3_ok(p, mask)) {
        verr(v, loc, path, "component is NaN, infinite or out of range");
        return;
    }
    if (unit && vec3_len(p) < 1e-9) verr(v, loc, path, "must be a nonzero vector");
}

static int label_rank(const char *label)
{
    if (!label) return -1;
    if (strcmp(label, IR_LABEL_START_CONTACT) == 0) return 0;
    if (strcmp(label, IR_LABEL_CONTACT) == 0) return 1;
    if (strcmp(label, IR_LABEL_END_CONTACT) == 0) return 2;
    return -1;
}

static int same_constraint_joint(const ir_constraint *a, const ir_constraint *b)
{
    if (a->joint_index >= 0 && b->joint_index >= 0) return a->joint_index == b->joint_index;
    return a->joint && b->joint && same_joint_name(a->joint, b->joint);
}

static int hand_required(ir_action_kind k)
{
    return k == IR_PICK || k == IR_PLACE || k == IR_INSERT || k == IR_SCREW || k == IR_CARRY || k == IR_TRANSFER;
}

static void validate_params(vctx *v, const ir_action *a, const char *ap)
{
    const ir_params *p = &a->params;
    char path[600];
    static const struct {
        unsigned bit;
        const char *key;
        int kinds; /* bit mask of the action kinds that use it; 0 = all */
    } uses[] = {
        {IR_PARAM_DURATION, "duration_s", 0},
        {IR_PARAM_TURNS, "turns", 1 << IR_SCREW},
        {IR_PARAM_ANGLE, "angle_deg", 1 << IR_TURN},
        {IR_PARAM_DISTANCE, "distance_cm", 1 << IR_SIDESTEP},
        {IR_PARAM_DIRECTION, "direction", 1 << IR_SIDESTEP},
        {IR_PARAM_LOOK_AT, "look_at", 1 << IR_LOOK_AT},
    };
    const ir_loc locs[] = {p->duration_loc, p->turns_loc,     p->angle_loc,
                           p->distance_loc, p->direction_loc, p->look_at_loc};
    for (size_t i = 0; i < sizeof uses / sizeof uses[0]; i++) {
        if (!(p->present & uses[i].bit) || !uses[i].kinds || (uses[i].kinds & (1 << a->kind))) continue;
        snprintf(path, sizeof path, "%s.params.%s", ap, uses[i].key);
        verr(v, pick_loc(locs[i], a->loc), path, "not a parameter of %s", ir_action_name(a->kind));
    }
    if (p->present & IR_PARAM_DURATION) {
        snprintf(path, sizeof path, "%s.params.duration_s", ap);
        if (!finite_in_range(p->duration_s))
            verr(v, p->duration_loc, path, "%s", number_problem(p->duration_s));
        else if (p->duration_s < 0)
            verr(v, p->duration_loc, path, "negative duration %g s", p->duration_s);
    }
    if (p->present & IR_PARAM_TURNS) {
        snprintf(path, sizeof path, "%s.params.turns", ap);
        if (!finite_in_range(p->turns))
            verr(v, p->turns_loc, path, "%s", number_problem(p->turns));
        else if (p->turns <= 0)
            verr(v, p->turns_loc, path, "the number of turns must be positive (got %g)", p->turns);
    }
    if (p->present & IR_PARAM_ANGLE) {
        snprintf(path, sizeof path, "%s.params.angle_deg", ap);
        check_number(v, p->angle_deg, p->angle_loc, path);
    }
    if (p->present & IR_PARAM_DISTANCE) {
        snprintf(path, sizeof path, "%s.params.distance_cm", ap);
        if (!finite_in_range(p->distance_cm))
            verr(v, p->distance_loc, path, "%s", number_problem(p->distance_cm));
        else if (p->distance_cm <= 0)
            verr(v, p->distance_loc, path, "the distance must be positive (got %g cm)", p->distance_cm);
    }
    if (p->present & IR_PARAM_LOOK_AT) {
        snprintf(path, sizeof path, "%s.params.look_at", ap);
        check_vector(v, p->look_at, IR_AXIS_ALL, p->look_at_loc, path, 0);
    }
    if ((p->present & IR_PARAM_DIRECTION) && p->direction != IR_SIDE_LEFT && p->direction != IR_SIDE_RIGHT) {
        snprintf(path, sizeof path, "%s.params.direction", ap);
        verr(v, p->direction_loc, path, "expected left or right");
    }
}

static void validate_trajectory(vctx *v, const ir_constraint *c, const char *cp)
{
    char path[700];
    const ir_trajectory *t = &c->traj;
    if (!t->npoints) {
        snprintf(path, sizeof path, "%s.points", cp);
        verr(v, pick_loc(t->points_loc, c->loc), path, "empty trajectory (at least one point is needed)");
    }
    for (size_t i = 0; i < t->npoints; i++) {
        snprintf(path, sizeof path, "%s.points[%zu]", cp, i);
        ir_loc loc = pick_loc(t->points[i].loc, t->points_loc);
        if (!(t->points[i].mask & IR_AXIS_ALL))
            verr(v, loc, path, "point constrains no axis");
        else
            check_vector(v, t->points[i].p, t->points[i].mask, loc, path, 0);
    }
    if (t->has_end_facing) {
        snprintf(path, sizeof path, "%s.end_facing_deg", cp);
        check_number(v, t->end_facing_deg, t->end_facing_loc, path);
    }
}

static void validate_keyframe(vctx *v, const ir_constraint *c, const char *cp)
{
    char path[700];
    const ir_keyframe *k = &c->key;
    if (!k->label || !*k->label) {
        snprintf(path, sizeof path, "%s.label", cp);
        verr(v, pick_loc(k->label_loc, c->loc), path, "keyframe constraint needs a label (e.g. \"contact\")");
    }
    snprintf(path, sizeof path, "%s.position", cp);
    if (!(k->position.mask & IR_AXIS_ALL))
        verr(v, pick_loc(k->position.loc, c->loc), path, "keyframe constraint without a position");
    else
        check_vector(v, k->position.p, k->position.mask, k->position.loc, path, 0);
    if (k->has_orientation) {
        snprintf(path, sizeof path, "%s.orientation", cp);
        quat q = k->orientation;
        double norm = sqrt(quat_dot(q, q));
        if (!isfinite(norm))
            verr(v, k->orientation_loc, path, "component is NaN or infinite");
        else if (fabs(norm - 1) > IR_UNIT_TOLERANCE)
            verr(v, k->orientation_loc, path, "not a unit quaternion (norm %g)", norm);
    }
    if (k->has_direction) {
        snprintf(path, sizeof path, "%s.direction", cp);
        check_vector(v, k->direction, IR_AXIS_ALL, k->direction_loc, path, 1);
        if (k->has_orientation)
            verr(v, k->direction_loc, path, "contradicts the orientation given too (give one of them)");
    }
    if (k->has_approach) {
        snprintf(path, sizeof path, "%s.approach", cp);
        check_vector(v, k->approach, IR_AXIS_ALL, k->approach_loc, path, 1);
    }
    if (k->has_time) {
        snprintf(path, sizeof path, "%s.time_s", cp);
        if (!finite_in_range(k->time_s))
            verr(v, k->time_loc, path, "%s", number_problem(k->time_s));
        else if (k->time_s < 0)
            verr(v, k->time_loc, path, "negative time %g s", k->time_s);
    }
}

/* Pairs of constraints in one action that cannot both hold. */
static void validate_consistency(vctx *v, const ir_action *a, const char *ap)
{
    char path[700];
    for (size_t j = 0; j < a->nconstraints; j++) {
        const ir_constraint *cj = &a->constraints[j];
        for (size_t i = 0; i < j; i++) {
            const ir_constraint *ci = &a->constraints[i];
            if (ci->kind != cj->kind || !same_constraint_joint(ci, cj)) continue;
            if (cj->kind == IR_TRAJECTORY) {
                snprintf(path, sizeof path, "%s.constraints[%zu]", ap, j);
                verr(v, cj->loc, path, "second trajectory for joint %s (first: constraints[%zu])", cj->joint, i);
                continue;
            }
            const ir_keyframe *ki = &ci->key, *kj = &cj->key;
            if (!ki->label || !kj->label || strcmp(ki->label, kj->label) != 0) continue;
            unsigned common = ki->position.mask & kj->position.mask;
            double dist2 = 0;
            for (int k = 0; k < 3; k++)
                if (common & (1u << k)) {
                    double dd = vec3_get(ki->position.p, k) - vec3_get(kj->position.p, k);
                    dist2 += dd * dd;
                }
            if (sqrt(dist2) > IR_SAME_POSITION_CM) {
                snprintf(path, sizeof path, "%s.constraints[%zu].position", ap, j);
                verr(v, pick_loc(kj->position.loc, cj->loc), path,
                     "contradicts constraints[%zu]: joint %s at \"%s\" %.1f cm apart", i, cj->joint, kj->label,
                     sqrt(dist2));
            }
            if (ki->has_time && kj->has_time && ki->time_s != kj->time_s) {
                snprintf(path, sizeof path, "%s.constraints[%zu].time_s", ap, j);
                verr(v, kj->time_loc, path, "contradicts constraints[%zu]: joint %s at \"%s\" at %g s and %g s", i,
                     cj->joint, kj->label, ki->time_s, kj->time_s);
            }
            if (ki->has_orientation && kj->has_orientation &&
                quat_angle_between(ki->orientation, kj->orientation) > 1e-6) {
                snprintf(path, sizeof path, "%s.constraints[%zu].orientation", ap, j);
                verr(v, kj->orientation_loc, path, "contradicts constraints[%zu]: two orientations of %s at \"%s\"",
                     i, cj->joint, kj->label);
            }
        }
    }
    /* keyframe times follow the label order start_contact < contact < end_contact */
    for (size_t j = 0; j < a->nconstraints; j++) {
        const ir_constraint *cj = &a->constraints[j];
        int rj = cj->kind == IR_KEYFRAME && cj->key.has_time ? label_rank(cj->key.label) : -1;
        if (rj < 0) continue;
        for (size_t i = 0; i < a->nconstraints; i++) {
            const ir_constraint *ci = &a->constraints[i];
            int ri = ci->kind == IR_KEYFRAME && ci->key.has_time ? label_rank(ci->key.label) : -1;
            if (ri < 0 || ri >= rj || ci->key.time_s <= cj->key.time_s) continue;
            snprintf(path, sizeof path, "%s.constraints[%zu].time_s", ap, j);
            verr(v, cj->key.time_loc, path, "\"%s\" at %g s is before \"%s\" at %g s (constraints[%zu])",
                 cj->key.label, cj->key.time_s, ci->key.label, ci->key.time_s, i);
            break;
        }
    }
}

static int label_known(const ir_action *a, const char *label)
{
    if (label_rank(label) >= 0) return 1;
    for (size_t i = 0; i < a->nconstraints; i++)
        if (a->constraints[i].kind == IR_KEYFRAME && a->constraints[i].key.label &&
            strcmp(a->constraints[i].key.label, label) == 0)
            return 1;
    return 0;
}

static void validate_events(vctx *v, const ir_action *a, const char *ap)
{
    char path[700];
    for (size_t i = 0; i < a->nevents; i++) {
        const ir_event *e = &a->events[i];
        if ((unsigned)e->kind > IR_EVENT_DETACH) {
            snprintf(path, sizeof path, "%s.events[%zu].event", ap, i);
            verr(v, e->loc, path, "unknown event kind %d", (int)e->kind);
        }
        if (!e->joint || !*e->joint) {
            snprintf(path, sizeof path, "%s.events[%zu].joint", ap, i);
            verr(v, e->loc, path, "event without a joint");
        }
        if (!e->label || !label_known(a, e->label)) {
            snprintf(path, sizeof path, "%s.events[%zu].label", ap, i);
            verr(v, e->loc, path, "\"%s\" is neither a standard label nor a keyframe label of this action",
                 e->label ? e->label : "");
        }
        if (e->kind == IR_EVENT_ATTACH && (!e->object || !*e->object)) {
            snprintf(path, sizeof path, "%s.events[%zu]", ap, i);
            verr(v, e->loc, path, "attach without an object");
        }
    }
}

/* Action-level requirements: hands and the constraints or parameters each kind needs. */
static void validate_requirements(vctx *v, const ir_action *a, const char *ap)
{
    char path[600];
    size_t ntraj = 0, nkey = 0;
    int end_facing = 0;
    for (size_t i = 0; i < a->nconstraints; i++) {
        if (a->constraints[i].kind == IR_TRAJECTORY) {
            ntraj++;
            end_facing |= a->constraints[i].traj.has_end_facing;
        } else {
            nkey++;
        }
    }
    const char *kind = ir_action_name(a->kind);
    snprintf(path, sizeof path, "%s.hand", ap);
    if ((unsigned)a->hand > IR_HAND_BOTH)
        verr(v, pick_loc(a->hand_loc, a->loc), path, "unknown hand %d", (int)a->hand);
    else if (hand_required(a->kind) && a->hand == IR_HAND_NONE)
        verr(v, pick_loc(a->hand_loc, a->loc), path, "%s needs a hand (left, right or both)", kind);
    else if (a->kind == IR_TRANSFER && a->hand == IR_HAND_BOTH)
        verr(v, pick_loc(a->hand_loc, a->loc), path, "transfer needs the receiving hand (left or right)");
    const ir_params *p = &a->params;
    switch (a->kind) {
    case IR_WALK:
    case IR_CARRY:
        if (!ntraj) verr(v, a->loc, ap, "%s needs a trajectory constraint (the hips' path)", kind);
        break;
    case IR_PICK:
    case IR_PLACE:
    case IR_INSERT:
    case IR_SCREW:
        if (!nkey) verr(v, a->loc, ap, "%s needs a keyframe constraint (the hand's target)", kind);
        break;
    case IR_TURN:
        if (!(p->present & IR_PARAM_ANGLE) && !end_facing)
            verr(v, a->loc, ap, "turn needs params.angle_deg or a trajectory with end_facing_deg");
        break;
    case IR_SIDESTEP:
        if (!(p->present & IR_PARAM_DISTANCE) && !ntraj)
            verr(v, a->loc, ap, "sidestep needs params.distance_cm or a trajectory");
        else if ((p->present & IR_PARAM_DISTANCE) && !(p->present & IR_PARAM_DIRECTION))
            verr(v, pick_loc(p->distance_loc, a->loc), ap, "sidestep needs params.direction (left or right)");
        break;
    case IR_WAIT:
        if (!(p->present & IR_PARAM_DURATION)) verr(v, a->loc, ap, "wait needs params.duration_s");
        break;
    case IR_LOOK_AT:
        if (!(p->present & IR_PARAM_LOOK_AT) && !nkey)
            verr(v, a->loc, ap, "look_at needs params.look_at or a keyframe constraint");
        break;
    default:
        break;
    }
}

int ir_validate(const ir_plan *p, diag_sink *d)
{
    vctx v = {p, NULL, d, 0};
    char ap[64], cp[600];
    if (!vec3_ok(p->start_position, IR_AXIS_ALL))
        verr(&v, p->start_loc, "start.position", "component is NaN, infinite or out of range");
    check_number(&v, p->start_facing_deg, p->start_loc, "start.facing_deg");
    for (size_t i = 0; i < p->nactions; i++) {
        const ir_action *a = &p->actions[i];
        v.action = a;
        snprintf(ap, sizeof ap, "actions[%zu]", i);
        if ((unsigned)a->kind >= IR_ACTION_KIND_COUNT) {
            verr(&v, a->loc, ap, "unknown action kind %d", (int)a->kind);
            continue;
        }
        validate_requirements(&v, a, ap);
        validate_params(&v, a, ap);
        for (size_t j = 0; j < a->nconstraints; j++) {
            const ir_constraint *c = &a->constraints[j];
            snprintf(cp, sizeof cp, "%s.constraints[%zu]", ap, j);
            if (!c->joint || !*c->joint) {
                char jp[700];
                snprintf(jp, sizeof jp, "%s.joint", cp);
                verr(&v, pick_loc(c->joint_loc, c->loc), jp, "constraint without a joint");
            }
            if (c->kind == IR_TRAJECTORY)
                validate_trajectory(&v, c, cp);
            else if (c->kind == IR_KEYFRAME)
                validate_keyframe(&v, c, cp);
            else
                verr(&v, c->loc, cp, "unknown constraint kind %d", (int)c->kind);
        }
        validate_consistency(&v, a, ap);
        validate_events(&v, a, ap);
    }
    return v.errors ? -1 : 0;
}

/* ================================================================ joints */

int ir_resolve_joints(ir_plan *p, const skeleton *s, diag_sink *d)
{
    vctx v = {p, NULL, d, 0};
    char path[128];
    for (size_t i = 0; i < p->nactions; i++) {
        ir_action *a = &p->actions[i];
        v.action = a;
        for (size_t j = 0; j < a->nconstraints; j++) {
            ir_constraint *c = &a->constraints[j];
            c->joint_index = c->joint ? ir_joint_lookup(s, c->joint) : -1;
            if (c->joint_index < 0) {
                snprintf(path, sizeof path, "actions[%zu].constraints[%zu].joint", i, j);
                verr(&v, pick_loc(c->joint_loc, c->loc), path, "joint \"%s\" is not in the skeleton",
                     c->joint ? c->joint : "");
            }
        }
        for (size_t j = 0; j < a->nevents; j++) {
            ir_event *e = &a->events[j];
            e->joint_index = e->joint ? ir_joint_lookup(s, e->joint) : -1;
            if (e->joint_index < 0) {
                snprintf(path, sizeof path, "actions[%zu].events[%zu].joint", i, j);
                verr(&v, pick_loc(e->joint_loc, e->loc), path, "joint \"%s\" is not in the skeleton",
                     e->joint ? e->joint : "");
            }
        }
    }
    return v.errors ? -1 : 0;
}

/* ================================================================ writing */

/* Numbers rounded to 1e-6, trailing zeros dropped, no negative zero. */
static void put_number(FILE *out, double x)
{
    if (!isfinite(x)) {
        fputs("null", out); /* only reachable for plans that fail ir_validate */
        return;
    }
    char buf[64];
    snprintf(buf, sizeof buf, "%.6f", x);
    char *dot = strchr(buf, '.');
    if (dot) {
        char *end = buf + strlen(buf) - 1;
        while (end > dot && *end == '0') *end-- = 0;
        if (end == dot) *end = 0;
    }
    fputs(strcmp(buf, "-0") == 0 ? "0" : buf, out);
}

static void put_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (const unsigned char *q = (const unsigned char *)s; *q; q++) {
        if (*q == '"' || *q == '\\')
            fprintf(out, "\\%c", *q);
        else if (*q == '\n')
            fputs("\\n", out);
        else if (*q == '\t')
            fputs("\\t", out);
        else if (*q < 0x20)
            fprintf(out, "\\u%04x", *q);
        else
            fputc(*q, out);
    }
    fputc('"', out);
}

static void put_point(FILE *out, const ir_point *p)
{
    fputc('[', out);
    for (int k = 0; k < 3; k++) {
        if (k) fputs(", ", out);
        if (p->mask & (1u << k))
            put_number(out, vec3_get(p->p, k));
        else
            fputs("null", out);
    }
    fputc(']', out);
}

static void put_vec3(FILE *out, vec3 v)
{
    ir_point p = ir_point_xyz(v);
    put_point(out, &p);
}

/* Writes `"key": ` after the separator a member list needs. */
static void put_key(FILE *out, int *first, const char *key)
{
    fputs(*first ? "" : ", ", out);
    *first = 0;
    put_string(out, key);
    fputs(": ", out);
}

static void put_object_ref(FILE *out, const char *indent, const char *key, const ir_object_ref *r)
{
    if (!r->id && !r->name) return;
    fprintf(out, ",\n%s\"%s\": {", indent, key);
    int first = 1;
    if (r->id) {
        put_key(out, &first, "id");
        put_string(out, r->id);
    }
    if (r->name) {
        put_key(out, &first, "name");
        put_string(out, r->name);
    }
    fputc('}', out);
}

static void put_source(FILE *out, const ir_source *s)
{
    if (!s->file && !s->line && !s->col && !s->text) return;
    fputs(",\n      \"source\": {", out);
    int first = 1;
    if (s->file) {
        put_key(out, &first, "file");
        put_string(out, s->file);
    }
    if (s->line) {
        put_key(out, &first, "line");
        fprintf(out, "%d", s->line);
    }
    if (s->col) {
        put_key(out, &first, "column");
        fprintf(out, "%d", s->col);
    }
    if (s->text) {
        put_key(out, &first, "text");
        put_string(out, s->text);
    }
    fputc('}', out);
}

static void put_params(FILE *out, const ir_params *p)
{
    if (!p->present) return;
    fputs(",\n      \"params\": {", out);
    int first = 1;
    if (p->present & IR_PARAM_DURATION) {
        put_key(out, &first, "duration_s");
        put_number(out, p->duration_s);
    }
    if (p->present & IR_PARAM_TURNS) {
        put_key(out, &first, "turns");
        put_number(out, p->turns);
    }
    if (p->present & IR_PARAM_ANGLE) {
        put_key(out, &first, "angle_deg");
        put_number(out, p->angle_deg);
    }
    if (p->present & IR_PARAM_DISTANCE) {
        put_key(out, &first, "distance_cm");
        put_number(out, p->distance_cm);
    }
    if (p->present & IR_PARAM_DIRECTION) {
        put_key(out, &first, "direction");
        put_string(out, ir_side_name(p->direction));
    }
    if (p->present & IR_PARAM_LOOK_AT) {
        put_key(out, &first, "look_at");
        put_vec3(out, p->look_at);
    }
    fputc('}', out);
}

static void put_constraint(FILE *out, const ir_constraint *c)
{
    const char *in = "          ";
    fprintf(out, "        {\n%s\"type\": \"%s\",\n%s\"joint\": ", in,
            c->kind == IR_TRAJECTORY ? "trajectory" : "keyframe", in);
    put_string(out, c->joint ? c->joint : "");
    if (c->kind == IR_TRAJECTORY) {
        fprintf(out, ",\n%s\"points\": [", in);
        for (size_t i = 0; i < c->traj.npoints; i++) {
            fprintf(out, "%s\n%s  ", i ? "," : "", in);
            put_point(out, &c->traj.points[i]);
        }
        fprintf(out, "%s]", c->traj.npoints ? "\n          " : "");
        if (c->traj.has_end_facing) {
            fprintf(out, ",\n%s\"end_facing_deg\": ", in);
            put_number(out, c->traj.end_facing_deg);
        }
    } else {
        const ir_keyframe *k = &c->key;
        fprintf(out, ",\n%s\"label\": ", in);
        put_string(out, k->label ? k->label : "");
        fprintf(out, ",\n%s\"position\": ", in);
        put_point(out, &k->position);
        if (k->has_orientation) {
            fprintf(out, ",\n%s\"orientation\": [", in);
            const double q[4] = {k->orientation.w, k->orientation.x, k->orientation.y, k->orientation.z};
            for (int i = 0; i < 4; i++) {
                if (i) fputs(", ", out);
                put_number(out, q[i]);
            }
            fputc(']', out);
        }
        if (k->has_direction) {
            fprintf(out, ",\n%s\"direction\": ", in);
            put_vec3(out, k->direction);
        }
        if (k->has_time) {
            fprintf(out, ",\n%s\"time_s\": ", in);
            put_number(out, k->time_s);
        }
        if (k->has_approach) {
            fprintf(out, ",\n%s\"approach\": ", in);
            put_vec3(out, k->approach);
        }
    }
    fputs("\n        }", out);
}

static void put_event(FILE *out, const ir_event *e)
{
    fputs("        {\"event\": ", out);
    put_string(out, ir_event_name(e->kind));
    fputs(", \"label\": ", out);
    put_string(out, e->label ? e->label : "");
    fputs(", \"joint\": ", out);
    put_string(out, e->joint ? e->joint : "");
    if (e->object) {
        fputs(", \"object\": ", out);
        put_string(out, e->object);
    }
    fputc('}', out);
}

static void put_action(FILE *out, const ir_action *a)
{
    fputs("    {\n      \"action\": ", out);
    put_string(out, ir_action_name(a->kind));
    if (a->hand != IR_HAND_NONE) {
        fputs(",\n      \"hand\": ", out);
        put_string(out, ir_hand_name(a->hand));
    }
    put_source(out, &a->source);
    put_object_ref(out, "      ", "object", &a->object);
    put_object_ref(out, "      ", "target", &a->target);
    put_object_ref(out, "      ", "tool", &a->tool);
    put_params(out, &a->params);
    if (a->nconstraints) {
        fputs(",\n      \"constraints\": [\n", out);
        for (size_t i = 0; i < a->nconstraints; i++) {
            put_constraint(out, &a->constraints[i]);
            fputs(i + 1 < a->nconstraints ? ",\n" : "\n", out);
        }
        fputs("      ]", out);
    }
    if (a->nevents) {
        fputs(",\n      \"events\": [\n", out);
        for (size_t i = 0; i < a->nevents; i++) {
            put_event(out, &a->events[i]);
            fputs(i + 1 < a->nevents ? ",\n" : "\n", out);
        }
        fputs("      ]", out);
    }
    fputs("\n    }", out);
}

int ir_write(const ir_plan *p, FILE *out)
{
    fprintf(out, "{\n  \"format\": \"%s\",\n  \"version\": %d,\n  \"units\": \"cm\",\n  \"up\": \"y\",\n",
            IR_FORMAT_NAME, IR_VERSION);
    fputs("  \"start\": {\"position\": ", out);
    put_vec3(out, p->start_position);
    fputs(", \"facing_deg\": ", out);
    put_number(out, p->start_facing_deg);
    fputs("},\n  \"actions\": [", out);
    for (size_t i = 0; i < p->nactions; i++) {
        fputs(i ? ",\n" : "\n", out);
        put_action(out, &p->actions[i]);
    }
    fputs(p->nactions ? "\n  ]\n}\n" : "]\n}\n", out);
    return ferror(out) ? -1 : 0;
}

int ir_write_file(const ir_plan *p, const char *path, diag_sink *d)
{
    if (ir_validate(p, d)) return -1;
    atomic_file af;
    if (atomic_open(&af, path, d)) return -1;
    if (ir_write(p, af.fp)) {
        atomic_abort(&af);
        return diag_error(d, path, 0, 0, "write error");
    }
    return atomic_commit(&af, d);
}
