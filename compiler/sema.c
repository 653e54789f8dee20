/* sema.c — resolution, worker state and step geometry (see sema.h). */
#include "compiler/sema.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "grammar/grammar.h"

#define SPOT_GRID_M 0.02      /* placing: candidate spots on a surface */
#define SUPPORT_TOL_M 0.03    /* an object rests on a surface within this height */
#define SAME_SPOT_M 0.01      /* stances closer than this are the same */
#define SAME_FACING_DEG 1.0
#define MAX_LISTED 8          /* candidates named in one message */

enum { HAND_L = 1, HAND_R = 2, HANDS_BOTH = 3 }; /* masks */

typedef struct {
    kb_object o; /* current pose */
    kb_surface *surf;
    int nsurf;
    kb_hole *holes;
    int nholes;
    kb_place *places;
    int nplaces;
    kb_grasp *grasps[3]; /* by grip: kb_hand */
    int ngrasps[3];
    int is_tool;
    kb_tool tool;
    int on, on_surface;  /* the object (and its surface) it rests on, or -1 */
    int hole_host;       /* the object whose hole it sits in, or -1 */
    int64_t hole_id;
    int uncertain;       /* a failed instruction may have changed it */
} sobj;

typedef struct {
    int object; /* -1 = empty */
    vec3 grip;  /* object frame: where the hand holds it */
} shand;

typedef struct {
    const ast_plan *ast;
    kb *k;
    diag_sink *d;
    reach_envelope env;
    sema_plan *out;
    sobj *obj;
    int nobj;
    kb_obstacle *obst;
    int nobst;
    vec3 pos;        /* z = 0 */
    double facing;   /* floor-plan degrees */
    shand hand[2];
    int64_t *taken;  /* hole ids in use */
    int ntaken, taken_cap;
    int hands_uncertain;
    const ast_instr *instr;
    int failed;      /* the current instruction reported an error */
    int touched[8];  /* objects the current instruction resolved */
    int ntouched;
} ctx;

/* A phrase resolved: one or two objects, or a place. */
typedef struct {
    int n;
    int obj[2];
    int is_place;
    kb_place place;
} ref;

enum { WANT_OBJECT = 1, WANT_PLACE = 2 };

typedef struct {
    kb_hand hand;
    vec3 p;
} htarget;

/* ================================================================ helpers */

sema_options sema_options_default(void)
{
    sema_options o = {reach_envelope_default(), 0};
    return o;
}

static double norm_deg(double a)
{
    a = fmod(a, 360.0);
    if (a <= -180.0) a += 360.0;
    if (a > 180.0) a -= 360.0;
    return a;
}

static vec3 forward_dir(double facing) { return vec3_make(cos(facing * GEOM_DEG), sin(facing * GEOM_DEG), 0); }
static vec3 left_dir(double facing) { return vec3_make(-sin(facing * GEOM_DEG), cos(facing * GEOM_DEG), 0); }
static double hdist(vec3 a, vec3 b) { return hypot(a.x - b.x, a.y - b.y); }
static quat yaw_quat(double deg) { return quat_from_axis_angle(vec3_make(0, 0, 1), deg * GEOM_DEG); }
static double yaw_of(quat q)
{
    vec3 x = quat_rotate(q, vec3_make(1, 0, 0));
    return atan2(x.y, x.x) / GEOM_DEG;
}
static vec3 obj_point(const sobj *s, vec3 local) { return kb_point_to_world(s->o.position, s->o.orientation, local); }
static vec3 obj_centre(const sobj *s) { return obj_point(s, vec3_make(0, 0, 0.5 * s->o.size.z)); }
static vec3 to_local(const sobj *s, vec3 world)
{
    return quat_rotate(quat_conj(s->o.orientation), vec3_sub(world, s->o.position));
}
static int hand_bit(int h) { return h == KB_HAND_LEFT ? HAND_L : HAND_R; }
static const char *hand_word(kb_hand h) { return h == KB_HAND_LEFT ? "left" : "right"; }

static int oom(ctx *c)
{
    c->failed = 1;
    return diag_error(c->d, c->ast->file, 0, 0, "out of memory");
}

static int vreport(ctx *c, diag_level level, ast_span at, const char *fmt, va_list ap)
{
    char msg[900];
    vsnprintf(msg, sizeof msg, fmt, ap);
    if (level == DIAG_ERROR) c->failed = 1;
    return ast_diag(c->d, c->ast, level, at, "%s", msg);
}

