/* render.c — the PNG contact sheet and trajectory plots (cairo only here). */
#include "compiler/cli/render.h"

#include <cairo/cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/body.h"
#include "runtime/core/fileio.h"

/* ---------------------------------------------------------------- layout (pixels) */
enum {
    MARGIN = 20,
    HEADER_H = 56,
    ROW_LABEL_W = 90,
    PANEL_W = 150,
    PANEL_COLS = 10,
    PANEL_LABEL_H = 40,
    SIDE_H = 230,
    TOP_H = 150,
    PANEL_GAP = 12,
    PLOT_H = 430,
    PLOT_GAP = 90,
    IMAGE_W = MARGIN * 2 + ROW_LABEL_W + PANEL_W * PANEL_COLS,
};
#define PANEL_H (PANEL_LABEL_H + SIDE_H + TOP_H)

typedef struct {
    double r, g, b;
} rgb;

static const rgb C_INK = {0.10, 0.10, 0.10}, C_GRID = {0.88, 0.88, 0.88}, C_FRAME = {0.55, 0.55, 0.55};
static const rgb C_LEFT = {0.10, 0.35, 0.85}, C_RIGHT = {0.85, 0.15, 0.15}, C_CENTER = {0.25, 0.25, 0.25};
static const rgb C_HIPS = {0.15, 0.15, 0.15}, C_FOOT = {0.15, 0.60, 0.20}, C_TARGET = {0.95, 0.55, 0.0};

/* ---------------------------------------------------------------- the motion, in cm */
typedef struct {
    const skeleton *s;
    const motion *m;
    const sidecar *sc;
    int nj, nframes;
    double fps;
    vec3 *pos;       /* [nframes * nj] joints */
    vec3 *end;       /* [nframes * nj] End Sites (the joint itself without one) */
    double *lowest;  /* [nframes] lowest foot point height, NAN without feet */
    int side[SKEL_MAX_JOINTS]; /* BODY_LEFT, BODY_RIGHT or -1, inherited from parents */
    /* joints above the hips (a floor-projected root, as in Bandai-Namco BVH) are no bones */
    unsigned char above_hips[SKEL_MAX_JOINTS];
    body_roles roles;
    int side_axis;   /* horizontal axis of the side view: 0 (x) or 2 (z), the hips' main travel */
    double top_cm;   /* highest point over the clip */
    double grid_cm;  /* world grid of the panels: 50 cm for a human in cm */
} scene;

/* A "nice" tick step (1, 2 or 5 times a power of ten) for about n ticks over range. */
static double nice_step(double range, int n)
{
    double raw = range / n, p = pow(10, floor(log10(raw))), f = raw / p;
    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * p;
}

