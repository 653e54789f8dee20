/* lower.c — sema steps -> IR actions (see lower.h). */
#include "compiler/lower.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static double model_facing(double floor_deg)
{
    double a = fmod(kb_facing_to_model_deg(floor_deg), 360.0);
    if (a <= -180.0) a += 360.0;
    if (a > 180.0) a -= 360.0;
    return a;
}

static int set_ref(ir_object_ref *r, const sema_plan *sp, int index)
{
    if (index < 0) return 0;
    const kb_object *o = &sp->objects[index];
    char id[32];
    snprintf(id, sizeof id, "%lld", (long long)o->id);
    return ir_set_object_ref(r, id, o->name);
}

static int lower_step(const sema_plan *sp, const ast_plan *ast, const sema_step *s, ir_plan *out)
{
    ir_action *a = ir_add_action(out, s->kind);
    if (!a) return -1;
    a->hand = s->hand;
    char *text = malloc(s->instr->span.length + 4);
    int rc = text ? ir_set_source(a, ast->file, s->instr->span.line, s->instr->span.col,
                                  sema_instruction_text(ast, s->instr, 1, text, s->instr->span.length + 4))
                  : -1;
    free(text);
    if (rc || set_ref(&a->object, sp, s->object) || set_ref(&a->target, sp, s->target) ||
        set_ref(&a->tool, sp, s->tool))
        return -1;

    ir_params *p = &a->params;
    switch (s->kind) {
    case IR_TURN:
        p->present |= IR_PARAM_ANGLE;
        p->angle_deg = s->angle_deg;
        break;
    case IR_SIDESTEP:
        p->present |= IR_PARAM_DISTANCE | IR_PARAM_DIRECTION;
        p->distance_cm = 100.0 * s->distance_m;
        p->direction = s->direction;
        break;
    case IR_WAIT:
        p->present |= IR_PARAM_DURATION;
        p->duration_s = s->duration_s;
        break;
    case IR_SCREW:
        if (s->turns > 0) {
            p->present |= IR_PARAM_TURNS;
            p->turns = s->turns;
        }
        break;
    default:
        break;
    }
    if (s->has_look_at) {
        p->present |= IR_PARAM_LOOK_AT;
        p->look_at = kb_to_model_cm(s->look_at);
    }

    if (s->npath) {
        ir_point pts[SEMA_MAX_PATH];
        for (int i = 0; i < s->npath; i++) {
            vec3 m = kb_to_model_cm(s->path[i]);
            pts[i] = ir_point_floor(m.x, m.z);
        }
        ir_constraint *c = ir_add_trajectory(a, "Hips", pts, (size_t)s->npath);
        if (!c) return -1;
        if (s->has_end_facing) {
            c->traj.has_end_facing = 1;
            c->traj.end_facing_deg = model_facing(s->end_facing_deg);
        }
    }
    for (int i = 0; i < s->nkeys; i++) {
        const sema_keyframe *k = &s->keys[i];
        ir_hand h = k->hand == KB_HAND_LEFT ? IR_HAND_LEFT : IR_HAND_RIGHT;
        ir_constraint *c = ir_add_keyframe(a, ir_hand_joint(h), k->label, ir_point_xyz(kb_to_model_cm(k->position)));
        if (!c) return -1;
        if (k->has_approach) {
            c->key.has_approach = 1;
            c->key.approach = vec3_norm(kb_dir_to_model(k->approach));
        }
    }
    for (int i = 0; i < s->nevents; i++) {
        const sema_event *e = &s->events[i];
        char id[32];
        snprintf(id, sizeof id, "%lld", (long long)sp->objects[e->object].id);
        if (!ir_add_event(a, e->kind, e->label, ir_hand_joint(e->hand == KB_HAND_LEFT ? IR_HAND_LEFT : IR_HAND_RIGHT),
                          id))
            return -1;
    }
    return 0;
}

int lower_plan(const sema_plan *sp, const ast_plan *ast, ir_plan *out, diag_sink *d)
{
    ir_plan_init(out, ast->file);
    out->start_position = kb_to_model_cm(vec3_make(sp->scene.start_x, sp->scene.start_y, 0));
    out->start_facing_deg = model_facing(sp->scene.start_facing_deg);
    for (size_t i = 0; i < sp->nsteps; i++)
        if (lower_step(sp, ast, &sp->steps[i], out)) return diag_error(d, ast->file, 0, 0, "out of memory");
    return ir_validate(out, d);
}