static int report(ctx *c, diag_level level, ast_span at, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static int report(ctx *c, diag_level level, ast_span at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = vreport(c, level, at, fmt, ap);
    va_end(ap);
    return rc;
}

/* A hand is not free: an error, unless an earlier failure left what the
 * hands hold uncertain (then it is likely a consequence, not reported). */
static int hand_busy(ctx *c, ast_span at, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int hand_busy(ctx *c, ast_span at, const char *fmt, ...)
{
    c->failed = 1;
    if (c->hands_uncertain) return -1;
    va_list ap;
    va_start(ap, fmt);
    int rc = vreport(c, DIAG_ERROR, at, fmt, ap);
    va_end(ap);
    return rc;
}

/* The instruction fails without a message: the KB already reported why, or
 * an earlier error explains it. */
static int quiet_fail(ctx *c)
{
    c->failed = 1;
    return -1;
}

static ast_span hand_span(const ast_instr *in) { return in->hand_span.line ? in->hand_span : in->span; }

const char *sema_instruction_text(const ast_plan *ast, const ast_instr *in, int with_period, char *buf, size_t size)
{
    const char *s = ast->source + in->span.offset;
    size_t n = in->span.length, o = 0;
    while (n && (isspace((unsigned char)s[n - 1]) || (!with_period && s[n - 1] == '.'))) n--;
    for (size_t i = 0; i < n; i++) {
        if (o + 4 >= size) { /* room for "..." and the NUL */
            snprintf(buf + o, size - o, "...");
            return buf;
        }
        if (!isspace((unsigned char)s[i]))
            buf[o++] = s[i];
        else if (o && buf[o - 1] != ' ')
            buf[o++] = ' ';
    }
    buf[o] = 0;
    return buf;
}

static const char *instr_text(const ctx *c, const ast_instr *in, char *buf, size_t size)
{
    return sema_instruction_text(c->ast, in, 0, buf, size);
}

static int index_of_id(const ctx *c, int64_t id)
{
    for (int i = 0; i < c->nobj; i++)
        if (c->obj[i].o.id == id) return i;
    return -1;
}

static const char *place_label(const ctx *c, const kb_place *p)
{
    if (p->name[0]) return p->name;
    int i = index_of_id(c, p->object_id);
    return i >= 0 ? c->obj[i].o.name : "?";
}

static int hands_of(const ctx *c, int x)
{
    return (c->hand[KB_HAND_LEFT].object == x ? HAND_L : 0) | (c->hand[KB_HAND_RIGHT].object == x ? HAND_R : 0);
}
static int held_mask(const ctx *c)
{
    return (c->hand[KB_HAND_LEFT].object >= 0 ? HAND_L : 0) | (c->hand[KB_HAND_RIGHT].object >= 0 ? HAND_R : 0);
}
static ir_hand ir_hand_of_mask(int m)
{
    return m == HANDS_BOTH ? IR_HAND_BOTH : m == HAND_L ? IR_HAND_LEFT : m == HAND_R ? IR_HAND_RIGHT : IR_HAND_NONE;
}
static int mask_of_ast_hand(ast_hand h)
{
    return h == AST_HAND_LEFT ? HAND_L : h == AST_HAND_RIGHT ? HAND_R : h == AST_HAND_BOTH ? HANDS_BOTH : 0;
}
static const char *mask_words(int m)
{
    return m == HANDS_BOTH ? "both hands" : m == HAND_L ? "the left hand" : "the right hand";
}

/* ================================================================ loading */

#define FETCH(fn, arr, count, id)                                       \
    do {                                                                \
        int n_ = fn(c->k, id, NULL, 0, c->d);                           \
        if (n_ < 0) return -1;                                          \
        (arr) = calloc((size_t)n_ + 1, sizeof *(arr));                  \
        if (!(arr)) return oom(c);                                      \
        if (((count) = fn(c->k, id, (arr), n_, c->d)) != n_) return -1; \
    } while (0)

static int load_object(ctx *c, sobj *s)
{
    int64_t id = s->o.id;
    FETCH(kb_surfaces, s->surf, s->nsurf, id);
    FETCH(kb_holes, s->holes, s->nholes, id);
    FETCH(kb_places_of, s->places, s->nplaces, id);
    for (int g = 0; g < 3; g++) {
        int n = kb_grasps(c->k, id, (kb_hand)g, NULL, 0, c->d);
        if (n < 0) return -1;
        s->grasps[g] = calloc((size_t)n + 1, sizeof *s->grasps[g]);
        if (!s->grasps[g]) return oom(c);
        if ((s->ngrasps[g] = kb_grasps(c->k, id, (kb_hand)g, s->grasps[g], n, c->d)) != n) return -1;
    }
    int t = kb_tool_get(c->k, id, &s->tool, c->d);
    if (t < 0) return -1;
    s->is_tool = t;
    s->hole_host = -1;
    return 0;
}

static int initial_support(const ctx *c, int i, int *surface);

static int load_scene(ctx *c)
{
    if (kb_scene_get(c->k, &c->out->scene, c->d)) return -1;
    int n = kb_objects(c->k, NULL, 0, c->d);
    if (n < 0) return -1;
    c->out->objects = calloc((size_t)n + 1, sizeof *c->out->objects);
    c->obj = calloc((size_t)n + 1, sizeof *c->obj);
    if (!c->out->objects || !c->obj) return oom(c);
    if (kb_objects(c->k, c->out->objects, n, c->d) != n) return -1;
    c->out->nobjects = (size_t)n;
    c->nobj = n;
    for (int i = 0; i < n; i++) {
        c->obj[i].o = c->out->objects[i];
        if (load_object(c, &c->obj[i])) return -1;
    }
    int nb = kb_obstacles(c->k, NULL, 0, c->d);
    if (nb < 0) return -1;
    c->obst = calloc((size_t)nb + 1, sizeof *c->obst);
    if (!c->obst) return oom(c);
    if ((c->nobst = kb_obstacles(c->k, c->obst, nb, c->d)) != nb) return -1;
    for (int i = 0; i < n; i++) c->obj[i].on = initial_support(c, i, &c->obj[i].on_surface);
    c->pos = vec3_make(c->out->scene.start_x, c->out->scene.start_y, 0);
    c->facing = c->out->scene.start_facing_deg;
    c->hand[KB_HAND_LEFT].object = c->hand[KB_HAND_RIGHT].object = -1;
    return 0;
}

static void free_objects(ctx *c)
{
    for (int i = 0; i < c->nobj; i++) {
        sobj *s = &c->obj[i];
        free(s->surf);
        free(s->holes);
        free(s->places);
        for (int g = 0; g < 3; g++) free(s->grasps[g]);
    }
    free(c->obj);
    free(c->obst);
    free(c->taken);
}

/* ================================================================ where things are */

/* The object (and the surface of it) that object i stands on in the scene as
 * loaded: the surface containing its origin within SUPPORT_TOL_M in height,
 * the nearest in height when several do; -1 for none. */
static int initial_support(const ctx *c, int i, int *surface)
{
    int best = -1;
    double best_dz = SUPPORT_TOL_M;
    vec3 p = c->obj[i].o.position;
    for (int j = 0; j < c->nobj; j++) {
        if (j == i) continue;
        const sobj *t = &c->obj[j];
        vec3 q = to_local(t, p);
        for (int k = 0; k < t->nsurf; k++) {
            const kb_surface *sf = &t->surf[k];
            double dz = fabs(q.z - sf->centre.z);
            if (fabs(q.x - sf->centre.x) > 0.5 * sf->size_x + 1e-9 ||
                fabs(q.y - sf->centre.y) > 0.5 * sf->size_y + 1e-9 || dz > best_dz || (best >= 0 && dz == best_dz))
                continue;
            best = j;
            best_dz = dz;
            *surface = k;
        }
    }
    return best;
}

/* What holds i in place: the object it rests on or sits in (-1 while held). */
static int holder_of(const ctx *c, int i) { return c->obj[i].hole_host >= 0 ? c->obj[i].hole_host : c->obj[i].on; }

/* Whether a lies on b's chain of holders (a rests on b, or on what rests on b…). */
static int rests_on(const ctx *c, int a, int b)
{
    for (int i = holder_of(c, a), depth = 0; i >= 0 && depth < c->nobj; i = holder_of(c, i), depth++)
        if (i == b) return 1;
    return 0;
}

/* Moves object root to a new pose, with everything resting on it or sitting
 * in it (they keep their place relative to it). */
static void move_group(ctx *c, int root, vec3 new_pos, quat new_rot)
{
    char *member = calloc((size_t)c->nobj, 1);
    if (member)
        for (int i = 0; i < c->nobj; i++) member[i] = i != root && rests_on(c, i, root);
    sobj *r = &c->obj[root];
    quat delta = quat_mul(new_rot, quat_conj(r->o.orientation));
    for (int i = 0; member && i < c->nobj; i++) {
        if (!member[i]) continue;
        sobj *s = &c->obj[i];
        s->o.position = vec3_add(new_pos, quat_rotate(delta, vec3_sub(s->o.position, r->o.position)));
        s->o.orientation = quat_normalize(quat_mul(delta, s->o.orientation));
    }
    r->o.position = new_pos;
    r->o.orientation = quat_normalize(new_rot);
    free(member);
}

/* The worker moves: what the hands hold moves along, rigidly. */
static void move_worker(ctx *c, vec3 pos, double facing)
{
    quat turn = yaw_quat(facing - c->facing);
    for (int h = 0; h < 2; h++) {
        int x = c->hand[h].object;
        if (x < 0 || (h == KB_HAND_RIGHT && c->hand[KB_HAND_LEFT].object == x)) continue;
        sobj *s = &c->obj[x];
        vec3 p = vec3_add(pos, quat_rotate(turn, vec3_sub(s->o.position, c->pos)));
        move_group(c, x, p, quat_mul(turn, s->o.orientation));
    }
    c->pos = vec3_make(pos.x, pos.y, 0);
    c->facing = facing;
}

/* ================================================================ steps */

static sema_step *new_step(ctx *c, ir_action_kind kind)
{
    sema_plan *p = c->out;
    if (p->nsteps == p->steps_cap) {
        size_t cap = p->steps_cap ? 2 * p->steps_cap : 16;
        sema_step *s = realloc(p->steps, cap * sizeof *s);
        if (!s) return NULL;
        p->steps = s;
        p->steps_cap = cap;
    }
    sema_step *s = &p->steps[p->nsteps++];
    memset(s, 0, sizeof *s);
    s->kind = kind;
    s->instr = c->instr;
    s->object = s->target = s->tool = -1;
    return s;
}

static void add_key(sema_step *s, kb_hand hand, const char *label, vec3 p, const vec3 *approach)
{
    if (s->nkeys == SEMA_MAX_KEYS) return;
    sema_keyframe *k = &s->keys[s->nkeys++];
    k->hand = hand;
    k->label = label;
    k->position = p;
    k->has_approach = approach != NULL;
    if (approach) k->approach = vec3_norm(*approach);
}

static void add_event(sema_step *s, ir_event_kind kind, const char *label, kb_hand hand, int object)
{
    if (s->nevents == SEMA_MAX_EVENTS) return;
    sema_event *e = &s->events[s->nevents++];
    e->kind = kind;
    e->label = label;
    e->hand = hand;
    e->object = object;
}

/* ================================================================ names */

static int ci_eq(const char *a, const char *b) { return strcasecmp(a, b) == 0; }

/* Whether w is one of the space-separated words of s. */
static int has_word(const char *s, const char *w)
{
    size_t n = strlen(w);
    for (const char *p = s; *p;) {
        const char *e = strchr(p, ' ');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if (len == n && strncasecmp(p, w, n) == 0) return 1;
        if (!e) break;
        p = e + 1;
    }
    return 0;
}

typedef struct {
    const char *phrase;
    char best[2 * KB_TEXT_MAX + 2];
    int best_d;
} suggestion;

static void consider(suggestion *s, const char *name)
{
    int d = (int)grammar_edit_distance(s->phrase, name, (size_t)s->best_d);
    if (d < s->best_d) {
        s->best_d = d;
        snprintf(s->best, sizeof s->best, "%s", name);
    }
}

static int consider_name(void *ctx_, const char *name, kb_name_kind kind, int64_t id)
{
    (void)kind;
    (void)id;
    consider(ctx_, name);
    return 0;
}

/* The closest scene name, alias, place name, type or "colour type" to phrase,
 * when it is close enough to be a slip: within a third of its length. */
static const char *did_you_mean(ctx *c, const char *phrase, suggestion *s)
{
    s->phrase = phrase;
    s->best[0] = 0;
    s->best_d = (int)(strlen(phrase) + 2) / 3 + 1;
    if (kb_each_name(c->k, consider_name, s, c->d)) return NULL;
    for (int i = 0; i < c->nobj; i++) {
        consider(s, c->obj[i].o.type);
        if (c->obj[i].o.colour[0]) {
            char both[2 * KB_TEXT_MAX + 2];
            snprintf(both, sizeof both, "%s %s", c->obj[i].o.colour, c->obj[i].o.type);
            consider(s, both);
        }
    }
    return s->best[0] && !ci_eq(s->best, phrase) ? s->best : NULL;
}

/* "'bin 1' (id 6), 'bin 2' (id 7) or 'bin 3' (id 8)" */
static void list_objects(const ctx *c, const int *idx, int n, const char *last_word, int with_colour, char *buf,
                         size_t size)
{
    size_t o = 0;
    buf[0] = 0;
    int shown = n > MAX_LISTED ? MAX_LISTED : n;
    for (int i = 0; i < shown && o < size; i++) {
        const kb_object *ob = &c->obj[idx[i]].o;
        const char *sep = i == 0 ? "" : (i == shown - 1 && shown == n) ? last_word : ", ";
        if (with_colour && ob->colour[0])
            o += (size_t)snprintf(buf + o, size - o, "%s'%s' (id %lld, %s)", sep, ob->name, (long long)ob->id,
                                  ob->colour);
        else
            o += (size_t)snprintf(buf + o, size - o, "%s'%s' (id %lld)", sep, ob->name, (long long)ob->id);
    }
    if (shown < n && o < size) snprintf(buf + o, size - o, " and %d more", n - shown);
}

static int ambiguous(ctx *c, const ast_np *np, const int *idx, int n)
{
    char list[700];
    list_objects(c, idx, n, " or ", 0, list, sizeof list);
    return report(c, DIAG_ERROR, np->span, "'%s' is ambiguous: it could be %s", np->text, list);
}

static int relative_adjective(const char *w, int *by_mass, int *want_max)
{
    static const struct {
        const char *word;
        int by_mass, want_max;
    } table[] = {
        {"small", 0, 0}, {"smaller", 0, 0}, {"smallest", 0, 0}, {"little", 0, 0}, {"large", 0, 1},
        {"larger", 0, 1}, {"largest", 0, 1}, {"big", 0, 1},     {"bigger", 0, 1}, {"biggest", 0, 1},
        {"light", 1, 0}, {"lighter", 1, 0}, {"lightest", 1, 0}, {"heavy", 1, 1},  {"heavier", 1, 1},
        {"heaviest", 1, 1},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (ci_eq(w, table[i].word)) {
            *by_mass = table[i].by_mass;
            *want_max = table[i].want_max;
            return 1;
        }
    return 0;
}

static void mark_touched(ctx *c, int x)
{
    if (c->ntouched < (int)(sizeof c->touched / sizeof c->touched[0])) c->touched[c->ntouched++] = x;
}

static int resolved(ctx *c, ref *r, int x)
{
    r->n = 1;
    r->obj[0] = x;
    mark_touched(c, x);
    return 0;
}

/* "it" / "them": what the hands hold. */
static int resolve_held(ctx *c, const ast_np *np, ref *r)
{
    int a = c->hand[KB_HAND_LEFT].object, b = c->hand[KB_HAND_RIGHT].object;
    if (a < 0 && b < 0) {
        if (c->hands_uncertain) return quiet_fail(c);
        return report(c, DIAG_ERROR, np->span, "'%s' refers to what the worker holds, but both hands are empty",
                      np->text);
    }
    if (a >= 0 && b >= 0 && a != b) {
        if (np->kind == AST_NP_IT) {
            if (c->hands_uncertain) return quiet_fail(c);
            return report(c, DIAG_ERROR, np->span,
                          "'it' is ambiguous: the left hand holds '%s' and the right hand holds '%s'",
                          c->obj[a].o.name, c->obj[b].o.name);
        }
        r->n = 2;
        r->obj[0] = a;
        r->obj[1] = b;
        mark_touched(c, a);
        mark_touched(c, b);
        return 0;
    }
    return resolved(c, r, a >= 0 ? a : b);
}

static int unknown(ctx *c, const ast_np *np, const char *phrase, int want)
{
    suggestion s;
    const char *what = want & WANT_PLACE ? "object or place" : "object";
    const char *best = did_you_mean(c, phrase, &s);
    if (best) return report(c, DIAG_ERROR, np->span, "unknown %s '%s'; did you mean '%s'?", what, np->text, best);
    return report(c, DIAG_ERROR, np->span, "unknown %s '%s'", what, np->text);
}

static int resolve(ctx *c, const ast_np *np, int want, ref *r)
{
    memset(r, 0, sizeof *r);
    if (np->kind == AST_NP_IT || np->kind == AST_NP_THEM) return resolve_held(c, np, r);

    char phrase[512];
    size_t o = 0;
    phrase[0] = 0;
    if (np->kind == AST_NP_NAME)
        snprintf(phrase, sizeof phrase, "%s", np->text);
    else
        for (size_t i = 0; i < np->nwords && o < sizeof phrase; i++)
            o += (size_t)snprintf(phrase + o, sizeof phrase - o, "%s%s", i ? " " : "", np->words[i].text);

    int64_t ids[64];
    int n = kb_find_by_name(c->k, phrase, ids, 64, c->d);
    if (n < 0) return quiet_fail(c);
    if (n == 1) return resolved(c, r, index_of_id(c, ids[0]));
    if (want & WANT_PLACE) {
        int p = kb_place_by_name(c->k, phrase, &r->place, c->d);
        if (p < 0) return quiet_fail(c);
        if (p == 1) {
            r->is_place = 1;
            return 0;
        }
    }
    if (np->kind == AST_NP_NAME) return unknown(c, np, phrase, want);

    int idx[64], k = 0;
    n = kb_find_by_alias(c->k, phrase, ids, 64, c->d);
    if (n < 0) return quiet_fail(c);
    for (int i = 0; i < n && i < 64; i++) idx[k++] = index_of_id(c, ids[i]);
    if (k == 1) return resolved(c, r, idx[0]);
    if (k > 1) return ambiguous(c, np, idx, n);

    /* type + attributes: the noun as type, name or alias; every other word a
     * colour, a word of the name, or a relative adjective */
    const char *noun = np->words[np->noun].text;
    n = kb_find_by_alias(c->k, noun, ids, 64, c->d);
    if (n < 0) return quiet_fail(c);
    int noun_matches = 0;
    for (int i = 0; i < c->nobj; i++) {
        const kb_object *ob = &c->obj[i].o;
        int match = ci_eq(ob->type, noun) || ci_eq(ob->name, noun);
        for (int a = 0; a < n && a < 64 && !match; a++) match = ids[a] == ob->id;
        if (!match) continue;
        idx[noun_matches++] = i;
        if (noun_matches == 64) break;
    }
    int cand[64], nc = 0;
    for (int i = 0; i < noun_matches; i++) {
        const kb_object *ob = &c->obj[idx[i]].o;
        int ok = 1;
        for (size_t w = 0; w < np->nwords && ok; w++) {
            if (w == np->noun) continue;
            const char *word = np->words[w].text;
            int by_mass, want_max;
            ok = relative_adjective(word, &by_mass, &want_max) || (ob->colour[0] && ci_eq(ob->colour, word)) ||
                 has_word(ob->name, word);
        }
        if (ok) cand[nc++] = idx[i];
    }
    for (size_t w = 0; w < np->nwords && nc > 1; w++) {
        int by_mass, want_max;
        if (w == np->noun || !relative_adjective(np->words[w].text, &by_mass, &want_max)) continue;
        double best = want_max ? -INFINITY : INFINITY;
        for (int i = 0; i < nc; i++) {
            const kb_object *ob = &c->obj[cand[i]].o;
            double v = by_mass ? ob->mass_kg : ob->size.x * ob->size.y * ob->size.z;
            if (want_max ? v > best : v < best) best = v;
        }
        int kept = 0;
        for (int i = 0; i < nc; i++) {
            const kb_object *ob = &c->obj[cand[i]].o;
            double v = by_mass ? ob->mass_kg : ob->size.x * ob->size.y * ob->size.z;
            if (v == best) cand[kept++] = cand[i];
        }
        nc = kept;
    }
    if (nc == 1) return resolved(c, r, cand[0]);
    if (nc > 1) return ambiguous(c, np, cand, nc);
    if (noun_matches) {
        char list[700];
        list_objects(c, idx, noun_matches, " and ", 1, list, sizeof list);
        return report(c, DIAG_ERROR, np->span, "no %s matches '%s': the scene has %s", np->words[np->noun].lower,
                      np->text, list);
    }
    return unknown(c, np, phrase, want);
}

/* A phrase that must name exactly one object. */
static int resolve_one(ctx *c, const ast_np *np, const char *verb, int *x)
{
    ref r;
    if (resolve(c, np, WANT_OBJECT, &r)) return -1;
    if (r.n != 1)
        return report(c, DIAG_ERROR, np->span, "'%s' names %d objects here; '%s' handles one at a time", np->text,
                      r.n, verb);
    *x = r.obj[0];
    return 0;
}

/* ================================================================ reach */

static reach_result test_target(const ctx *c, vec3 pos, double facing, htarget t)
{
    vec3 d = vec3_sub(t.p, pos);
    return reach_test(&c->env, t.hand == KB_HAND_LEFT ? REACH_LEFT : REACH_RIGHT, vec3_dot(d, forward_dir(facing)),
                      vec3_dot(d, left_dir(facing)), t.p.z);
}

static vec3 shoulder_axis(const ctx *c, vec3 pos, double facing, kb_hand h)
{
    return vec3_add(
        pos, vec3_scale(left_dir(facing), h == KB_HAND_LEFT ? c->env.shoulder_offset_m : -c->env.shoulder_offset_m));
}

static void warn_unreachable(ctx *c, htarget t)
{
    reach_result r = test_target(c, c->pos, c->facing, t);
    if (r.verdict == REACH_INSIDE) return;
    char why[160], text[96];
    switch (r.verdict) {
    case REACH_TOO_HIGH:
        snprintf(why, sizeof why, "%.2f m high, above the highest reach of %.2f m", t.p.z, r.limit_m);
        break;
    case REACH_TOO_LOW:
        snprintf(why, sizeof why, "%.2f m high, below the lowest reach of %.2f m", t.p.z, r.limit_m);
        break;
    case REACH_BEHIND:
        snprintf(why, sizeof why, "behind the worker by more than %.2f m", r.limit_m);
        break;
    default:
        snprintf(why, sizeof why, "%.2f m from the shoulder, %.2f m reachable at %.2f m high", r.distance_m,
                 r.limit_m, t.p.z);
        break;
    }
    report(c, DIAG_WARNING, c->instr->span, "the %s hand's target in '%s' is outside the reach envelope (%s)",
           hand_word(t.hand), instr_text(c, c->instr, text, sizeof text), why);
}

/* Hand targets of an instruction for the worker standing at (pos, facing):
 * returns how many (0 .. 2), or -1 when the instruction cannot be done there. */
typedef int (*targets_fn)(ctx *c, const void *arg, vec3 pos, double facing, htarget *out);

static int all_inside(const ctx *c, vec3 pos, double facing, const htarget *t, int n)
{
    for (int i = 0; i < n; i++)
        if (test_target(c, pos, facing, t[i]).verdict != REACH_INSIDE) return 0;
    return 1;
}

/* The places of object x, or of the first object on its chain of holders that
 * has places. */
static const sobj *places_owner(const ctx *c, int x)
{
    for (int i = x, depth = 0; i >= 0 && depth <= c->nobj; i = holder_of(c, i), depth++)
        if (c->obj[i].nplaces) return &c->obj[i];
    return NULL;
}

static int segment_crosses(vec3 a, vec3 b, const kb_obstacle *o, double pad)
{
    double lo[2] = {o->min.x - pad, o->min.y - pad}, hi[2] = {o->max.x + pad, o->max.y + pad};
    double p[2] = {a.x, a.y}, d[2] = {b.x - a.x, b.y - a.y}, t0 = 0, t1 = 1;
    for (int k = 0; k < 2; k++) {
        if (fabs(d[k]) < 1e-12) {
            if (p[k] <= lo[k] || p[k] >= hi[k]) return 0;
            continue;
        }
        double u = (lo[k] - p[k]) / d[k], v = (hi[k] - p[k]) / d[k];
        if (u > v) {
            double t = u;
            u = v;
            v = t;
        }
        if (u > t0) t0 = u;
        if (v < t1) t1 = v;
        if (t0 >= t1) return 0;
    }
    return 1;
}

static int inside_box(vec3 p, const kb_obstacle *o, double pad)
{
    return p.x > o->min.x - pad && p.x < o->max.x + pad && p.y > o->min.y - pad && p.y < o->max.y + pad;
}

/* Emits a walk (a carry when the hands hold something) along path, ending
 * with the given facing, and moves the worker. */
static int emit_walk(ctx *c, const vec3 *path, int n, double facing, int implicit, int target, const char *dest)
{
    sema_step *s = new_step(c, held_mask(c) ? IR_CARRY : IR_WALK);
    if (!s) return oom(c);
    int m = held_mask(c);
    s->hand = ir_hand_of_mask(m);
    if (m == HAND_L || m == HAND_R || c->hand[KB_HAND_LEFT].object == c->hand[KB_HAND_RIGHT].object)
        s->object = c->hand[m == HAND_L ? KB_HAND_LEFT : KB_HAND_RIGHT].object;
    s->implicit = implicit;
    s->target = target;
    for (int i = 0; i < n; i++) s->path[i] = vec3_make(path[i].x, path[i].y, 0);
    s->npath = n;
    s->has_end_facing = 1;
    s->end_facing_deg = norm_deg(facing);
    for (int b = 0; b < c->nobst; b++) {
        const kb_obstacle *o = &c->obst[b];
        for (int i = 0; i + 1 < n; i++) {
            if (inside_box(path[i], o, SEMA_BODY_RADIUS_M) || inside_box(path[i + 1], o, SEMA_BODY_RADIUS_M) ||
                !segment_crosses(path[i], path[i + 1], o, SEMA_BODY_RADIUS_M))
                continue;
            int oi = index_of_id(c, o->object_id);
            report(c, DIAG_WARNING, c->instr->span,
                   "the path to '%s' crosses obstacle '%s'; add a 'via' place to walk around it", dest,
                   o->name[0] ? o->name : oi >= 0 ? c->obj[oi].o.name : "?");
            break;
        }
    }
    move_worker(c, path[n - 1], s->end_facing_deg);
    return 0;
}

static int at_stance(const ctx *c, vec3 pos, double facing)
{
    return hdist(c->pos, pos) < SAME_SPOT_M && fabs(norm_deg(facing - c->facing)) < SAME_FACING_DEG;
}

static int walk_to_place(ctx *c, const kb_place *p)
{
    vec3 to = vec3_make(p->x, p->y, 0);
    if (at_stance(c, to, p->facing_deg)) return 0;
    report(c, DIAG_NOTE, c->instr->span, "walking to '%s' first", place_label(c, p));
    vec3 path[2] = {c->pos, to};
    return emit_walk(c, path, 2, p->facing_deg, 1, index_of_id(c, p->object_id), place_label(c, p));
}

/* Makes sure the targets fn gives are reachable: when some is not, walks
 * first to the place of `anchor` (or of what it rests on) from which they
 * are, or to the one nearest them.  Then warns about targets still outside
 * the envelope.  Returns the final targets' count, or -1. */
static int ensure_reach(ctx *c, int anchor, targets_fn fn, const void *arg, htarget *t)
{
    int n = fn(c, arg, c->pos, c->facing, t);
    if (n >= 0 && all_inside(c, c->pos, c->facing, t, n)) return n;
    const sobj *owner = places_owner(c, anchor);
    if (owner) {
        int best = -1, best_inside = 0;
        double best_d = INFINITY;
        for (int i = 0; i < owner->nplaces; i++) {
            const kb_place *p = &owner->places[i];
            vec3 at = vec3_make(p->x, p->y, 0);
            htarget pt[2];
            int m = fn(c, arg, at, p->facing_deg, pt);
            if (m < 0) continue;
            int inside = all_inside(c, at, p->facing_deg, pt, m);
            double d = m ? hdist(at, pt[0].p) : 0;
            if (best < 0 || inside > best_inside || (inside == best_inside && d < best_d - 1e-9)) {
                best = i;
                best_inside = inside;
                best_d = d;
            }
        }
        if (best >= 0) {
            if (walk_to_place(c, &owner->places[best])) return -1;
            n = fn(c, arg, c->pos, c->facing, t);
        }
    }
    for (int i = 0; i < n; i++) warn_unreachable(c, t[i]);
    return n;
}

/* ================================================================ walks, turns */

/* Where one stands for a walk to np: a place, or the place of an object (or of
 * what it rests on) nearest `from`. */
static int stance_of(ctx *c, const ast_np *np, vec3 from, kb_place *out)
{
    ref r;
    if (resolve(c, np, WANT_OBJECT | WANT_PLACE, &r)) return -1;
    if (r.is_place) {
        *out = r.place;
        return 0;
    }
    if (r.n != 1) return report(c, DIAG_ERROR, np->span, "'%s' names %d objects; walk to one place", np->text, r.n);
    int x = r.obj[0];
    if (hands_of(c, x))
        return report(c, DIAG_ERROR, np->span, "cannot walk to '%s': it is in %s", c->obj[x].o.name,
                      mask_words(hands_of(c, x)));
    const sobj *owner = places_owner(c, x);
    if (!owner) return report(c, DIAG_ERROR, np->span, "the scene gives no place to stand at '%s'", c->obj[x].o.name);
    int best = 0;
    for (int i = 1; i < owner->nplaces; i++)
        if (hdist(from, vec3_make(owner->places[i].x, owner->places[i].y, 0)) <
            hdist(from, vec3_make(owner->places[best].x, owner->places[best].y, 0)) - 1e-9)
            best = i;
    *out = owner->places[best];
    return 0;
}

/* A point to face or look at: an object's centre or a place's floor point. */
static int point_of(ctx *c, const ast_np *np, vec3 *p, int *object)
{
    ref r;
    if (resolve(c, np, WANT_OBJECT | WANT_PLACE, &r)) return -1;
    *object = -1;
    if (r.is_place) {
        *p = vec3_make(r.place.x, r.place.y, 0);
        return 0;
    }
    if (r.n != 1) return report(c, DIAG_ERROR, np->span, "'%s' names %d objects; name one", np->text, r.n);
    *object = r.obj[0];
    *p = obj_centre(&c->obj[r.obj[0]]);
    return 0;
}

static double facing_towards(vec3 from, vec3 to) { return atan2(to.y - from.y, to.x - from.x) / GEOM_DEG; }

static int emit_turn(ctx *c, double angle)
{
    sema_step *s = new_step(c, IR_TURN);
    if (!s) return oom(c);
    s->angle_deg = angle;
    s->path[0] = c->pos;
    s->npath = 1;
    s->has_end_facing = 1;
    s->end_facing_deg = norm_deg(c->facing + angle);
    move_worker(c, c->pos, s->end_facing_deg);
    return 0;
}

static int do_walk_or_carry(ctx *c, const ast_instr *in)
{
    if (in->via.count > SEMA_MAX_VIA)
        return report(c, DIAG_ERROR, in->via.items[SEMA_MAX_VIA]->span, "at most %d 'via' places", SEMA_MAX_VIA);
    vec3 path[SEMA_MAX_PATH];
    int n = 0;
    path[n++] = c->pos;
    kb_place p;
    /* a via place where the path already is adds no point */
    for (size_t i = 0; i <= in->via.count; i++) {
        if (stance_of(c, i < in->via.count ? in->via.items[i] : in->target, path[n - 1], &p)) return -1;
        vec3 at = vec3_make(p.x, p.y, 0);
        if (hdist(at, path[n - 1]) >= SAME_SPOT_M) path[n++] = at;
    }
    double facing = p.facing_deg;
    if (in->facing_object) {
        vec3 at;
        int object;
        if (point_of(c, in->facing_object, &at, &object)) return -1;
        facing = facing_towards(path[n - 1], at);
    } else if (in->facing_angle) {
        facing = in->facing_angle->value;
    }
    if (n == 1) {
        if (fabs(norm_deg(facing - c->facing)) < SAME_FACING_DEG) {
            report(c, DIAG_NOTE, in->span, "already at '%s'", place_label(c, &p));
            return 0;
        }
        return emit_turn(c, norm_deg(facing - c->facing));
    }
    return emit_walk(c, path, n, facing, 0, index_of_id(c, p.object_id), place_label(c, &p));
}

static int check_hand_holds(ctx *c, const ast_instr *in, int x)
{
    int m = hands_of(c, x), want = mask_of_ast_hand(in->hand);
    if (!want || want == m) return 0;
    if (m == HANDS_BOTH) return report(c, DIAG_ERROR, hand_span(in), "'%s' is held with both hands", c->obj[x].o.name);
    if (want == HANDS_BOTH)
        return report(c, DIAG_ERROR, hand_span(in), "'%s' is held in %s only", c->obj[x].o.name, mask_words(m));
    return report(c, DIAG_ERROR, hand_span(in), "'%s' is in %s, not %s", c->obj[x].o.name, mask_words(m),
                  mask_words(want));
}

/* The object must be in a hand for verb. */
static int check_held(ctx *c, const ast_np *np, int x, const char *verb)
{
    if (hands_of(c, x)) return 0;
    if (c->obj[x].uncertain || c->hands_uncertain) return quiet_fail(c);
    return report(c, DIAG_ERROR, np->span, "cannot %s '%s': no hand holds it", verb, c->obj[x].o.name);
}

static int do_carry(ctx *c, const ast_instr *in)
{
    ref r;
    if (resolve(c, in->object, WANT_OBJECT, &r)) return -1;
    for (int i = 0; i < r.n; i++)
        if (check_held(c, in->object, r.obj[i], "carry") || check_hand_holds(c, in, r.obj[i])) return -1;
    return do_walk_or_carry(c, in);
}

static int do_turn(ctx *c, const ast_instr *in)
{
    /* the parser keeps angles within (0, 360] */
    double angle = in->amount ? in->amount->value : SEMA_TURN_DEFAULT_DEG;
    return emit_turn(c, in->side == AST_SIDE_LEFT ? angle : -angle);
}

static int do_turn_to(ctx *c, const ast_instr *in)
{
    vec3 at;
    int object;
    if (point_of(c, in->object, &at, &object)) return -1;
    if (hdist(at, c->pos) < SAME_SPOT_M)
        return report(c, DIAG_ERROR, in->object->span, "the worker stands on '%s'; there is no direction to turn to",
                      in->object->text);
    double angle = norm_deg(facing_towards(c->pos, at) - c->facing);
    if (fabs(angle) < SAME_FACING_DEG) {
        report(c, DIAG_NOTE, in->span, "already facing '%s'", in->object->text);
        return 0;
    }
    if (emit_turn(c, angle)) return -1;
    c->out->steps[c->out->nsteps - 1].object = object;
    return 0;
}

static int do_sidestep(ctx *c, const ast_instr *in)
{
    double d = in->amount->value;
    if (d > SEMA_SIDESTEP_MAX_M)
        return report(c, DIAG_ERROR, in->amount->span, "a side step of %s is longer than %.1f m; walk instead",
                      in->amount->text, SEMA_SIDESTEP_MAX_M);
    int left = in->side == AST_SIDE_LEFT;
    vec3 to = vec3_add(c->pos, vec3_scale(left_dir(c->facing), left ? d : -d));
    sema_step *s = new_step(c, IR_SIDESTEP);
    if (!s) return oom(c);
    s->direction = left ? IR_SIDE_LEFT : IR_SIDE_RIGHT;
    s->distance_m = d;
    s->path[0] = c->pos;
    s->path[1] = to;
    s->npath = 2;
    s->has_end_facing = 1;
    s->end_facing_deg = norm_deg(c->facing);
    for (int b = 0; b < c->nobst; b++)
        if (!inside_box(c->pos, &c->obst[b], 0) && segment_crosses(c->pos, to, &c->obst[b], SEMA_BODY_RADIUS_M)) {
            int oi = index_of_id(c, c->obst[b].object_id);
            report(c, DIAG_WARNING, in->span, "the side step runs into obstacle '%s'",
                   c->obst[b].name[0] ? c->obst[b].name : oi >= 0 ? c->obj[oi].o.name : "?");
            break;
        }
    move_worker(c, to, c->facing);
    return 0;
}

static int do_look(ctx *c, const ast_instr *in)
{
    vec3 at;
    int object;
    if (point_of(c, in->object, &at, &object)) return -1;
    sema_step *s = new_step(c, IR_LOOK_AT);
    if (!s) return oom(c);
    s->object = object;
    s->has_look_at = 1;
    s->look_at = at;
    return 0;
}

static int do_wait(ctx *c, const ast_instr *in)
{
    sema_step *s = new_step(c, IR_WAIT); /* the parser keeps durations positive */
    if (!s) return oom(c);
    s->duration_s = in->amount->value;
    return 0;
}

/* ================================================================ pick */

/* Why object s needs both hands, or NULL. */
static const char *needs_both(const sobj *s, char *why, size_t size)
{
    double span = fmax(s->o.size.x, s->o.size.y);
    if (s->o.mass_kg > SEMA_ONE_HAND_MAX_KG)
        snprintf(why, size, "%.1f kg is more than the %.1f kg one hand may lift", s->o.mass_kg, SEMA_ONE_HAND_MAX_KG);
    else if (span > SEMA_ONE_HAND_MAX_SPAN_M)
        snprintf(why, size, "%.2f m across is more than the %.2f m one hand can hold", span, SEMA_ONE_HAND_MAX_SPAN_M);
    else
        return NULL;
    return why;
}

typedef struct {
    int x;
    kb_hand grip;
    int chosen[2]; /* per hand: index into the grip's grasp points, -1 unused */
} pick_plan;

/* For each hand of the grip, the grasp point to take from (pos, facing): for
 * one hand the one nearest its shoulder axis; for two hands each takes the
 * point on its side. */
static void choose_grasps(const ctx *c, pick_plan *pp, vec3 pos, double facing)
{
    const sobj *s = &c->obj[pp->x];
    const kb_grasp *g = s->grasps[pp->grip];
    int n = s->ngrasps[pp->grip];
    pp->chosen[KB_HAND_LEFT] = pp->chosen[KB_HAND_RIGHT] = -1;
    if (pp->grip == KB_HAND_BOTH) {
        double l0 = vec3_dot(vec3_sub(obj_point(s, g[0].position), pos), left_dir(facing));
        double l1 = vec3_dot(vec3_sub(obj_point(s, g[1].position), pos), left_dir(facing));
        pp->chosen[KB_HAND_LEFT] = l0 >= l1 ? 0 : 1;
        pp->chosen[KB_HAND_RIGHT] = 1 - pp->chosen[KB_HAND_LEFT];
        return;
    }
    vec3 sh = shoulder_axis(c, pos, facing, pp->grip);
    int best = 0;
    for (int i = 1; i < n; i++)
        if (hdist(obj_point(s, g[i].position), sh) < hdist(obj_point(s, g[best].position), sh) - 1e-9) best = i;
    pp->chosen[pp->grip] = best;
}

static int pick_targets(ctx *c, const void *arg, vec3 pos, double facing, htarget *out)
{
    pick_plan pp = *(const pick_plan *)arg;
    choose_grasps(c, &pp, pos, facing);
    int n = 0;
    for (int h = 0; h < 2; h++)
        if (pp.chosen[h] >= 0)
            out[n++] =
                (htarget){(kb_hand)h, obj_point(&c->obj[pp.x], c->obj[pp.x].grasps[pp.grip][pp.chosen[h]].position)};
    return n;
}

/* Which grip a pick uses, or -1 after reporting why it cannot be done. */
static int pick_grip(ctx *c, const ast_instr *in, int x)
{
    const sobj *s = &c->obj[x];
    const char *name = s->o.name;
    char why[160];
    const char *both_reason = needs_both(s, why, sizeof why);
    int has_left = s->ngrasps[KB_HAND_LEFT] > 0, has_right = s->ngrasps[KB_HAND_RIGHT] > 0,
        has_both = s->ngrasps[KB_HAND_BOTH] == 2;
    int left_free = c->hand[KB_HAND_LEFT].object < 0, right_free = c->hand[KB_HAND_RIGHT].object < 0;
    if (!has_left && !has_right && !has_both)
        return report(c, DIAG_ERROR, in->object->span, "'%s' cannot be picked: the scene gives it no grasp points",
                      name);
    switch (in->hand) {
    case AST_HAND_LEFT:
    case AST_HAND_RIGHT: {
        kb_hand h = in->hand == AST_HAND_LEFT ? KB_HAND_LEFT : KB_HAND_RIGHT;
        if (both_reason)
            return report(c, DIAG_ERROR, hand_span(in), "'%s' needs both hands: %s", name, both_reason);
        if (!(h == KB_HAND_LEFT ? has_left : has_right))
            return report(c, DIAG_ERROR, hand_span(in), "'%s' has no grasp point for the %s hand", name,
                          hand_word(h));
        if (c->hand[h].object >= 0)
            return hand_busy(c, hand_span(in), "the %s hand already holds '%s'", hand_word(h),
                             c->obj[c->hand[h].object].o.name);
        return h;
    }
    case AST_HAND_BOTH:
        if (!has_both) return report(c, DIAG_ERROR, hand_span(in), "'%s' has no two-hand grasp points", name);
        break;
    default:
        if (!both_reason && (has_left || has_right)) {
            if (right_free && has_right) return KB_HAND_RIGHT;
            if (left_free && has_left) return KB_HAND_LEFT;
            if (!left_free && !right_free)
                return hand_busy(c, in->span, "both hands are full: the left hand holds '%s', the right '%s'",
                                 c->obj[c->hand[KB_HAND_LEFT].object].o.name,
                                 c->obj[c->hand[KB_HAND_RIGHT].object].o.name);
            kb_hand busy = right_free ? KB_HAND_LEFT : KB_HAND_RIGHT;
            return hand_busy(c, in->span, "the %s hand holds '%s' and '%s' has no grasp point for the %s hand",
                             hand_word(busy), c->obj[c->hand[busy].object].o.name, name, hand_word(1 - busy));
        }
        if (!has_both)
            return report(c, DIAG_ERROR, in->object->span,
                          "'%s' needs both hands (%s), but the scene gives it no two-hand grasp points", name,
                          both_reason);
        break;
    }
    for (int h = 0; h < 2; h++)
        if (c->hand[h].object >= 0)
            return hand_busy(c, in->hand == AST_HAND_BOTH ? hand_span(in) : in->span,
                             "'%s' needs both hands, but the %s hand holds '%s'", name, hand_word((kb_hand)h),
                             c->obj[c->hand[h].object].o.name);
    return KB_HAND_BOTH;
}

static int do_pick(ctx *c, const ast_instr *in)
{
    int x;
    if (resolve_one(c, in->object, "pick", &x)) return -1;
    sobj *s = &c->obj[x];
    int m = hands_of(c, x);
    if (m) return report(c, DIAG_ERROR, in->object->span, "'%s' is already in %s", s->o.name, mask_words(m));
    if (in->from) {
        ref f;
        if (resolve(c, in->from, WANT_OBJECT | WANT_PLACE, &f)) return -1;
        if (!f.is_place && f.n == 1 && f.obj[0] != x && !rests_on(c, x, f.obj[0])) {
            int h = holder_of(c, x);
            if (h < 0)
                return report(c, DIAG_ERROR, in->from->span, "'%s' is not on '%s' (it rests on nothing in the scene)",
                              s->o.name, c->obj[f.obj[0]].o.name);
            return report(c, DIAG_ERROR, in->from->span, "'%s' is not on '%s' (it is on '%s')", s->o.name,
                          c->obj[f.obj[0]].o.name, c->obj[h].o.name);
        }
        if (!f.is_place && (f.n != 1 || f.obj[0] == x))
            return report(c, DIAG_ERROR, in->from->span, "cannot pick '%s' from '%s'", s->o.name, in->from->text);
        if (f.is_place && walk_to_place(c, &f.place)) return -1;
    }
    int grip = pick_grip(c, in, x);
    if (grip < 0) return -1;
    pick_plan pp = {x, (kb_hand)grip, {-1, -1}};
    htarget t[2];
    if (ensure_reach(c, x, pick_targets, &pp, t) < 0) return -1;
    choose_grasps(c, &pp, c->pos, c->facing);

    sema_step *st = new_step(c, IR_PICK);
    if (!st) return oom(c);
    st->object = x;
    st->target = holder_of(c, x);
    int mask = 0;
    for (int h = 0; h < 2; h++) {
        if (pp.chosen[h] < 0) continue;
        const kb_grasp *g = &s->grasps[grip][pp.chosen[h]];
        vec3 approach = kb_dir_to_world(s->o.orientation, g->approach);
        add_key(st, (kb_hand)h, IR_LABEL_CONTACT, obj_point(s, g->position), &approach);
        add_event(st, IR_EVENT_ATTACH, IR_LABEL_CONTACT, (kb_hand)h, x);
        c->hand[h].object = x;
        c->hand[h].grip = g->position;
        mask |= hand_bit(h);
    }
    st->hand = ir_hand_of_mask(mask);
    s->on = -1;
    if (s->hole_host >= 0) {
        for (int i = 0; i < c->ntaken; i++)
            if (c->taken[i] == s->hole_id) c->taken[i] = c->taken[--c->ntaken];
        s->hole_host = -1;
    }
    return 0;
}

/* ================================================================ place */

typedef struct {
    int x, target;
} place_arg;

/* Half extents of object s's footprint in the frame of object t. */
static void footprint(const sobj *s, const sobj *t, double *hx, double *hy)
{
    double a = (yaw_of(s->o.orientation) - yaw_of(t->o.orientation)) * GEOM_DEG;
    double ca = fabs(cos(a)), sa = fabs(sin(a));
    *hx = 0.5 * (ca * s->o.size.x + sa * s->o.size.y);
    *hy = 0.5 * (sa * s->o.size.x + ca * s->o.size.y);
}

/* Whether x, with footprint half extents (hx, hy) at (px, py) of the target's
 * frame, overlaps what already stands on the target's first surface. */
static int spot_blocked(const ctx *c, int x, int target, double px, double py, double hx, double hy)
{
    const sobj *t = &c->obj[target];
    for (int o = 0; o < c->nobj; o++) {
        const sobj *so = &c->obj[o];
        if (o == x || so->on != target || so->on_surface != 0 || so->hole_host >= 0) continue;
        double ox, oy;
        footprint(so, t, &ox, &oy);
        vec3 q = to_local(t, so->o.position);
        if (fabs(px - q.x) < hx + ox - 1e-9 && fabs(py - q.y) < hy + oy - 1e-9) return 1;
    }
    return 0;
}

/* The free spot on the target's first surface nearest the worker at pos, as
 * a pose for x (upright, keeping its yaw): the nearest point of the surface
 * that keeps x's footprint on it when that is free, else the nearest free
 * point of a SPOT_GRID_M grid.  0, or -1 when there is none. */
static int place_spot(const ctx *c, int x, int target, vec3 pos, vec3 *spot, quat *rot)
{
    const sobj *s = &c->obj[x], *t = &c->obj[target];
    const kb_surface *sf = &t->surf[0];
    double hx, hy;
    footprint(s, t, &hx, &hy);
    vec3 near = to_local(t, pos);
    double lo[2] = {sf->centre.x - 0.5 * sf->size_x + hx, sf->centre.y - 0.5 * sf->size_y + hy};
    double hi[2] = {sf->centre.x + 0.5 * sf->size_x - hx, sf->centre.y + 0.5 * sf->size_y - hy};
    double best[2], want[2] = {near.x, near.y};
    int steps[2];
    for (int k = 0; k < 2; k++) {
        if (lo[k] > hi[k]) lo[k] = hi[k] = k == 0 ? sf->centre.x : sf->centre.y; /* overhangs: centred */
        steps[k] = (int)floor((hi[k] - lo[k]) / SPOT_GRID_M + 1e-9) + 1;
        best[k] = fmin(fmax(want[k], lo[k]), hi[k]);
    }
    if (spot_blocked(c, x, target, best[0], best[1], hx, hy)) {
        double best_d = INFINITY;
        for (int i = 0; i < steps[0]; i++)
            for (int j = 0; j < steps[1]; j++) {
                double px = steps[0] > 1 ? lo[0] + (hi[0] - lo[0]) * i / (steps[0] - 1) : lo[0];
                double py = steps[1] > 1 ? lo[1] + (hi[1] - lo[1]) * j / (steps[1] - 1) : lo[1];
                double d = hypot(px - want[0], py - want[1]);
                if (d >= best_d - 1e-12 || spot_blocked(c, x, target, px, py, hx, hy)) continue;
                best_d = d;
                best[0] = px;
                best[1] = py;
            }
        if (!isfinite(best_d)) return -1;
    }
    *spot = kb_point_to_world(t->o.position, t->o.orientation, vec3_make(best[0], best[1], sf->centre.z));
    *rot = yaw_quat(yaw_of(s->o.orientation));
    return 0;
}

static int place_targets(ctx *c, const void *arg, vec3 pos, double facing, htarget *out)
{
    (void)facing;
    const place_arg *a = arg;
    vec3 spot;
    quat rot;
    if (place_spot(c, a->x, a->target, pos, &spot, &rot)) return -1;
    int n = 0;
    for (int h = 0; h < 2; h++)
        if (c->hand[h].object == a->x)
            out[n++] = (htarget){(kb_hand)h, kb_point_to_world(spot, rot, c->hand[h].grip)};
    return n;
}

static void release(ctx *c, int x)
{
    for (int h = 0; h < 2; h++)
        if (c->hand[h].object == x) c->hand[h].object = -1;
}

static int place_one(ctx *c, const ast_instr *in, int x, int target)
{
    const sobj *t = &c->obj[target];
    if (check_held(c, in->object, x, "place") || check_hand_holds(c, in, x)) return -1;
    if (target == x) return report(c, DIAG_ERROR, in->target->span, "cannot place '%s' on itself", t->o.name);
    if (rests_on(c, target, x))
        return report(c, DIAG_ERROR, in->target->span, "cannot place '%s' on '%s', which rests on it",
                      c->obj[x].o.name, t->o.name);
    if (!t->nsurf)
        return report(c, DIAG_ERROR, in->target->span, "'%s' has no surface to place things on", t->o.name);
    place_arg a = {x, target};
    htarget tg[2];
    if (ensure_reach(c, target, place_targets, &a, tg) < 0) {
        if (c->failed) return -1;
        return report(c, DIAG_ERROR, in->target->span, "no free space on '%s' for '%s'", t->o.name,
                      c->obj[x].o.name);
    }
    vec3 spot;
    quat rot;
    place_spot(c, x, target, c->pos, &spot, &rot);
    sema_step *st = new_step(c, IR_PLACE);
    if (!st) return oom(c);
    st->object = x;
    st->target = target;
    st->hand = ir_hand_of_mask(hands_of(c, x));
    vec3 down = vec3_make(0, 0, -1);
    for (int h = 0; h < 2; h++)
        if (c->hand[h].object == x) {
            add_key(st, (kb_hand)h, IR_LABEL_CONTACT, kb_point_to_world(spot, rot, c->hand[h].grip), &down);
            add_event(st, IR_EVENT_DETACH, IR_LABEL_CONTACT, (kb_hand)h, x);
        }
    release(c, x);
    move_group(c, x, spot, rot);
    c->obj[x].on = target;
    c->obj[x].on_surface = 0;
    return 0;
}

static int do_place(ctx *c, const ast_instr *in)
{
    ref r, t;
    if (resolve(c, in->object, WANT_OBJECT, &r) || resolve(c, in->target, WANT_OBJECT | WANT_PLACE, &t)) return -1;
    if (t.is_place)
        return report(c, DIAG_ERROR, in->target->span,
                      "'%s' is a place to stand; place things on an object with a surface", t.place.name);
    if (t.n != 1)
        return report(c, DIAG_ERROR, in->target->span, "'%s' names %d objects; name one", in->target->text, t.n);
    for (int i = 0; i < r.n; i++)
        if (place_one(c, in, r.obj[i], t.obj[0])) return -1;
    return 0;
}

/* ================================================================ insert, screw */

/* The target's first free hole: threaded ones only for screws; inserts
 * prefer plain holes and sockets. */
static int free_hole(const ctx *c, int target, int screw)
{
    const sobj *t = &c->obj[target];
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i < t->nholes; i++) {
            const kb_hole *h = &t->holes[i];
            int thread = h->kind == KB_HOLE_THREAD;
            if (screw ? !thread : (pass == 0) == thread) continue;
            int taken = 0;
            for (int k = 0; k < c->ntaken && !taken; k++) taken = c->taken[k] == h->id;
            if (!taken) return i;
        }
    return -1;
}

/* Pose of part x in hole h of target, pushed in by `depth` along the axis. */
static void seat(const ctx *c, int x, int target, const kb_hole *h, double depth, vec3 *pos, quat *rot)
{
    const sobj *s = &c->obj[x], *t = &c->obj[target];
    vec3 axis = kb_dir_to_world(t->o.orientation, h->axis);
    vec3 mouth = obj_point(t, h->mouth);
    vec3 down = quat_rotate(s->o.orientation, vec3_make(0, 0, -1));
    *rot = quat_normalize(quat_mul(quat_between(down, axis), s->o.orientation));
    *pos = vec3_add(mouth, vec3_scale(axis, depth));
}

static double seat_depth(const sobj *s, const kb_hole *h) { return fmin(h->depth_m, s->o.size.z); }

typedef struct {
    int x, target, hole;  /* hole: index into the target's holes */
    int part_mask;        /* hands holding the part */
    int tool, tool_hand;  /* tool object and its hand, or -1 */
    int free_hand;        /* screwing by hand a part already in the hole, or -1 */
} fit_arg;

/* Where the hands go for an insert or screw: the part's grip at the mouth
 * (start_contact) and seated (contact); the tool's grip with its tip on the
 * seated part's head; a free hand on the head. */
static int fit_keys(const ctx *c, const fit_arg *a, sema_keyframe *keys, int *nkeys)
{
    const sobj *s = &c->obj[a->x];
    const kb_hole *h = &c->obj[a->target].holes[a->hole];
    vec3 axis = kb_dir_to_world(c->obj[a->target].o.orientation, h->axis);
    vec3 p0, p1;
    quat r0, r1;
    seat(c, a->x, a->target, h, 0, &p0, &r0);
    seat(c, a->x, a->target, h, seat_depth(s, h), &p1, &r1);
    vec3 head = kb_point_to_world(p1, r1, vec3_make(0, 0, s->o.size.z));
    int n = 0;
    for (int hh = 0; hh < 2; hh++) {
        if (!(a->part_mask & hand_bit(hh))) continue;
        keys[n++] = (sema_keyframe){(kb_hand)hh, IR_LABEL_START_CONTACT, kb_point_to_world(p0, r0, c->hand[hh].grip),
                                    0, {0, 0, 0}};
        if (a->tool < 0)
            keys[n++] = (sema_keyframe){(kb_hand)hh, IR_LABEL_CONTACT, kb_point_to_world(p1, r1, c->hand[hh].grip), 1,
                                        axis};
    }
    if (a->tool >= 0) {
        const sobj *t = &c->obj[a->tool];
        double reach = vec3_dist(t->tool.tip, c->hand[a->tool_hand].grip);
        keys[n++] = (sema_keyframe){(kb_hand)a->tool_hand, IR_LABEL_CONTACT, vec3_sub(head, vec3_scale(axis, reach)),
                                    1, axis};
    } else if (a->free_hand >= 0) {
        keys[n++] = (sema_keyframe){(kb_hand)a->free_hand, IR_LABEL_CONTACT, head, 1, axis};
    }
    *nkeys = n;
    return n;
}

static int fit_targets(ctx *c, const void *arg, vec3 pos, double facing, htarget *out)
{
    (void)pos;
    (void)facing;
    sema_keyframe keys[SEMA_MAX_KEYS];
    int n, m = 0;
    fit_keys(c, arg, keys, &n);
    /* the reach test needs each hand's deepest target */
    for (int i = 0; i < n; i++) {
        int k = 0;
        while (k < m && out[k].hand != keys[i].hand) k++;
        if (k == m) m++;
        out[k] = (htarget){keys[i].hand, keys[i].position};
    }
    return m;
}

static int fit_step(ctx *c, ir_action_kind kind, const fit_arg *a, double turns)
{
    htarget t[2];
    if (ensure_reach(c, a->target, fit_targets, a, t) < 0) return -1;
    sema_step *st = new_step(c, kind);
    if (!st) return oom(c);
    st->object = a->x;
    st->target = a->target;
    st->tool = a->tool;
    st->turns = turns;
    fit_keys(c, a, st->keys, &st->nkeys);
    int mask = a->part_mask | (a->tool_hand >= 0 ? hand_bit(a->tool_hand) : 0) |
               (a->free_hand >= 0 ? hand_bit(a->free_hand) : 0);
    st->hand = ir_hand_of_mask(mask);
    for (int h = 0; h < 2; h++)
        if (a->part_mask & hand_bit(h)) add_event(st, IR_EVENT_DETACH, IR_LABEL_CONTACT, (kb_hand)h, a->x);
    const kb_hole *h = &c->obj[a->target].holes[a->hole];
    sobj *s = &c->obj[a->x];
    vec3 p;
    quat r;
    seat(c, a->x, a->target, h, seat_depth(s, h), &p, &r);
    release(c, a->x);
    move_group(c, a->x, p, r);
    if (s->hole_host < 0) {
        if (c->ntaken == c->taken_cap) {
            int cap = c->taken_cap ? 2 * c->taken_cap : 16;
            int64_t *t2 = realloc(c->taken, (size_t)cap * sizeof *t2);
            if (!t2) return oom(c);
            c->taken = t2;
            c->taken_cap = cap;
        }
        c->taken[c->ntaken++] = h->id;
    }
    s->hole_host = a->target;
    s->hole_id = h->id;
    s->on = -1;
    return 0;
}

static int no_hole(ctx *c, const ast_instr *in, int target, int screw)
{
    const sobj *t = &c->obj[target];
    int any = 0;
    for (int i = 0; i < t->nholes; i++) any |= !screw || t->holes[i].kind == KB_HOLE_THREAD;
    const char *kind = screw ? "threaded hole" : "hole or socket";
    if (!any) return report(c, DIAG_ERROR, in->target->span, "'%s' has no %s", t->o.name, kind);
    return report(c, DIAG_ERROR, in->target->span, "every %s of '%s' is taken", kind, t->o.name);
}

static int do_insert(ctx *c, const ast_instr *in)
{
    int x, target;
    if (resolve_one(c, in->object, "insert", &x) || resolve_one(c, in->target, "insert", &target)) return -1;
    if (check_held(c, in->object, x, "insert") || check_hand_holds(c, in, x)) return -1;
    if (target == x) return report(c, DIAG_ERROR, in->target->span, "cannot insert '%s' into itself", c->obj[x].o.name);
    int hole = free_hole(c, target, 0);
    if (hole < 0) return no_hole(c, in, target, 0);
    fit_arg a = {.x = x, .target = target, .hole = hole, .part_mask = hands_of(c, x), .tool = -1, .tool_hand = -1,
                 .free_hand = -1};
    return fit_step(c, IR_INSERT, &a, 0);
}

static int do_screw(ctx *c, const ast_instr *in)
{
    int x, target, tool = -1;
    if (resolve_one(c, in->object, "screw", &x) || resolve_one(c, in->target, "screw", &target)) return -1;
    if (target == x) return report(c, DIAG_ERROR, in->target->span, "cannot screw '%s' into itself", c->obj[x].o.name);
    if (in->tool) {
        if (resolve_one(c, in->tool, "screw", &tool)) return -1;
        if (!c->obj[tool].is_tool)
            return report(c, DIAG_ERROR, in->tool->span, "'%s' is not a tool", c->obj[tool].o.name);
        if (!hands_of(c, tool)) {
            if (c->obj[tool].uncertain || c->hands_uncertain) return quiet_fail(c);
            return report(c, DIAG_ERROR, in->tool->span, "no hand holds '%s' (pick it first)", c->obj[tool].o.name);
        }
        if (hands_of(c, tool) == HANDS_BOTH)
            return report(c, DIAG_ERROR, in->tool->span, "'%s' is held with both hands; a tool works in one",
                          c->obj[tool].o.name);
    }
    fit_arg a = {.x = x, .target = target, .hole = -1, .part_mask = hands_of(c, x), .tool = tool,
                 .tool_hand = tool < 0 ? -1 : hands_of(c, tool) == HAND_L ? KB_HAND_LEFT : KB_HAND_RIGHT,
                 .free_hand = -1};
    const sobj *s = &c->obj[x];
    int want = mask_of_ast_hand(in->hand);
    if (a.part_mask) {
        if (check_hand_holds(c, in, x)) return -1;
        a.hole = free_hole(c, target, 1);
        if (a.hole < 0) return no_hole(c, in, target, 1);
    } else if (s->hole_host == target) {
        for (int i = 0; i < c->obj[target].nholes; i++)
            if (c->obj[target].holes[i].id == s->hole_id) a.hole = i;
        if (c->obj[target].holes[a.hole].kind != KB_HOLE_THREAD)
            return report(c, DIAG_ERROR, in->object->span, "'%s' sits in a plain hole of '%s'; screws need a thread",
                          s->o.name, c->obj[target].o.name);
        int working = a.tool_hand >= 0 ? hand_bit(a.tool_hand) : 0;
        if (!working) {
            /* by hand: the requested hand, else the free right, else the free left */
            kb_hand h = want == HAND_L                      ? KB_HAND_LEFT
                        : want == HAND_R                    ? KB_HAND_RIGHT
                        : c->hand[KB_HAND_RIGHT].object < 0 ? KB_HAND_RIGHT
                                                            : KB_HAND_LEFT;
            if (want == HANDS_BOTH)
                return report(c, DIAG_ERROR, hand_span(in), "screwing by hand takes one hand, not both");
            if (c->hand[h].object >= 0) {
                if (!want) return hand_busy(c, in->span, "no free hand to turn '%s': both hands are full", s->o.name);
                return hand_busy(c, hand_span(in), "no free hand to turn '%s': the %s hand holds '%s'", s->o.name,
                                 hand_word(h), c->obj[c->hand[h].object].o.name);
            }
            a.free_hand = h;
        } else if (want && want != working) {
            return report(c, DIAG_ERROR, hand_span(in), "'%s' is in %s, not %s", c->obj[tool].o.name,
                          mask_words(working), mask_words(want));
        }
    } else {
        if (s->uncertain || c->hands_uncertain) return quiet_fail(c);
        return report(c, DIAG_ERROR, in->object->span, "cannot screw '%s': no hand holds it and it is not in '%s'",
                      s->o.name, c->obj[target].o.name);
    }
    const kb_hole *h = &c->obj[target].holes[a.hole];
    double turns = in->turns > 0 ? in->turns : h->turns;
    return fit_step(c, IR_SCREW, &a, turns);
}

/* ================================================================ transfer */

static int do_transfer(ctx *c, const ast_instr *in)
{
    int x;
    if (resolve_one(c, in->object, "transfer", &x)) return -1;
    sobj *s = &c->obj[x];
    if (check_held(c, in->object, x, "transfer")) return -1;
    int m = hands_of(c, x);
    kb_hand to = in->hand == AST_HAND_LEFT ? KB_HAND_LEFT : KB_HAND_RIGHT,
            from = to == KB_HAND_LEFT ? KB_HAND_RIGHT : KB_HAND_LEFT;
    if (m == HANDS_BOTH)
        return report(c, DIAG_ERROR, in->object->span, "'%s' is held with both hands; place it to change the grip",
                      s->o.name);
    if (c->hand[to].object == x)
        return report(c, DIAG_ERROR, hand_span(in), "'%s' is already in the %s hand", s->o.name, hand_word(to));
    if (c->hand[to].object >= 0)
        return hand_busy(c, hand_span(in), "the %s hand already holds '%s'", hand_word(to),
                         c->obj[c->hand[to].object].o.name);
    if (!s->ngrasps[to])
        return report(c, DIAG_ERROR, hand_span(in), "'%s' has no grasp point for the %s hand", s->o.name,
                      hand_word(to));
    /* the giving hand brings the object to the meeting point in front of the body */
    vec3 meet = vec3_add(vec3_add(c->pos, vec3_scale(forward_dir(c->facing), SEMA_TRANSFER_FORWARD_M)),
                         vec3_make(0, 0, SEMA_TRANSFER_HEIGHT_M));
    vec3 p = vec3_sub(meet, quat_rotate(s->o.orientation, c->hand[from].grip));
    move_group(c, x, p, s->o.orientation);
    pick_plan pp = {x, to, {-1, -1}};
    choose_grasps(c, &pp, c->pos, c->facing);
    const kb_grasp *g = &s->grasps[to][pp.chosen[to]];
    sema_step *st = new_step(c, IR_TRANSFER);
    if (!st) return oom(c);
    st->object = x;
    st->hand = to == KB_HAND_LEFT ? IR_HAND_LEFT : IR_HAND_RIGHT;
    vec3 approach = kb_dir_to_world(s->o.orientation, g->approach);
    add_key(st, from, IR_LABEL_CONTACT, meet, NULL);
    add_key(st, to, IR_LABEL_CONTACT, obj_point(s, g->position), &approach);
    add_event(st, IR_EVENT_ATTACH, IR_LABEL_CONTACT, to, x);
    add_event(st, IR_EVENT_DETACH, IR_LABEL_CONTACT, from, x);
    c->hand[to].object = x;
    c->hand[to].grip = g->position;
    c->hand[from].object = -1;
    return 0;
}

/* ================================================================ driver */

static int is_hand_work(ast_kind k)
{
    return k == AST_PICK || k == AST_PLACE || k == AST_CARRY || k == AST_INSERT || k == AST_SCREW ||
           k == AST_TRANSFER;
}

static int analyse(ctx *c, const ast_instr *in)
{
    switch (in->kind) {
    case AST_WALK: return do_walk_or_carry(c, in);
    case AST_TURN: return do_turn(c, in);
    case AST_TURN_TO: return do_turn_to(c, in);
    case AST_SIDESTEP: return do_sidestep(c, in);
    case AST_PICK: return do_pick(c, in);
    case AST_PLACE: return do_place(c, in);
    case AST_CARRY: return do_carry(c, in);
    case AST_INSERT: return do_insert(c, in);
    case AST_SCREW: return do_screw(c, in);
    case AST_TRANSFER: return do_transfer(c, in);
    case AST_LOOK: return do_look(c, in);
    case AST_WAIT: return do_wait(c, in);
    }
    return report(c, DIAG_ERROR, in->span, "unsupported instruction");
}

int sema_analyze(const ast_plan *ast, kb *k, const sema_options *opt, sema_plan *out, diag_sink *d)
{
    memset(out, 0, sizeof *out);
    ctx c = {.ast = ast, .k = k, .d = d, .out = out};
    c.env = opt ? opt->envelope : reach_envelope_default();
    c.hands_uncertain = opt && opt->incomplete;
    size_t errors_before = d->errors;
    const char *bad_env = reach_envelope_invalid(&c.env);
    if (bad_env) {
        diag_error(d, ast->file, 0, 0, "invalid reach envelope: %s", bad_env);
        return -1;
    }
    if (load_scene(&c) == 0) {
        if (ast->scene && strcasecmp(ast->scene, out->scene.name) != 0)
            report(&c, DIAG_ERROR, ast->scene_span, "the plan is for scene '%s', but '%s' holds scene '%s'",
                   ast->scene, kb_path(k), out->scene.name);
        for (size_t i = 0; i < ast->count; i++) {
            c.instr = ast->items[i];
            c.failed = 0;
            c.ntouched = 0;
            if (analyse(&c, c.instr) == 0 && !c.failed) continue;
            /* what a failed instruction touched is uncertain from here on */
            for (int t = 0; t < c.ntouched; t++) c.obj[c.touched[t]].uncertain = 1;
            if (is_hand_work(c.instr->kind)) c.hands_uncertain = 1;
        }
    }
    free_objects(&c);
    return d->errors > errors_before ? -1 : 0;
}

void sema_plan_free(sema_plan *p)
{
    free(p->objects);
    free(p->steps);
    memset(p, 0, sizeof *p);
}