static int scene_init(scene *sc, const skeleton *s, const motion *m, const sidecar *side_car)
{
    memset(sc, 0, sizeof *sc);
    sc->s = s, sc->m = m, sc->sc = side_car;
    sc->nj = s->njoints, sc->nframes = m->nframes, sc->fps = m->fps;
    size_t n = (size_t)m->nframes * s->njoints;
    sc->pos = malloc(n * sizeof *sc->pos);
    sc->end = malloc(n * sizeof *sc->end);
    sc->lowest = malloc((size_t)m->nframes * sizeof *sc->lowest);
    if (!sc->pos || !sc->end || !sc->lowest) return -1;
    body_find_roles(s, &sc->roles);
    for (int j = 0; j < s->njoints; j++) {
        int side = body_side_of(s->joints[j].name);
        sc->side[j] = side >= 0 || s->joints[j].parent < 0 ? side : sc->side[s->joints[j].parent];
    }
    for (int j = s->joints[sc->roles.hips].parent; j >= 0; j = s->joints[j].parent) sc->above_hips[j] = 1;
    quat grot[SKEL_MAX_JOINTS];
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    sc->top_cm = -INFINITY;
    for (int f = 0; f < m->nframes; f++) {
        vec3 *p = sc->pos + (size_t)f * sc->nj, *e = sc->end + (size_t)f * sc->nj;
        fk_frame(s, m, f, p, grot);
        for (int j = 0; j < sc->nj; j++) e[j] = vec3_scale(fk_end_site(s, j, p, grot), s->unit_cm);
        for (int j = 0; j < sc->nj; j++) {
            p[j] = vec3_scale(p[j], s->unit_cm);
            sc->top_cm = fmax(sc->top_cm, fmax(p[j].y, e[j].y));
        }
        sc->lowest[f] = NAN;
        for (int k = 0; k < BODY_SIDES; k++) {
            int feet[2] = {sc->roles.foot[k], sc->roles.toes[k]};
            for (int i = 0; i < 2; i++)
                if (feet[i] >= 0) {
                    double y = fmin(p[feet[i]].y, e[feet[i]].y);
                    sc->lowest[f] = isnan(sc->lowest[f]) ? y : fmin(sc->lowest[f], y);
                }
        }
        vec3 h = p[sc->roles.hips];
        for (int a = 0; a < 3; a++) lo[a] = fmin(lo[a], vec3_get(h, a)), hi[a] = fmax(hi[a], vec3_get(h, a));
    }
    sc->side_axis = hi[0] - lo[0] > hi[2] - lo[2] ? 0 : 2;
    sc->grid_cm = nice_step(sc->top_cm > 1 ? sc->top_cm : 200, 4);
    return 0;
}

static void scene_free(scene *sc)
{
    free(sc->pos);
    free(sc->end);
    free(sc->lowest);
}

static vec3 at(const scene *sc, int f, int j) { return sc->pos[(size_t)f * sc->nj + j]; }

/* ---------------------------------------------------------------- drawing helpers */
static void set_rgb(cairo_t *cr, rgb c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

typedef enum { ALIGN_LEFT, ALIGN_CENTER, ALIGN_RIGHT } align;

static void text(cairo_t *cr, double x, double y, align a, double size, rgb c, const char *s)
{
    cairo_set_font_size(cr, size);
    cairo_text_extents_t ext;
    cairo_text_extents(cr, s, &ext);
    double dx = a == ALIGN_LEFT ? 0 : a == ALIGN_CENTER ? -ext.x_advance / 2 : -ext.x_advance;
    set_rgb(cr, c);
    cairo_move_to(cr, x + dx, y);
    cairo_show_text(cr, s);
}

static void line(cairo_t *cr, double x0, double y0, double x1, double y1)
{
    cairo_move_to(cr, x0, y0);
    cairo_line_to(cr, x1, y1);
    cairo_stroke(cr);
}

/* A data rectangle mapped onto a pixel box; y_down flips the vertical axis
 * (top views: z grows downward, as seen from above with x to the right). */
typedef struct {
    double x, y, w, h;
    double x0, x1, y0, y1;
    int y_down;
} axes;

static double ax_px(const axes *a, double v) { return a->x + (v - a->x0) / (a->x1 - a->x0) * a->w; }
static double ax_py(const axes *a, double v)
{
    double t = (v - a->y0) / (a->y1 - a->y0);
    return a->y_down ? a->y + t * a->h : a->y + a->h - t * a->h;
}

static void draw_axes(cairo_t *cr, const axes *a, const char *title, const char *xlabel, const char *ylabel)
{
    char buf[64];
    cairo_set_line_width(cr, 1);
    double xs = nice_step(a->x1 - a->x0, 8), ys = nice_step(a->y1 - a->y0, 6);
    for (double v = ceil(a->x0 / xs) * xs; v <= a->x1 + 1e-9; v += xs) {
        set_rgb(cr, C_GRID);
        line(cr, ax_px(a, v), a->y, ax_px(a, v), a->y + a->h);
        snprintf(buf, sizeof buf, "%g", fabs(v) < 1e-9 ? 0.0 : v);
        text(cr, ax_px(a, v), a->y + a->h + 16, ALIGN_CENTER, 11, C_INK, buf);
    }
    for (double v = ceil(a->y0 / ys) * ys; v <= a->y1 + 1e-9; v += ys) {
        set_rgb(cr, C_GRID);
        line(cr, a->x, ax_py(a, v), a->x + a->w, ax_py(a, v));
        snprintf(buf, sizeof buf, "%g", fabs(v) < 1e-9 ? 0.0 : v);
        text(cr, a->x - 6, ax_py(a, v) + 4, ALIGN_RIGHT, 11, C_INK, buf);
    }
    set_rgb(cr, C_FRAME);
    cairo_rectangle(cr, a->x, a->y, a->w, a->h);
    cairo_stroke(cr);
    text(cr, a->x, a->y - 10, ALIGN_LEFT, 14, C_INK, title);
    text(cr, a->x + a->w / 2, a->y + a->h + 36, ALIGN_CENTER, 12, C_INK, xlabel);
    cairo_save(cr);
    cairo_translate(cr, a->x - 48, a->y + a->h / 2);
    cairo_rotate(cr, -GEOM_PI / 2);
    text(cr, 0, 0, ALIGN_CENTER, 12, C_INK, ylabel);
    cairo_restore(cr);
}

typedef struct {
    const char *name;
    rgb color;
    int marker; /* 0 line, 1 target circle */
} legend_entry;

static void draw_legend(cairo_t *cr, double x, double y, const legend_entry *e, int n)
{
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85); /* readable over the curves */
    cairo_rectangle(cr, x - 6, y - 14, 150, 16 * n + 6);
    cairo_fill(cr);
    for (int i = 0; i < n; i++) {
        double yy = y + 16 * i;
        set_rgb(cr, e[i].color);
        cairo_set_line_width(cr, 2);
        if (e[i].marker) {
            cairo_new_sub_path(cr);
            cairo_arc(cr, x + 10, yy - 4, 4, 0, 2 * GEOM_PI);
            cairo_stroke(cr);
        } else line(cr, x, yy - 4, x + 20, yy - 4);
        text(cr, x + 26, yy, ALIGN_LEFT, 11, C_INK, e[i].name);
    }
}

