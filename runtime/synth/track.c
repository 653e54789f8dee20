/* track.c — effector tracks to per-frame IK targets (see track.h). */
#include "runtime/synth/track.h"

#include <stdlib.h>

int track_add(track *t, const track_seg *seg, diag_sink *d)
{
    if (seg->last < seg->first || (t->nsegs > 0 && seg->first <= t->segs[t->nsegs - 1].last))
        return diag_error(d, NULL, 0, 0, "track: segment [%d, %d] overlaps or precedes the last one", seg->first,
                          seg->last);
    if (t->nsegs == t->cap) {
        int cap = t->cap ? 2 * t->cap : 8;
        track_seg *s = realloc(t->segs, (size_t)cap * sizeof *s);
        if (!s) return diag_error(d, NULL, 0, 0, "out of memory");
        t->segs = s;
        t->cap = cap;
    }
    t->segs[t->nsegs++] = *seg;
    return 0;
}

track_seg *track_last(track *t) { return t->nsegs ? &t->segs[t->nsegs - 1] : NULL; }

void track_free(track *t)
{
    free(t->segs);
    t->segs = NULL;
    t->nsegs = t->cap = 0;
}

void track_span(const track_set *s, int *first, int *last)
{
    *first = 0;
    *last = -1;
    int any = 0;
    for (int i = 0; i < s->ntracks; i++) {
        const track *t = &s->tracks[i];
        if (t->nsegs == 0) continue;
        int a = t->segs[0].first - t->segs[0].blend_in, b = t->segs[t->nsegs - 1].last + t->segs[t->nsegs - 1].blend_out;
        if (!any || a < *first) *first = a;
        if (!any || b > *last) *last = b;
        any = 1;
    }
}

/* The segment's target point on frame f (clamped to its frames for lines). */
static vec3 seg_point(const track_seg *s, int f, const track_body *body)
{
    switch (s->kind) {
    case TRACK_LINE: {
        double t = s->last > s->first ? (double)(f - s->first) / (s->last - s->first) : 1.0;
        return vec3_lerp(s->a, s->b, ik_blend_weight(t));
    }
    case TRACK_BODY: {
        double c = cos(body->facing), sn = sin(body->facing);
        vec3 o = s->a; /* x left, z forward: facing a looks along (sin a, 0, cos a), its left is (cos a, 0, -sin a) */
        return vec3_make(body->origin.x + c * o.x + sn * o.z, body->origin.y + o.y, body->origin.z - sn * o.x + c * o.z);
    }
    default: return s->a;
    }
}

static ik_target seg_target(const track *t, vec3 p, int has_dir, vec3 dir)
{
    ik_target tg = {0};
    tg.joint = t->joint;
    tg.top = t->top;
    if (t->nsegs && t->segs[0].kind == TRACK_AIM) {
        tg.has_aim = 1;
        tg.aim_axis = t->axis;
        tg.aim_point = p;
        return tg;
    }
    tg.has_position = 1;
    tg.position = p;
    if (has_dir) {
        tg.has_aim = 1;
        tg.aim_axis = t->axis;
        tg.aim_point = vec3_add(p, vec3_scale(dir, 50.0));
    }
    return tg;
}

/* The target of a track on frame f and its weight (0: none). */
static double track_at(const track *t, int f, const track_body *body, const vec3 *gpos, const quat *grot,
                       ik_target *out, int *inside)
{
    const track_seg *prev = NULL, *next = NULL;
    for (int i = 0; i < t->nsegs; i++) {
        const track_seg *s = &t->segs[i];
        if (f >= s->first && f <= s->last) {
            *inside = s->kind != TRACK_BODY && !s->guide; /* carried poses and ways need not land exactly */
            *out = seg_target(t, seg_point(s, f, body), s->has_direction, s->direction);
            return 1;
        }
        if (s->last < f) prev = s;
        if (s->first > f && !next) next = s;
    }
    if (prev && next && next->first - prev->last <= prev->blend_out + next->blend_in) {
        double w = ik_blend_weight((double)(f - prev->last) / (next->first - prev->last));
        vec3 p = vec3_lerp(seg_point(prev, f, body), seg_point(next, f, body), w);
        int has_dir = prev->has_direction && next->has_direction;
        vec3 dir = has_dir ? vec3_norm(vec3_lerp(prev->direction, next->direction, w)) : vec3_make(0, 0, 0);
        *out = seg_target(t, p, has_dir, dir);
        return 1;
    }
    const track_seg *s = NULL;
    double w = 0;
    if (prev && f - prev->last < prev->blend_out) {
        s = prev;
        w = ik_blend_weight(1.0 - (double)(f - prev->last) / prev->blend_out);
    } else if (next && next->first - f < next->blend_in) {
        s = next;
        w = ik_blend_weight(1.0 - (double)(next->first - f) / next->blend_in);
    }
    if (!s || w <= 0) return 0;
    ik_target full = seg_target(t, seg_point(s, f, body), s->has_direction, s->direction);
    *out = ik_blend_target(&full, w, gpos, grot);
    return w;
}

int track_targets(void *user, int f, const vec3 *gpos, const quat *grot, ik_chain *chain, ik_target *targets,
                  int *full, diag_sink *d)
{
    const track_set *s = user;
    track_body body = s->body(s->body_user, gpos, grot);
    int nt = 0;
    for (int i = 0; i < s->ntracks; i++) {
        ik_target tg;
        int inside = 0;
        if (track_at(&s->tracks[i], f, &body, gpos, grot, &tg, &inside) <= 0) continue;
        if (nt == IK_MAX_TARGETS) return diag_error(d, NULL, 0, 0, "track: more than %d targets on frame %d", IK_MAX_TARGETS, f);
        if (ik_chain_merge(chain, &s->tracks[i].chain, d)) return -1;
        targets[nt++] = tg;
        *full |= inside;
    }
    return nt;
}
