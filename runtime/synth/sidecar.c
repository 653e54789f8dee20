/* sidecar.c — the OUT.json sidecar: building, writing (jansson, deterministic) and reading. */
#include "runtime/synth/sidecar.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/fileio.h"

/* ================================================================ building */

static char *dup_str(const char *s)
{
    if (!s) return NULL;
    size_t n = strlen(s) + 1;
    char *c = malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

static void copy_name(char *dst, const char *src)
{
    snprintf(dst, SIDECAR_NAME_MAX, "%s", src ? src : "");
}

/* Grows a typed array by one zeroed element; NULL on allocation failure. */
static void *grow(void **items, size_t *n, size_t *cap, size_t size)
{
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 8;
        void *ni = realloc(*items, nc * size);
        if (!ni) return NULL;
        *items = ni;
        *cap = nc;
    }
    void *e = (char *)*items + *n * size;
    memset(e, 0, size);
    (*n)++;
    return e;
}
#define GROW(arr, n, cap) grow((void **)&(arr), &(n), &(cap), sizeof *(arr))

void sidecar_init(sidecar *s)
{
    memset(s, 0, sizeof *s);
    s->ir_name = dup_str("");
    s->model_file = dup_str("");
}

static void action_free(sidecar_action *a)
{
    free(a->source_file);
    free(a->source_text);
    free(a->prims);
    free(a->labels);
    for (size_t i = 0; i < a->nevents; i++) free(a->events[i].object);
    free(a->events);
    free(a->constraints);
    free(a->composition);
}

void sidecar_free(sidecar *s)
{
    for (size_t i = 0; i < s->nactions; i++) action_free(&s->actions[i]);
    free(s->actions);
    free(s->ir_name);
    free(s->model_file);
    memset(s, 0, sizeof *s);
}

int sidecar_set_names(sidecar *s, const char *ir_name, const char *model_file)
{
    char *a = dup_str(ir_name ? ir_name : ""), *b = dup_str(model_file ? model_file : "");
    if (!a || !b) {
        free(a);
        free(b);
        return -1;
    }
    free(s->ir_name);
    free(s->model_file);
    s->ir_name = a;
    s->model_file = b;
    return 0;
}

sidecar_action *sidecar_add_action(sidecar *s, int index, const ir_action *a)
{
    sidecar_action *sa = GROW(s->actions, s->nactions, s->actions_cap);
    if (!sa) return NULL;
    sa->index = index;
    sa->kind = a->kind;
    sa->hand = a->hand;
    const ir_source *src = &a->source;
    sa->has_source = src->file || src->text || src->line;
    sa->source_line = src->line;
    sa->source_col = src->col;
    sa->source_file = dup_str(src->file);
    sa->source_text = dup_str(src->text);
    if ((src->file && !sa->source_file) || (src->text && !sa->source_text)) {
        action_free(sa);
        s->nactions--;
        return NULL;
    }
    return sa;
}

sidecar_prim *sidecar_add_prim(sidecar_action *a, const char *name, int first, int last, sidecar_origin origin,
                               double loglik)
{
    sidecar_prim *p = GROW(a->prims, a->nprims, a->prims_cap);
    if (!p) return NULL;
    copy_name(p->name, name);
    p->first = first;
    p->last = last;
    p->origin = origin;
    p->loglik = loglik;
    return p;
}

int sidecar_add_composition(sidecar_action *a, const char *text)
{
    size_t old = a->composition ? strlen(a->composition) : 0, n = old + strlen(text) + 3;
    char *c = realloc(a->composition, n);
    if (!c) return -1;
    snprintf(c + old, n - old, "%s%s", old ? "; " : "", text);
    a->composition = c;
    return 0;
}

sidecar_label *sidecar_add_label(sidecar_action *a, const char *label, int frame)
{
    sidecar_label *l = GROW(a->labels, a->nlabels, a->labels_cap);
    if (!l) return NULL;
    copy_name(l->label, label);
    l->frame = frame;
    return l;
}