static rgb joint_color(const scene *sc, int j)
{
    if (j == sc->roles.hips) return C_HIPS;
    if (j == sc->roles.hand[BODY_LEFT]) return C_LEFT;
    if (j == sc->roles.hand[BODY_RIGHT]) return C_RIGHT;
    return C_TARGET;
}

/* ---------------------------------------------------------------- contact sheet */

/* World point to cell pixels: side view (horizontal = side_axis, up = y) or top view (x right, z down). */
typedef struct {
    double cx, cy;   /* pixel of the reference point */
    double ref_h, ref_v; /* world coordinates at the reference point */
    double scale;    /* px per cm */
    int top;         /* top view */
    int haxis;
    double grid;     /* world grid step */
} view;

static void view_map(const view *v, vec3 p, double *x, double *y)
{
    double h = v->top ? p.x : vec3_get(p, v->haxis);
    double vv = v->top ? p.z : p.y;
    *x = v->cx + (h - v->ref_h) * v->scale;
    *y = v->top ? v->cy + (vv - v->ref_v) * v->scale : v->cy - (vv - v->ref_v) * v->scale;
}

static void draw_figure(cairo_t *cr, const scene *sc, int f, const view *v)
{
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_width(cr, 2.2);
    /* far side first so the near side is on top: draw right, then centre, then left */
    static const int order[3] = {BODY_RIGHT, -1, BODY_LEFT};
    for (int pass = 0; pass < 3; pass++)
        for (int j = 0; j < sc->nj; j++) {
            if (sc->side[j] != order[pass]) continue;
            set_rgb(cr, order[pass] == BODY_LEFT ? C_LEFT : order[pass] == BODY_RIGHT ? C_RIGHT : C_CENTER);
            double x0, y0, x1, y1;
            int parent = sc->s->joints[j].parent;
            if (parent >= 0 && !sc->above_hips[parent]) {
                view_map(v, at(sc, f, parent), &x0, &y0);
                view_map(v, at(sc, f, j), &x1, &y1);
                line(cr, x0, y0, x1, y1);
            }
            if (sc->s->joints[j].has_end_site) {
                view_map(v, at(sc, f, j), &x0, &y0);
                view_map(v, sc->end[(size_t)f * sc->nj + j], &x1, &y1);
                line(cr, x0, y0, x1, y1);
            }
        }
    int head = skel_find(sc->s, "Head");
    if (head >= 0) {
        double x, y;
        view_map(v, at(sc, f, head), &x, &y);
        set_rgb(cr, C_CENTER);
        cairo_new_sub_path(cr);
        cairo_arc(cr, x, y, 4, 0, 2 * GEOM_PI);
        cairo_fill(cr);
    }
}

/* World grid lines every v->grid so progress between panels is visible. */
static void draw_cell_grid(cairo_t *cr, const view *v, double x, double y, double w, double h)
{
    set_rgb(cr, C_GRID);
    cairo_set_line_width(cr, 1);
    double half_w = w / 2 / v->scale;
    for (double g = floor((v->ref_h - half_w) / v->grid) * v->grid; g <= v->ref_h + half_w; g += v->grid) {
        double px = v->cx + (g - v->ref_h) * v->scale;
        line(cr, px, y, px, y + h);
    }
    if (v->top) {
        double half_h = h / 2 / v->scale;
        for (double g = floor((v->ref_v - half_h) / v->grid) * v->grid; g <= v->ref_v + half_h; g += v->grid) {
            double py = v->cy + (g - v->ref_v) * v->scale;
            line(cr, x, py, x + w, py);
        }
    } else {
        set_rgb(cr, C_FRAME);
        line(cr, x, v->cy, x + w, v->cy); /* the floor */
    }
}

static const char *hand_short(ir_hand h)
{
    return h == IR_HAND_LEFT ? " L" : h == IR_HAND_RIGHT ? " R" : h == IR_HAND_BOTH ? " both" : "";
}

static void draw_panel(cairo_t *cr, const scene *sc, int f, double x, double y, double scale)
{
    char buf[96];
    snprintf(buf, sizeof buf, "frame %d", f);
    text(cr, x + PANEL_W / 2.0, y + 13, ALIGN_CENTER, 12, C_INK, buf);
    snprintf(buf, sizeof buf, "%.2f s", f / sc->fps);
    text(cr, x + PANEL_W / 2.0, y + 25, ALIGN_CENTER, 10, C_FRAME, buf);
    const sidecar_action *a = sc->sc ? sidecar_action_at(sc->sc, f) : NULL;
    if (a) {
        snprintf(buf, sizeof buf, "#%d %s%s", a->index, ir_action_name(a->kind), hand_short(a->hand));
        text(cr, x + PANEL_W / 2.0, y + 37, ALIGN_CENTER, 11, C_TARGET, buf);
    }
    vec3 hips = at(sc, f, sc->roles.hips);
    double sy = y + PANEL_LABEL_H, ty = sy + SIDE_H;
    view side = {x + PANEL_W / 2.0, sy + SIDE_H - 14, vec3_get(hips, sc->side_axis), 0, scale, 0, sc->side_axis,
                 sc->grid_cm};
    view top = {x + PANEL_W / 2.0, ty + TOP_H / 2.0, hips.x, hips.z, scale, 1, 0, sc->grid_cm};
    for (int k = 0; k < 2; k++) {
        const view *v = k ? &top : &side;
        double cy = k ? ty : sy, ch = k ? TOP_H : SIDE_H;
        cairo_save(cr);
        cairo_rectangle(cr, x + 1, cy + 1, PANEL_W - 2, ch - 2);
        cairo_clip(cr);
        draw_cell_grid(cr, v, x, cy, PANEL_W, ch);
        draw_figure(cr, sc, f, v);
        cairo_restore(cr);
        set_rgb(cr, C_FRAME);
        cairo_set_line_width(cr, 1);
        cairo_rectangle(cr, x + 0.5, cy + 0.5, PANEL_W - 1, ch - 1);
        cairo_stroke(cr);
    }
}