sidecar_event *sidecar_add_event(sidecar_action *a, ir_event_kind kind, const char *label, const char *joint,
                                 const char *object, int frame)
{
    char *obj = dup_str(object);
    if (object && !obj) return NULL;
    sidecar_event *e = GROW(a->events, a->nevents, a->events_cap);
    if (!e) {
        free(obj);
        return NULL;
    }
    e->kind = kind;
    copy_name(e->label, label);
    copy_name(e->joint, joint);
    e->object = obj;
    e->frame = frame;
    return e;
}

sidecar_constraint *sidecar_add_constraint(sidecar_action *a)
{
    return GROW(a->constraints, a->nconstraints, a->constraints_cap);
}

const sidecar_action *sidecar_action_at(const sidecar *s, int frame)
{
    for (size_t i = 0; i < s->nactions; i++)
        if (frame >= s->actions[i].first && frame <= s->actions[i].last) return &s->actions[i];
    return NULL;
}

/* ================================================================ writing */

/* Rounded to 1e-3, no negative zero (adding +0.0 turns -0.0 into +0.0). */
static json_t *jnum(double x)
{
    if (!isfinite(x)) return json_null();
    return json_real(round(x * 1000.0) / 1000.0 + 0.0);
}

static json_t *jpoint(vec3 v, unsigned mask)
{
    json_t *a = json_array();
    for (int k = 0; k < 3; k++)
        json_array_append_new(a, (mask & (1u << k)) ? jnum(vec3_get(v, k)) : json_null());
    return a;
}

static json_t *jrange(int first, int last)
{
    json_t *a = json_array();
    json_array_append_new(a, json_integer(first));
    json_array_append_new(a, json_integer(last));
    return a;
}

static json_t *jstr(const char *s) { return json_string(s ? s : ""); }

static json_t *action_json(const sidecar_action *a)
{
    json_t *o = json_object();
    json_object_set_new(o, "index", json_integer(a->index));
    json_object_set_new(o, "action", jstr(ir_action_name(a->kind)));
    json_object_set_new(o, "hand", jstr(ir_hand_name(a->hand)));
    if (a->has_source) {
        json_t *src = json_object();
        if (a->source_file) json_object_set_new(src, "file", jstr(a->source_file));
        if (a->source_line) json_object_set_new(src, "line", json_integer(a->source_line));
        if (a->source_col) json_object_set_new(src, "column", json_integer(a->source_col));
        if (a->source_text) json_object_set_new(src, "text", jstr(a->source_text));
        json_object_set_new(o, "source", src);
    }
    if (a->composition) json_object_set_new(o, "composition", jstr(a->composition));
    json_object_set_new(o, "frames", jrange(a->first, a->last));
    json_t *prims = json_array();
    for (size_t i = 0; i < a->nprims; i++) {
        const sidecar_prim *p = &a->prims[i];
        json_t *po = json_object();
        json_object_set_new(po, "name", jstr(p->name));
        json_object_set_new(po, "frames", jrange(p->first, p->last));
        json_object_set_new(po, "origin", jstr(p->origin == SIDECAR_CAPTURED ? "captured" : "composed"));
        if (p->variant[0]) json_object_set_new(po, "variant", jstr(p->variant));
        json_object_set_new(po, "loglik", jnum(p->loglik));
        json_array_append_new(prims, po);
    }
    json_object_set_new(o, "primitives", prims);
    json_t *labels = json_array();
    for (size_t i = 0; i < a->nlabels; i++) {
        json_t *lo = json_object();
        json_object_set_new(lo, "label", jstr(a->labels[i].label));
        json_object_set_new(lo, "frame", json_integer(a->labels[i].frame));
        json_array_append_new(labels, lo);
    }
    json_object_set_new(o, "labels", labels);
    json_t *events = json_array();
    for (size_t i = 0; i < a->nevents; i++) {
        const sidecar_event *e = &a->events[i];
        json_t *eo = json_object();
        json_object_set_new(eo, "event", jstr(ir_event_name(e->kind)));
        json_object_set_new(eo, "label", jstr(e->label));
        json_object_set_new(eo, "joint", jstr(e->joint));
        if (e->object) json_object_set_new(eo, "object", jstr(e->object));
        json_object_set_new(eo, "frame", json_integer(e->frame));
        json_array_append_new(events, eo);
    }
    json_object_set_new(o, "events", events);
    json_t *cons = json_array();
    for (size_t i = 0; i < a->nconstraints; i++) {
        const sidecar_constraint *c = &a->constraints[i];
        json_t *co = json_object();
        json_object_set_new(co, "index", json_integer(c->index));
        json_object_set_new(co, "type", jstr(c->kind == IR_TRAJECTORY ? "trajectory" : "keyframe"));
        json_object_set_new(co, "joint", jstr(c->joint));
        if (c->kind == IR_KEYFRAME) json_object_set_new(co, "label", jstr(c->label));
        json_object_set_new(co, "frame", json_integer(c->frame));
        json_object_set_new(co, "target", jpoint(c->target, c->mask));
        json_object_set_new(co, "achieved", jpoint(c->achieved, IR_AXIS_ALL));
        json_object_set_new(co, "error_cm", jnum(c->error_cm));
        if (c->has_facing) {
            json_object_set_new(co, "target_facing_deg", jnum(c->target_facing_deg));
            json_object_set_new(co, "achieved_facing_deg", jnum(c->achieved_facing_deg));
            json_object_set_new(co, "facing_error_deg", jnum(c->facing_error_deg));
        }
        json_array_append_new(cons, co);
    }
    json_object_set_new(o, "constraints", cons);
    return o;
}