static void draw_sheet(cairo_t *cr, const scene *sc, int every, int npanels, double y0, double scale)
{
    const char *hname = sc->side_axis == 0 ? "x" : "z";
    for (int row = 0; row * PANEL_COLS < npanels; row++) {
        double y = y0 + row * (PANEL_H + PANEL_GAP);
        char buf[64];
        text(cr, MARGIN, y + PANEL_LABEL_H + 20, ALIGN_LEFT, 13, C_INK, "side view");
        snprintf(buf, sizeof buf, "%s \xe2\x86\x92  y \xe2\x86\x91", hname);
        text(cr, MARGIN, y + PANEL_LABEL_H + 36, ALIGN_LEFT, 11, C_FRAME, buf);
        text(cr, MARGIN, y + PANEL_LABEL_H + SIDE_H + 20, ALIGN_LEFT, 13, C_INK, "top view");
        text(cr, MARGIN, y + PANEL_LABEL_H + SIDE_H + 36, ALIGN_LEFT, 11, C_FRAME, "x \xe2\x86\x92  z \xe2\x86\x93");
        for (int c = 0; c < PANEL_COLS && row * PANEL_COLS + c < npanels; c++)
            draw_panel(cr, sc, (row * PANEL_COLS + c) * every, MARGIN + ROW_LABEL_W + c * PANEL_W, y, scale);
    }
}

/* ---------------------------------------------------------------- plots */

typedef struct {
    const char *name;
    int joint; /* -1: the lowest foot point */
    rgb color;
} series;

static int plot_series(const scene *sc, series *out)
{
    int n = 0;
    out[n++] = (series){"hips", sc->roles.hips, C_HIPS};
    if (sc->roles.hand[BODY_LEFT] >= 0) out[n++] = (series){"left hand", sc->roles.hand[BODY_LEFT], C_LEFT};
    if (sc->roles.hand[BODY_RIGHT] >= 0) out[n++] = (series){"right hand", sc->roles.hand[BODY_RIGHT], C_RIGHT};
    return n;
}

/* Expands [lo, hi] so that its span per pixel is `per_px`, centred. */
static void widen(double *lo, double *hi, double per_px, double px)
{
    double mid = (*lo + *hi) / 2, half = per_px * px / 2;
    *lo = mid - half, *hi = mid + half;
}