char *sidecar_dumps(const sidecar *s)
{
    json_t *root = json_object();
    if (!root) return NULL;
    json_object_set_new(root, "format", json_string(SIDECAR_FORMAT_NAME));
    json_object_set_new(root, "version", json_integer(SIDECAR_VERSION));
    json_object_set_new(root, "ir", jstr(s->ir_name));
    json_t *model = json_object();
    json_object_set_new(model, "file", jstr(s->model_file));
    json_object_set_new(model, "fps", jnum(s->fps));
    json_object_set_new(model, "joints", json_integer(s->njoints));
    json_object_set_new(root, "model", model);
    json_object_set_new(root, "seed", json_integer((json_int_t)s->seed));
    json_object_set_new(root, "frames", json_integer(s->nframes));
    json_t *actions = json_array();
    for (size_t i = 0; i < s->nactions; i++) json_array_append_new(actions, action_json(&s->actions[i]));
    json_object_set_new(root, "actions", actions);
    /* 12 significant digits print every value rounded to 1e-3 below 1e9 exactly as written */
    char *text = json_dumps(root, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(12));
    json_decref(root);
    return text;
}

int sidecar_write_file(const sidecar *s, const char *path, diag_sink *d)
{
    char *text = sidecar_dumps(s);
    if (!text) return diag_error(d, path, 0, 0, "out of memory writing the sidecar");
    atomic_file af;
    if (atomic_open(&af, path, d)) {
        free(text);
        return -1;
    }
    int ok = fputs(text, af.fp) >= 0 && fputc('\n', af.fp) != EOF;
    free(text);
    if (!ok) {
        atomic_abort(&af);
        return diag_error(d, path, 0, 0, "write error");
    }
    return atomic_commit(&af, d);
}

/* ================================================================ reading */

typedef struct {
    const char *file;
    diag_sink *d;
    char path[160];
} rctx;

static int rerr(rctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int rerr(rctx *c, const char *fmt, ...)
{
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return diag_error(c->d, c->file, 0, 0, "%s: %s", c->path, msg);
}

static void set_path(rctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void set_path(rctx *c, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(c->path, sizeof c->path, fmt, ap);
    va_end(ap);
}

static int get_int(rctx *c, json_t *o, const char *key, int *out)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_integer(v) || json_integer_value(v) < -2147483647 || json_integer_value(v) > 2147483647)
        return rerr(c, "\"%s\": expected an integer", key);
    *out = (int)json_integer_value(v);
    return 0;
}

static int get_num(rctx *c, json_t *o, const char *key, double *out)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_number(v)) return rerr(c, "\"%s\": expected a number", key);
    *out = json_number_value(v);
    return 0;
}

static int get_name(rctx *c, json_t *o, const char *key, char *out)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_string(v) || strlen(json_string_value(v)) >= SIDECAR_NAME_MAX)
        return rerr(c, "\"%s\": expected a string of fewer than %d bytes", key, SIDECAR_NAME_MAX);
    copy_name(out, json_string_value(v));
    return 0;
}

static int get_range(rctx *c, json_t *o, const char *key, int *first, int *last)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_array(v) || json_array_size(v) != 2 || !json_is_integer(json_array_get(v, 0)) ||
        !json_is_integer(json_array_get(v, 1)))
        return rerr(c, "\"%s\": expected [first, last]", key);
    *first = (int)json_integer_value(json_array_get(v, 0));
    *last = (int)json_integer_value(json_array_get(v, 1));
    if (*first < 0 || *last < *first) return rerr(c, "\"%s\": bad frame range", key);
    return 0;
}

static int get_point(rctx *c, json_t *o, const char *key, vec3 *p, unsigned *mask)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_array(v) || json_array_size(v) != 3) return rerr(c, "\"%s\": expected an array of 3", key);
    *p = vec3_zero();
    *mask = 0;
    for (int k = 0; k < 3; k++) {
        json_t *e = json_array_get(v, (size_t)k);
        if (json_is_null(e)) continue;
        if (!json_is_number(e)) return rerr(c, "\"%s\": expected numbers or null", key);
        *p = vec3_set(*p, k, json_number_value(e));
        *mask |= 1u << k;
    }
    return 0;
}

static json_t *get_array(rctx *c, json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    if (!json_is_array(v)) rerr(c, "\"%s\": expected an array", key);
    return json_is_array(v) ? v : NULL;
}

static int parse_constraint(rctx *c, json_t *co, sidecar_action *a)
{
    sidecar_constraint *sc = sidecar_add_constraint(a);
    if (!sc) return rerr(c, "out of memory");
    json_t *type = json_object_get(co, "type");
    const char *t = json_is_string(type) ? json_string_value(type) : "";
    if (strcmp(t, "trajectory") == 0)
        sc->kind = IR_TRAJECTORY;
    else if (strcmp(t, "keyframe") == 0)
        sc->kind = IR_KEYFRAME;
    else
        return rerr(c, "\"type\": expected \"trajectory\" or \"keyframe\"");
    unsigned amask;
    if (get_int(c, co, "index", &sc->index) || get_name(c, co, "joint", sc->joint) ||
        (sc->kind == IR_KEYFRAME && get_name(c, co, "label", sc->label)) || get_int(c, co, "frame", &sc->frame) ||
        get_point(c, co, "target", &sc->target, &sc->mask) || get_point(c, co, "achieved", &sc->achieved, &amask) ||
        get_num(c, co, "error_cm", &sc->error_cm))
        return -1;
    if (amask != IR_AXIS_ALL) return rerr(c, "\"achieved\": expected 3 numbers");
    sc->has_facing = json_object_get(co, "target_facing_deg") != NULL;
    if (sc->has_facing && (get_num(c, co, "target_facing_deg", &sc->target_facing_deg) ||
                           get_num(c, co, "achieved_facing_deg", &sc->achieved_facing_deg) ||
                           get_num(c, co, "facing_error_deg", &sc->facing_error_deg)))
        return -1;
    return 0;
}