static void draw_path_plot(cairo_t *cr, const scene *sc, double x, double y, double w, double h)
{
    series ser[3];
    int ns = plot_series(sc, ser);
    double lo_x = INFINITY, hi_x = -INFINITY, lo_z = INFINITY, hi_z = -INFINITY;
    for (int i = 0; i < ns; i++)
        for (int f = 0; f < sc->nframes; f++) {
            vec3 p = at(sc, f, ser[i].joint);
            lo_x = fmin(lo_x, p.x), hi_x = fmax(hi_x, p.x), lo_z = fmin(lo_z, p.z), hi_z = fmax(hi_z, p.z);
        }
    for (size_t i = 0; sc->sc && i < sc->sc->nactions; i++)
        for (size_t k = 0; k < sc->sc->actions[i].nconstraints; k++) {
            const sidecar_constraint *c = &sc->sc->actions[i].constraints[k];
            if ((c->mask & (IR_AXIS_X | IR_AXIS_Z)) != (IR_AXIS_X | IR_AXIS_Z)) continue;
            lo_x = fmin(lo_x, c->target.x), hi_x = fmax(hi_x, c->target.x);
            lo_z = fmin(lo_z, c->target.z), hi_z = fmax(hi_z, c->target.z);
        }
    /* equal aspect: 1 cm is as long in x as in z, with a margin */
    double per_px = fmax((hi_x - lo_x + 40) / w, (hi_z - lo_z + 40) / h);
    axes a = {x, y, w, h, lo_x, hi_x, lo_z, hi_z, 1};
    widen(&a.x0, &a.x1, per_px, w);
    widen(&a.y0, &a.y1, per_px, h);
    draw_axes(cr, &a, "Top view paths (seen from above)", "x (cm)", "z (cm)");
    cairo_save(cr);
    cairo_rectangle(cr, a.x, a.y, a.w, a.h);
    cairo_clip(cr);
    cairo_set_line_width(cr, 1.6);
    for (int i = 0; i < ns; i++) {
        set_rgb(cr, ser[i].color);
        for (int f = 0; f < sc->nframes; f++) {
            vec3 p = at(sc, f, ser[i].joint);
            if (f == 0) cairo_move_to(cr, ax_px(&a, p.x), ax_py(&a, p.z));
            else cairo_line_to(cr, ax_px(&a, p.x), ax_py(&a, p.z));
        }
        cairo_stroke(cr);
        vec3 p0 = at(sc, 0, ser[i].joint);
        cairo_rectangle(cr, ax_px(&a, p0.x) - 3, ax_py(&a, p0.z) - 3, 6, 6); /* start */
        cairo_fill(cr);
    }
    for (size_t i = 0; sc->sc && i < sc->sc->nactions; i++)
        for (size_t k = 0; k < sc->sc->actions[i].nconstraints; k++) {
            const sidecar_constraint *c = &sc->sc->actions[i].constraints[k];
            int j = skel_find(sc->s, c->joint);
            if ((c->mask & (IR_AXIS_X | IR_AXIS_Z)) != (IR_AXIS_X | IR_AXIS_Z) || j < 0) continue;
            vec3 p = at(sc, c->frame, j);
            set_rgb(cr, C_TARGET);
            cairo_set_line_width(cr, 2);
            cairo_new_sub_path(cr);
            cairo_arc(cr, ax_px(&a, c->target.x), ax_py(&a, c->target.z), 5, 0, 2 * GEOM_PI);
            cairo_stroke(cr);
            set_rgb(cr, joint_color(sc, j));
            cairo_set_line_width(cr, 1);
            line(cr, ax_px(&a, c->target.x), ax_py(&a, c->target.z), ax_px(&a, p.x), ax_py(&a, p.z));
        }
    cairo_restore(cr);
    legend_entry e[5];
    int ne = 0;
    for (int i = 0; i < ns; i++) e[ne++] = (legend_entry){ser[i].name, ser[i].color, 0};
    if (sc->sc) e[ne++] = (legend_entry){"target (sidecar)", C_TARGET, 1};
    draw_legend(cr, a.x + 10, a.y + 18, e, ne);
    text(cr, a.x + a.w - 8, a.y + a.h - 8, ALIGN_RIGHT, 10, C_FRAME, "squares: start");
}

static void draw_height_plot(cairo_t *cr, const scene *sc, double x, double y, double w, double h)
{
    series ser[4];
    int ns = plot_series(sc, ser);
    int has_feet = !isnan(sc->lowest[0]);
    if (has_feet) ser[ns++] = (series){"lowest foot point", -1, C_FOOT};
    double duration = (sc->nframes - 1) / sc->fps;
    axes a = {x, y, w, h, 0, duration > 0 ? duration : 1 / sc->fps, fmin(0, -5), fmax(sc->top_cm + 10, 50), 0};
    for (int f = 0; f < sc->nframes && has_feet; f++) a.y0 = fmin(a.y0, sc->lowest[f] - 5);
    /* action spans behind everything */
    for (size_t i = 0; sc->sc && i < sc->sc->nactions; i++) {
        const sidecar_action *act = &sc->sc->actions[i];
        double x0 = ax_px(&a, act->first / sc->fps), x1 = ax_px(&a, (act->last + 1) / sc->fps);
        cairo_set_source_rgb(cr, i % 2 ? 0.93 : 0.97, i % 2 ? 0.95 : 0.97, i % 2 ? 1.0 : 0.93);
        cairo_rectangle(cr, x0, a.y, fmin(x1, a.x + a.w) - x0, a.h);
        cairo_fill(cr);
    }
    draw_axes(cr, &a, "Heights over time", "time (s)", "height y (cm)");
    cairo_save(cr);
    cairo_rectangle(cr, a.x, a.y, a.w, a.h);
    cairo_clip(cr);
    set_rgb(cr, C_FRAME);
    cairo_set_line_width(cr, 1.2);
    line(cr, a.x, ax_py(&a, 0), a.x + a.w, ax_py(&a, 0)); /* floor */
    /* keyframe labels go on the lowest text row where they do not overlap the previous one */
    enum { LABEL_ROWS = 4 };
    double row_end[LABEL_ROWS];
    for (int k = 0; k < LABEL_ROWS; k++) row_end[k] = -INFINITY;
    for (size_t i = 0; sc->sc && i < sc->sc->nactions; i++) {
        const sidecar_action *act = &sc->sc->actions[i];
        char buf[96];
        snprintf(buf, sizeof buf, "#%d %s%s", act->index, ir_action_name(act->kind), hand_short(act->hand));
        text(cr, ax_px(&a, act->first / sc->fps) + 4, a.y + 14, ALIGN_LEFT, 11, C_INK, buf);
        for (size_t k = 0; k < act->nlabels; k++) {
            double lx = ax_px(&a, act->labels[k].frame / sc->fps);
            set_rgb(cr, C_FRAME);
            cairo_set_line_width(cr, 1);
            double dash = 4;
            cairo_set_dash(cr, &dash, 1, 0);
            line(cr, lx, a.y + 20, lx, a.y + a.h);
            cairo_set_dash(cr, NULL, 0, 0);
            cairo_set_font_size(cr, 10);
            cairo_text_extents_t ext;
            cairo_text_extents(cr, act->labels[k].label, &ext);
            int row = 0;
            while (row < LABEL_ROWS - 1 && row_end[row] > lx) row++;
            row_end[row] = lx + ext.x_advance + 6;
            text(cr, lx + 3, a.y + a.h - 6 - 12 * row, ALIGN_LEFT, 10, C_FRAME, act->labels[k].label);
        }
    }
    cairo_set_line_width(cr, 1.6);
    for (int i = 0; i < ns; i++) {
        set_rgb(cr, ser[i].color);
        for (int f = 0; f < sc->nframes; f++) {
            double v = ser[i].joint >= 0 ? at(sc, f, ser[i].joint).y : sc->lowest[f];
            if (f == 0) cairo_move_to(cr, ax_px(&a, f / sc->fps), ax_py(&a, v));
            else cairo_line_to(cr, ax_px(&a, f / sc->fps), ax_py(&a, v));
        }
        cairo_stroke(cr);
    }
    for (size_t i = 0; sc->sc && i < sc->sc->nactions; i++)
        for (size_t k = 0; k < sc->sc->actions[i].nconstraints; k++) {
            const sidecar_constraint *c = &sc->sc->actions[i].constraints[k];
            if (!(c->mask & IR_AXIS_Y)) continue;
            set_rgb(cr, C_TARGET);
            cairo_set_line_width(cr, 2);
            cairo_new_sub_path(cr);
            cairo_arc(cr, ax_px(&a, c->frame / sc->fps), ax_py(&a, c->target.y), 5, 0, 2 * GEOM_PI);
            cairo_stroke(cr);
        }
    cairo_restore(cr);
    legend_entry e[5];
    int ne = 0;
    for (int i = 0; i < ns; i++) e[ne++] = (legend_entry){ser[i].name, ser[i].color, 0};
    if (sc->sc) e[ne++] = (legend_entry){"target (sidecar)", C_TARGET, 1};
    draw_legend(cr, a.x + a.w - 150, a.y + 34, e, ne);
}

/* ---------------------------------------------------------------- page */