static int parse_action(rctx *c, size_t ai, json_t *ao, sidecar *s)
{
    set_path(c, "actions[%zu]", ai);
    if (!json_is_object(ao)) return rerr(c, "expected an object");
    ir_action proto;
    memset(&proto, 0, sizeof proto);
    json_t *an = json_object_get(ao, "action"), *hn = json_object_get(ao, "hand");
    int kind = json_is_string(an) ? ir_action_from_name(json_string_value(an)) : -1;
    if (kind < 0) return rerr(c, "\"action\": unknown action");
    proto.kind = (ir_action_kind)kind;
    const char *hand = json_is_string(hn) ? json_string_value(hn) : "";
    int h;
    for (h = IR_HAND_NONE; h <= IR_HAND_BOTH; h++)
        if (strcmp(hand, ir_hand_name((ir_hand)h)) == 0) break;
    if (h > IR_HAND_BOTH) return rerr(c, "\"hand\": expected none, left, right or both");
    proto.hand = (ir_hand)h;
    json_t *src = json_object_get(ao, "source");
    if (src) {
        if (!json_is_object(src)) return rerr(c, "\"source\": expected an object");
        json_t *f = json_object_get(src, "file"), *t = json_object_get(src, "text");
        json_t *l = json_object_get(src, "line"), *col = json_object_get(src, "column");
        proto.source.file = json_is_string(f) ? (char *)json_string_value(f) : NULL;
        proto.source.text = json_is_string(t) ? (char *)json_string_value(t) : NULL;
        proto.source.line = json_is_integer(l) ? (int)json_integer_value(l) : 0;
        proto.source.col = json_is_integer(col) ? (int)json_integer_value(col) : 0;
    }
    int index;
    if (get_int(c, ao, "index", &index)) return -1;
    sidecar_action *a = sidecar_add_action(s, index, &proto);
    if (!a) return rerr(c, "out of memory");
    a->has_source = src != NULL;
    json_t *comp = json_object_get(ao, "composition");
    if (comp && !json_is_string(comp)) return rerr(c, "\"composition\": expected a string");
    if (comp && sidecar_add_composition(a, json_string_value(comp))) return rerr(c, "out of memory");
    if (get_range(c, ao, "frames", &a->first, &a->last)) return -1;
    json_t *arr = get_array(c, ao, "primitives");
    if (!arr) return -1;
    for (size_t i = 0; i < json_array_size(arr); i++) {
        json_t *po = json_array_get(arr, i);
        set_path(c, "actions[%zu].primitives[%zu]", ai, i);
        char name[SIDECAR_NAME_MAX];
        int first = 0, last = 0;
        double ll = 0;
        json_t *origin = json_object_get(po, "origin"), *variant = json_object_get(po, "variant");
        const char *on = json_is_string(origin) ? json_string_value(origin) : "";
        const char *vn = json_is_string(variant) ? json_string_value(variant) : "";
        if (!json_is_object(po)) return rerr(c, "expected an object");
        if (get_name(c, po, "name", name) || get_range(c, po, "frames", &first, &last) ||
            get_num(c, po, "loglik", &ll))
            return -1;
        if (strcmp(on, "captured") && strcmp(on, "composed"))
            return rerr(c, "\"origin\": expected \"captured\" or \"composed\"");
        if (variant && strcmp(vn, "mirrored") && strcmp(vn, "symmetric"))
            return rerr(c, "\"variant\": expected \"mirrored\" or \"symmetric\"");
        sidecar_prim *sp = sidecar_add_prim(a, name, first, last, on[1] == 'a' ? SIDECAR_CAPTURED : SIDECAR_COMPOSED, ll);
        if (!sp) return rerr(c, "out of memory");
        snprintf(sp->variant, sizeof sp->variant, "%s", vn);
    }
    set_path(c, "actions[%zu]", ai);
    if (!(arr = get_array(c, ao, "labels"))) return -1;
    for (size_t i = 0; i < json_array_size(arr); i++) {
        json_t *lo = json_array_get(arr, i);
        set_path(c, "actions[%zu].labels[%zu]", ai, i);
        char label[SIDECAR_NAME_MAX];
        int frame;
        if (!json_is_object(lo)) return rerr(c, "expected an object");
        if (get_name(c, lo, "label", label) || get_int(c, lo, "frame", &frame)) return -1;
        if (!sidecar_add_label(a, label, frame)) return rerr(c, "out of memory");
    }
    set_path(c, "actions[%zu]", ai);
    if (!(arr = get_array(c, ao, "events"))) return -1;
    for (size_t i = 0; i < json_array_size(arr); i++) {
        json_t *eo = json_array_get(arr, i);
        set_path(c, "actions[%zu].events[%zu]", ai, i);
        char label[SIDECAR_NAME_MAX], joint[SIDECAR_NAME_MAX];
        int frame;
        if (!json_is_object(eo)) return rerr(c, "expected an object");
        json_t *ev = json_object_get(eo, "event"), *obj = json_object_get(eo, "object");
        const char *en = json_is_string(ev) ? json_string_value(ev) : "";
        if (strcmp(en, "attach") && strcmp(en, "detach")) return rerr(c, "\"event\": expected attach or detach");
        if (obj && !json_is_string(obj)) return rerr(c, "\"object\": expected a string");
        if (get_name(c, eo, "label", label) || get_name(c, eo, "joint", joint) || get_int(c, eo, "frame", &frame))
            return -1;
        if (!sidecar_add_event(a, en[0] == 'a' ? IR_EVENT_ATTACH : IR_EVENT_DETACH, label, joint,
                               obj ? json_string_value(obj) : NULL, frame))
            return rerr(c, "out of memory");
    }
    set_path(c, "actions[%zu]", ai);
    if (!(arr = get_array(c, ao, "constraints"))) return -1;
    for (size_t i = 0; i < json_array_size(arr); i++) {
        set_path(c, "actions[%zu].constraints[%zu]", ai, i);
        json_t *co = json_array_get(arr, i);
        if (!json_is_object(co)) return rerr(c, "expected an object");
        if (parse_constraint(c, co, a)) return -1;
    }
    return 0;
}