static cairo_status_t write_png_chunk(void *closure, const unsigned char *data, unsigned int len)
{
    return fwrite(data, 1, len, (FILE *)closure) == len ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

static void draw_page(cairo_t *cr, const scene *sc, const render_options *opt, int every, int npanels,
                      double sheet_h)
{
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_font_options_t *fo = cairo_font_options_create();
    cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
    cairo_font_options_set_hint_style(fo, CAIRO_HINT_STYLE_NONE);
    cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_OFF);
    cairo_set_font_options(cr, fo);
    cairo_font_options_destroy(fo);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

    char buf[512];
    snprintf(buf, sizeof buf, "%s", opt->title ? opt->title : "motion");
    text(cr, MARGIN, MARGIN + 14, ALIGN_LEFT, 18, C_INK, buf);
    snprintf(buf, sizeof buf,
             "%d frames at %g fps (%.2f s), %d joints; a panel every %d frames; grid %g cm; "
             "blue = left, red = right%s",
             sc->nframes, sc->fps, sc->nframes / sc->fps, sc->nj, every, sc->grid_cm,
             sc->sc ? "; actions from the sidecar" : "");
    text(cr, MARGIN, MARGIN + 34, ALIGN_LEFT, 12, C_FRAME, buf);

    /* one scale for every panel: the tallest pose fills the side view */
    double scale = (SIDE_H - 24) / (sc->top_cm > 1 ? sc->top_cm * 1.08 : 200);
    draw_sheet(cr, sc, every, npanels, HEADER_H + MARGIN, scale);
    double py = HEADER_H + MARGIN + sheet_h + 40;
    double pw = (IMAGE_W - 2 * MARGIN - 2 * 60 - PLOT_GAP) / 2.0;
    draw_path_plot(cr, sc, MARGIN + 60, py, pw, PLOT_H);
    draw_height_plot(cr, sc, MARGIN + 60 + pw + PLOT_GAP + 60, py, pw, PLOT_H);
}

int render_png(const char *path, const skeleton *s, const motion *m, const render_options *opt, diag_sink *d)
{
    if (m->nframes <= 0) return diag_error(d, opt->title, 0, 0, "motion has no frames");
    if (opt->sc && opt->sc->nframes != m->nframes)
        return diag_error(d, opt->title, 0, 0, "sidecar is for %d frames, the motion has %d", opt->sc->nframes,
                          m->nframes);
    int every = opt->every;
    if (every <= 0) {
        every = (int)lround(m->fps / 2);
        if (every < 1) every = 1;
        int need = (m->nframes + RENDER_MAX_PANELS - 1) / RENDER_MAX_PANELS;
        if (every < need) every = need;
    }
    int npanels = (m->nframes + every - 1) / every;
    if (npanels > RENDER_MAX_PANELS)
        return diag_error(d, opt->title, 0, 0, "a panel every %d frames gives %d panels, at most %d fit", every, npanels,
                          RENDER_MAX_PANELS);
    scene sc;
    if (scene_init(&sc, s, m, opt->sc)) {
        scene_free(&sc);
        return diag_error(d, opt->title, 0, 0, "out of memory");
    }
    int rows = (npanels + PANEL_COLS - 1) / PANEL_COLS;
    double sheet_h = rows * (PANEL_H + PANEL_GAP);
    int height = (int)(HEADER_H + MARGIN + sheet_h + 40 + PLOT_H + 60 + MARGIN);
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, IMAGE_W, height);
    cairo_t *cr = cairo_create(surf);
    draw_page(cr, &sc, opt, every, npanels, sheet_h);
    cairo_status_t st = cairo_status(cr);
    cairo_destroy(cr);
    scene_free(&sc);
    int rc = 0;
    if (st != CAIRO_STATUS_SUCCESS) rc = diag_error(d, path, 0, 0, "drawing failed: %s", cairo_status_to_string(st));
    atomic_file af;
    if (rc == 0 && atomic_open(&af, path, d) == 0) {
        st = cairo_surface_write_to_png_stream(surf, write_png_chunk, af.fp);
        if (st != CAIRO_STATUS_SUCCESS) {
            atomic_abort(&af);
            rc = diag_error(d, path, 0, 0, "cannot write PNG: %s", cairo_status_to_string(st));
        } else rc = atomic_commit(&af, d);
    } else rc = -1;
    cairo_surface_destroy(surf);
    cairo_debug_reset_static_data(); /* font caches: leak checkers would report them */
    return rc;
}