static int parse_root(rctx *c, json_t *root, sidecar *s)
{
    set_path(c, "(root)");
    if (!json_is_object(root)) return rerr(c, "expected an object");
    json_t *fmt = json_object_get(root, "format");
    if (!json_is_string(fmt) || strcmp(json_string_value(fmt), SIDECAR_FORMAT_NAME))
        return rerr(c, "\"format\": expected \"%s\"", SIDECAR_FORMAT_NAME);
    int version;
    if (get_int(c, root, "version", &version)) return -1;
    if (version != SIDECAR_VERSION) return rerr(c, "\"version\": %d is not supported", version);
    json_t *ir = json_object_get(root, "ir"), *model = json_object_get(root, "model");
    if (!json_is_string(ir)) return rerr(c, "\"ir\": expected a string");
    if (!json_is_object(model) || !json_is_string(json_object_get(model, "file")))
        return rerr(c, "\"model\": expected {\"file\", \"fps\", \"joints\"}");
    if (sidecar_set_names(s, json_string_value(ir), json_string_value(json_object_get(model, "file"))))
        return rerr(c, "out of memory");
    set_path(c, "model");
    if (get_num(c, model, "fps", &s->fps) || get_int(c, model, "joints", &s->njoints)) return -1;
    set_path(c, "(root)");
    json_t *seed = json_object_get(root, "seed");
    if (!json_is_integer(seed)) return rerr(c, "\"seed\": expected an integer");
    s->seed = (uint64_t)json_integer_value(seed);
    if (get_int(c, root, "frames", &s->nframes)) return -1;
    json_t *actions = get_array(c, root, "actions");
    if (!actions) return -1;
    for (size_t i = 0; i < json_array_size(actions); i++)
        if (parse_action(c, i, json_array_get(actions, i), s)) return -1;
    return 0;
}

int sidecar_parse(const char *name, const char *text, size_t len, sidecar *out, diag_sink *d)
{
    sidecar_init(out);
    json_error_t jerr;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &jerr);
    if (!root) {
        sidecar_free(out);
        return diag_error(d, name, jerr.line > 0 ? jerr.line : 0, jerr.line > 0 ? jerr.column : 0,
                          "invalid JSON: %s", jerr.text);
    }
    rctx c = {.file = name, .d = d};
    int rc = parse_root(&c, root, out);
    json_decref(root);
    if (rc) sidecar_free(out);
    return rc;
}

int sidecar_read_file(const char *path, sidecar *out, diag_sink *d)
{
    char *text;
    size_t len;
    memset(out, 0, sizeof *out);
    if (file_read_all(path, SIDECAR_MAX_FILE_BYTES, &text, &len, d)) return -1;
    int rc = sidecar_parse(path, text, len, out, d);
    free(text);
    return rc;
}
