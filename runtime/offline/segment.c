#include "runtime/offline/segment.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ roles */

const seg_role_names seg_roles_bandai = {{
    [SEG_ROLE_HIPS] = "Hips",
    [SEG_ROLE_HEAD] = "Head",
    [SEG_ROLE_LEFT_HIP] = "UpperLeg_L",
    [SEG_ROLE_RIGHT_HIP] = "UpperLeg_R",
    [SEG_ROLE_LEFT_FOOT] = "Foot_L",
    [SEG_ROLE_RIGHT_FOOT] = "Foot_R",
    [SEG_ROLE_LEFT_TOE] = "Toes_L",
    [SEG_ROLE_RIGHT_TOE] = "Toes_R",
    [SEG_ROLE_LEFT_SHOULDER] = "UpperArm_L",
    [SEG_ROLE_RIGHT_SHOULDER] = "UpperArm_R",
    [SEG_ROLE_LEFT_HAND] = "Hand_L",
    [SEG_ROLE_RIGHT_HAND] = "Hand_R",
}};

const seg_role_names seg_roles_acclaim = {{
    [SEG_ROLE_HIPS] = "root",
    [SEG_ROLE_HEAD] = "head",
    [SEG_ROLE_LEFT_HIP] = "lfemur",
    [SEG_ROLE_RIGHT_HIP] = "rfemur",
    [SEG_ROLE_LEFT_FOOT] = "lfoot",
    [SEG_ROLE_RIGHT_FOOT] = "rfoot",
    [SEG_ROLE_LEFT_TOE] = "ltoes",
    [SEG_ROLE_RIGHT_TOE] = "rtoes",
    [SEG_ROLE_LEFT_SHOULDER] = "lhumerus",
    [SEG_ROLE_RIGHT_SHOULDER] = "rhumerus",
    [SEG_ROLE_LEFT_HAND] = "lhand",
    [SEG_ROLE_RIGHT_HAND] = "rhand",
}};

const seg_role_names seg_roles_cmu_bvh = {{
    [SEG_ROLE_HIPS] = "Hips",
    [SEG_ROLE_HEAD] = "Head",
    [SEG_ROLE_LEFT_HIP] = "LeftUpLeg",
    [SEG_ROLE_RIGHT_HIP] = "RightUpLeg",
    [SEG_ROLE_LEFT_FOOT] = "LeftFoot",
    [SEG_ROLE_RIGHT_FOOT] = "RightFoot",
    [SEG_ROLE_LEFT_TOE] = "LeftToeBase",
    [SEG_ROLE_RIGHT_TOE] = "RightToeBase",
    [SEG_ROLE_LEFT_SHOULDER] = "LeftArm",
    [SEG_ROLE_RIGHT_SHOULDER] = "RightArm",
    [SEG_ROLE_LEFT_HAND] = "LeftHand",
    [SEG_ROLE_RIGHT_HAND] = "RightHand",
}};

static const char *const role_names[SEG_ROLE_COUNT] = {
    "hips", "head", "left_hip", "right_hip", "left_foot", "right_foot", "left_toe", "right_toe",
    "left_shoulder", "right_shoulder", "left_hand", "right_hand",
};

const char *seg_role_name(seg_role r) { return (unsigned)r < SEG_ROLE_COUNT ? role_names[r] : "?"; }

int seg_role_from_name(const char *name)
{
    for (int r = 0; r < SEG_ROLE_COUNT; r++)
        if (strcmp(role_names[r], name) == 0) return r;
    return -1;
}

int seg_body_resolve(seg_body *b, const skeleton *s, const seg_role_names *names, const char *file,
                     diag_sink *d)
{
    for (int r = 0; r < SEG_ROLE_COUNT; r++) {
        const char *joint = names->joint[r];
        b->joint[r] = joint ? skel_find(s, joint) : -1;
        if (b->joint[r] < 0)
            return diag_error(d, file, 0, 0, "body role %s: no joint named '%s' in the skeleton",
                              role_names[r], joint ? joint : "(none)");
    }
    return 0;
}

static int names_fit(const skeleton *s, const seg_role_names *names)
{
    for (int r = 0; r < SEG_ROLE_COUNT; r++)
        if (!names->joint[r] || skel_find(s, names->joint[r]) < 0) return 0;
    return 1;
}

int seg_body_guess(seg_body *b, const skeleton *s, const char *file, diag_sink *d)
{
    const seg_role_names *presets[] = {&seg_roles_bandai, &seg_roles_acclaim, &seg_roles_cmu_bvh};
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++)
        if (names_fit(s, presets[i])) return seg_body_resolve(b, s, presets[i], file, d);
    return diag_error(d, file, 0, 0,
                      "no body-role preset (Bandai-Namco, Acclaim ASF, CMU BVH) matches the skeleton's "
                      "joint names; name the roles explicitly");
}

/* ------------------------------------------------------------- vocabulary */

static const char *const primitive_names[SEG_PRIMITIVE_COUNT] = {
    "beginLeftStance",     "beginRightStance",    "leftStance",     "rightStance",   "endLeftStance",
    "endRightStance",      "turnLeftRightStance", "turnRightLeftStance", "sidestepLeft", "sidestepRight",
    "backLeftStance",      "backRightStance",     "reach",          "retrieve",
};

const char *seg_primitive_name(seg_primitive p)
{
    return (unsigned)p < SEG_PRIMITIVE_COUNT ? primitive_names[p] : "?";
}

int seg_primitive_is_walk(seg_primitive p) { return p < SEG_REACH; }

const char *seg_hand_name(seg_hand h)
{
    static const char *const names[SEG_HAND_COUNT] = {"", "left", "right", "both"};
    return (unsigned)h < SEG_HAND_COUNT ? names[h] : "?";
}

const char *seg_label_name(seg_label_kind k)
{
    static const char *const names[SEG_LABEL_KIND_COUNT] = {
        "contact", "start_contact", "end_contact", "left_contact", "right_contact", "left_liftoff", "right_liftoff",
    };
    return (unsigned)k < SEG_LABEL_KIND_COUNT ? names[k] : "?";
}

/* ------------------------------------------------------------- parameters */

void seg_params_default(seg_params *p)
{
    p->velocity_window_s = 1.0 / 30.0;
    p->floor_percentile = 0.05;
    p->contact_height_on_cm = 5.0;
    p->contact_height_off_cm = 8.0;
    p->contact_speed_on_cms = 30.0;
    p->contact_speed_off_cms = 60.0;
    p->contact_min_s = 0.1;
    p->swing_min_s = 0.1;
    p->step_min_cm = 10.0;
    p->rest_speed_cms = 15.0;
    p->double_support_max_s = 0.6;
    p->flight_max_s = 0.1;
    p->turn_deg = 25.0;
    p->lateral_min_deg = 60.0;
    p->hand_rest_percentile = 0.1;
    p->reach_enter_cm = 25.0;
    p->reach_leave_cm = 15.0;
    p->reach_min_s = 0.2;
    p->reach_contact_speed_cms = 50.0;
    p->hold_speed_cms = 15.0;
    p->hold_min_s = 0.1;
    p->hand_rest_speed_cms = 10.0;
    p->rest_band_cm = 2.0;
    p->both_hands_s = 0.3;
    p->both_hands_ratio = 0.8;
    p->both_hands_height_cm = 25.0;
}

static int check_params(const seg_params *p, const char *file, diag_sink *d)
{
    const double positive[] = {p->velocity_window_s,  p->contact_speed_on_cms,    p->contact_height_on_cm,
                               p->rest_speed_cms,     p->turn_deg,                p->reach_leave_cm,
                               p->hand_rest_speed_cms, p->reach_contact_speed_cms, p->hold_speed_cms};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++)
        if (!(positive[i] > 0)) return diag_error(d, file, 0, 0, "segmentation parameters: thresholds must be > 0");
    if (!(p->floor_percentile >= 0 && p->floor_percentile <= 1) ||
        !(p->hand_rest_percentile >= 0 && p->hand_rest_percentile <= 1) ||
        !(p->both_hands_ratio >= 0 && p->both_hands_ratio <= 1))
        return diag_error(d, file, 0, 0, "segmentation parameters: percentiles and ratios must lie in [0, 1]");
    if (p->contact_height_off_cm < p->contact_height_on_cm || p->contact_speed_off_cms < p->contact_speed_on_cms ||
        p->reach_enter_cm < p->reach_leave_cm)
        return diag_error(d, file, 0, 0, "segmentation parameters: hysteresis needs enter/leave thresholds in order");
    if (!(p->lateral_min_deg > 0 && p->lateral_min_deg < 90))
        return diag_error(d, file, 0, 0, "segmentation parameters: lateral_min_deg must lie in (0, 90)");
    return 0;
}

/* ----------------------------------------------------------------- tracks */

/* Positions of the role joints in cm, per frame, and what is derived from them. */
typedef struct {
    int n;
    double fps;
    int half;        /* central-difference half span in frames */
    vec3 *pos;       /* [n * SEG_ROLE_COUNT] */
    vec3 *toe_tip;   /* [n * 2] End Site of the toe joints (the joint itself without one) */
    double *heading; /* [n] radians, unwrapped; + = counter-clockwise seen from +Y */
} tracks;

static vec3 at(const tracks *t, int f, int role) { return t->pos[(size_t)f * SEG_ROLE_COUNT + role]; }

static void tracks_free(tracks *t)
{
    free(t->pos);
    free(t->toe_tip);
    free(t->heading);
    memset(t, 0, sizeof *t);
}

/* Facing from the hip-to-hip and shoulder-to-shoulder directions on the floor. */
static double facing(const tracks *t, int f)
{
    vec3 hips = vec3_sub(at(t, f, SEG_ROLE_LEFT_HIP), at(t, f, SEG_ROLE_RIGHT_HIP));
    vec3 shoulders = vec3_sub(at(t, f, SEG_ROLE_LEFT_SHOULDER), at(t, f, SEG_ROLE_RIGHT_SHOULDER));
    hips.y = shoulders.y = 0;
    vec3 left = vec3_add(vec3_norm(hips), vec3_norm(shoulders));
    /* forward = left x up; heading = atan2(forward.x, forward.z) */
    return atan2(-left.z, left.x);
}

static int tracks_build(tracks *t, const skeleton *s, const motion *m, const seg_body *b, const seg_params *p,
                        const char *file, diag_sink *d)
{
    memset(t, 0, sizeof *t);
    int n = m->nframes;
    vec3 *gpos = malloc((size_t)s->njoints * sizeof *gpos);
    quat *grot = malloc((size_t)s->njoints * sizeof *grot);
    t->pos = malloc((size_t)n * SEG_ROLE_COUNT * sizeof *t->pos);
    t->toe_tip = malloc((size_t)n * 2 * sizeof *t->toe_tip);
    t->heading = malloc((size_t)n * sizeof *t->heading);
    if (!gpos || !grot || !t->pos || !t->toe_tip || !t->heading) {
        free(gpos);
        free(grot);
        tracks_free(t);
        return diag_error(d, file, 0, 0, "out of memory segmenting %d frames", n);
    }
    t->n = n;
    t->fps = m->fps;
    t->half = (int)lround(p->velocity_window_s * m->fps);
    if (t->half < 1) t->half = 1;
    const int toes[2] = {SEG_ROLE_LEFT_TOE, SEG_ROLE_RIGHT_TOE};
    for (int f = 0; f < n; f++) {
        fk_frame(s, m, f, gpos, grot);
        for (int r = 0; r < SEG_ROLE_COUNT; r++) {
            vec3 v = vec3_scale(gpos[b->joint[r]], s->unit_cm);
            if (!vec3_isfinite(v)) {
                free(gpos);
                free(grot);
                tracks_free(t);
                return diag_error(d, file, 0, 0, "frame %d: joint '%s' has a non-finite position", f,
                                  s->joints[b->joint[r]].name);
            }
            t->pos[(size_t)f * SEG_ROLE_COUNT + r] = v;
        }
        for (int k = 0; k < 2; k++)
            t->toe_tip[(size_t)f * 2 + k] = vec3_scale(fk_end_site(s, b->joint[toes[k]], gpos, grot), s->unit_cm);
    }
    free(gpos);
    free(grot);
    double prev_raw = 0;
    for (int f = 0; f < n; f++) { /* unwrapped: turns beyond 180 degrees add up */
        double raw = facing(t, f);
        t->heading[f] = f ? t->heading[f - 1] + remainder(raw - prev_raw, 2 * GEOM_PI) : raw;
        prev_raw = raw;
    }
    return 0;
}

/* Central-difference window of frame f, clamped to the clip. */
static void window(const tracks *t, int f, int *a, int *b)
{
    *a = f - t->half < 0 ? 0 : f - t->half;
    *b = f + t->half > t->n - 1 ? t->n - 1 : f + t->half;
}

static double speed_of(const tracks *t, vec3 pa, vec3 pb, int a, int b, int horizontal)
{
    vec3 dv = vec3_sub(pb, pa);
    if (horizontal) dv.y = 0;
    return b > a ? vec3_len(dv) * t->fps / (b - a) : 0;
}

static double role_speed(const tracks *t, int f, int role, int horizontal)
{
    int a, b;
    window(t, f, &a, &b);
    return speed_of(t, at(t, a, role), at(t, b, role), a, b, horizontal);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The q-quantile of v[0..n) (sorted in place), by linear interpolation. */
static double quantile(double *v, int n, double q)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    double pos = q * (n - 1);
    int i = (int)floor(pos);
    if (i >= n - 1) return v[n - 1];
    return v[i] + (pos - i) * (v[i + 1] - v[i]);
}

/* ---------------------------------------------------------- foot contacts */

static const int foot_roles[2][2] = {{SEG_ROLE_LEFT_FOOT, SEG_ROLE_LEFT_TOE}, {SEG_ROLE_RIGHT_FOOT, SEG_ROLE_RIGHT_TOE}};

/* Closes interior gaps shorter than min_gap, then drops runs shorter than min_run. */
static void clean_runs(unsigned char *c, int n, int min_gap, int min_run)
{
    for (int f = 0; f < n;) {
        if (c[f]) {
            f++;
            continue;
        }
        int e = f;
        while (e < n && !c[e]) e++;
        if (f > 0 && e < n && e - f < min_gap) memset(c + f, 1, (size_t)(e - f));
        f = e;
    }
    for (int f = 0; f < n;) {
        if (!c[f]) {
            f++;
            continue;
        }
        int e = f;
        while (e < n && c[e]) e++;
        if (e - f < min_run) memset(c + f, 0, (size_t)(e - f));
        f = e;
    }
}

/* Floor level per contact joint kind (0 ankle, 1 ball) and the floor height. */
static int floor_levels(const tracks *t, const seg_params *p, double level[2], double *floor_cm)
{
    double *v = malloc((size_t)t->n * 2 * sizeof *v);
    if (!v) return -1;
    for (int kind = 0; kind < 2; kind++) {
        for (int f = 0; f < t->n; f++)
            for (int foot = 0; foot < 2; foot++) v[2 * f + foot] = at(t, f, foot_roles[foot][kind]).y;
        level[kind] = quantile(v, 2 * t->n, p->floor_percentile);
    }
    for (int f = 0; f < t->n; f++)
        for (int foot = 0; foot < 2; foot++) {
            double y = fmin(at(t, f, foot_roles[foot][0]).y, at(t, f, foot_roles[foot][1]).y);
            v[2 * f + foot] = fmin(y, t->toe_tip[(size_t)f * 2 + foot].y);
        }
    *floor_cm = quantile(v, 2 * t->n, p->floor_percentile);
    free(v);
    return 0;
}

static void detect_contacts(const tracks *t, const seg_params *p, const double level[2], int foot, unsigned char *out)
{
    memset(out, 0, (size_t)t->n);
    for (int kind = 0; kind < 2; kind++) {
        int role = foot_roles[foot][kind], planted = 0;
        for (int f = 0; f < t->n; f++) {
            double h = at(t, f, role).y - level[kind], v = role_speed(t, f, role, 1);
            if (planted)
                planted = h <= p->contact_height_off_cm && v <= p->contact_speed_off_cms;
            else
                planted = h < p->contact_height_on_cm && v < p->contact_speed_on_cms;
            out[f] |= (unsigned char)planted;
        }
    }
    clean_runs(out, t->n, (int)lround(p->swing_min_s * t->fps), (int)lround(p->contact_min_s * t->fps));
}

/* ------------------------------------------------------------------ steps */

typedef struct {
    int foot;      /* 0 left, 1 right */
    int liftoff;   /* first frame off the ground; -1 when the clip starts mid-swing */
    int touchdown; /* first frame back on it; -1 when the clip ends mid-swing */
} swing;

static int cmp_swing(const void *a, const void *b)
{
    const swing *x = a, *y = b;
    if (x->liftoff != y->liftoff) return x->liftoff < y->liftoff ? -1 : 1;
    return x->foot - y->foot;
}

/* Swings of both feet, by liftoff: gaps in a foot's contact over which its
 * ankle travels at least step_min_cm or, for gaps cut by the clip ends, in
 * which the ankle moves (faster than contact_speed_off_cms) in two frames. */
static int find_swings(const tracks *t, const seg_params *p, unsigned char *const contact[2], swing **out, int *count)
{
    int cap = 16, n = 0;
    swing *list = malloc((size_t)cap * sizeof *list);
    if (!list) return -1;
    for (int foot = 0; foot < 2; foot++) {
        const unsigned char *c = contact[foot];
        for (int f = 0; f < t->n;) {
            if (c[f]) {
                f++;
                continue;
            }
            int e = f;
            while (e < t->n && !c[e]) e++;
            int a = f > 0 ? f - 1 : 0, b = e < t->n ? e : t->n - 1;
            vec3 travel = vec3_sub(at(t, b, foot_roles[foot][0]), at(t, a, foot_roles[foot][0]));
            travel.y = 0;
            int moving = 0;
            for (int g = f; g < e; g++) moving += role_speed(t, g, foot_roles[foot][0], 1) > p->contact_speed_off_cms;
            int partial = f == 0 || e == t->n;
            if (partial ? moving >= 2 : vec3_len(travel) >= p->step_min_cm) {
                if (n == cap) {
                    swing *grown = realloc(list, (size_t)cap * 2 * sizeof *list);
                    if (!grown) {
                        free(list);
                        return -1;
                    }
                    list = grown;
                    cap *= 2;
                }
                list[n++] = (swing){foot, f > 0 ? f : -1, e < t->n ? e : -1};
            }
            f = e;
        }
    }
    qsort(list, (size_t)n, sizeof *list, cmp_swing);
    *out = list;
    *count = n;
    return 0;
}

/* A growable segment list. */
typedef struct {
    seg_segment *items;
    int count, cap;
} seg_list;

static seg_segment *seg_push(seg_list *l)
{
    if (l->count == l->cap) {
        int cap = l->cap ? l->cap * 2 : 16;
        seg_segment *grown = realloc(l->items, (size_t)cap * sizeof *grown);
        if (!grown) return NULL;
        l->items = grown;
        l->cap = cap;
    }
    seg_segment *s = &l->items[l->count++];
    memset(s, 0, sizeof *s);
    return s;
}

static void add_label(seg_segment *s, seg_label_kind kind, int frame)
{
    if (s->nlabels < SEG_MAX_LABELS && frame >= s->first && frame <= s->last)
        s->labels[s->nlabels++] = (seg_label){kind, frame};
}

static void measure(const tracks *t, seg_segment *s)
{
    vec3 d = vec3_sub(at(t, s->last, SEG_ROLE_HIPS), at(t, s->first, SEG_ROLE_HIPS));
    d.y = 0;
    s->step_length_cm = vec3_len(d);
    s->heading_change_deg = (t->heading[s->last] - t->heading[s->first]) / GEOM_DEG;
}

/* Foot events inside a step segment, in time order. */
static void label_feet(seg_segment *s, const swing *sw, int nsw)
{
    for (int i = 0; i < nsw; i++) {
        if (sw[i].liftoff >= 0)
            add_label(s, sw[i].foot ? SEG_LABEL_RIGHT_LIFTOFF : SEG_LABEL_LEFT_LIFTOFF, sw[i].liftoff);
        if (sw[i].touchdown >= 0)
            add_label(s, sw[i].foot ? SEG_LABEL_RIGHT_CONTACT : SEG_LABEL_LEFT_CONTACT, sw[i].touchdown);
    }
    for (int i = 1; i < s->nlabels; i++) /* insertion sort by frame: few labels */
        for (int j = i; j > 0 && s->labels[j].frame < s->labels[j - 1].frame; j--) {
            seg_label tmp = s->labels[j];
            s->labels[j] = s->labels[j - 1];
            s->labels[j - 1] = tmp;
        }
}

typedef enum { TRAVEL_FORWARD, TRAVEL_LEFT, TRAVEL_RIGHT, TRAVEL_BACK } travel_dir;

/* Direction of the hips' travel over [a, b] relative to the mean facing. */
static travel_dir travel(const tracks *t, const seg_params *p, int a, int b)
{
    vec3 d = vec3_sub(at(t, b, SEG_ROLE_HIPS), at(t, a, SEG_ROLE_HIPS));
    if (hypot(d.x, d.z) < p->step_min_cm) return TRAVEL_FORWARD; /* stepping in place */
    double face = 0.5 * (t->heading[a] + t->heading[b]);
    double angle = remainder(atan2(d.x, d.z) - face, 2 * GEOM_PI) / GEOM_DEG; /* + = to the left */
    if (fabs(angle) < p->lateral_min_deg) return TRAVEL_FORWARD;
    if (fabs(angle) > 180 - p->lateral_min_deg) return TRAVEL_BACK;
    return angle > 0 ? TRAVEL_LEFT : TRAVEL_RIGHT;
}

static int any_standing(const unsigned char *standing, int a, int b)
{
    for (int f = a; f <= b; f++)
        if (standing[f]) return 1;
    return 0;
}

/* A chained step before turn and side-step classification. */
typedef struct {
    int first, last, foot;
    travel_dir dir;
    double heading_change; /* degrees */
    int turn;
} step_candidate;

/* Marks turn steps: in each run of consecutive forward steps turning the same
 * way by at least turn_deg, the two that turn most (one turn takes about a
 * step of each foot; the rest of a long turn stays left/rightStance). */
static void mark_turns(step_candidate *c, int n, const seg_params *p)
{
    for (int i = 0; i < n;) {
        if (c[i].dir != TRAVEL_FORWARD || fabs(c[i].heading_change) < p->turn_deg) {
            i++;
            continue;
        }
        int e = i + 1;
        while (e < n && c[e].dir == TRAVEL_FORWARD && c[e].first == c[e - 1].last &&
               fabs(c[e].heading_change) >= p->turn_deg && c[e].heading_change * c[i].heading_change > 0)
            e++;
        for (int pick = 0; pick < 2 && pick < e - i; pick++) {
            int best = -1;
            for (int k = i; k < e; k++)
                if (!c[k].turn && (best < 0 || fabs(c[k].heading_change) > fabs(c[best].heading_change))) best = k;
            c[best].turn = 1;
        }
        i = e;
    }
}

static int walk_segments(const tracks *t, const seg_params *p, unsigned char *const contact[2], seg_list *out,
                         int *nswings)
{
    swing *sw;
    int nsw;
    if (find_swings(t, p, contact, &sw, &nsw)) return -1;
    *nswings = nsw;
    unsigned char *standing = malloc((size_t)t->n);
    step_candidate *cand = malloc((size_t)(nsw ? nsw : 1) * sizeof *cand);
    if (!standing || !cand) {
        free(sw);
        free(standing);
        free(cand);
        return -1;
    }
    for (int f = 0; f < t->n; f++)
        standing[f] = contact[0][f] && contact[1][f] && role_speed(t, f, SEG_ROLE_HIPS, 1) < p->rest_speed_cms;
    int max_ds = (int)lround(p->double_support_max_s * t->fps), max_flight = (int)lround(p->flight_max_s * t->fps);
    int ncand = 0, failed = 0;
    for (int k = 0; k < nsw && !failed; k++) {
        const swing *s = &sw[k];
        if (s->liftoff < 0 || s->touchdown < 0) continue;
        const swing *prev = k > 0 ? &sw[k - 1] : NULL, *next = k + 1 < nsw ? &sw[k + 1] : NULL;
        int chained = prev && prev->foot != s->foot && prev->touchdown >= 0 &&
                      prev->touchdown - s->liftoff <= max_flight && s->liftoff - prev->touchdown <= max_ds &&
                      prev->touchdown < s->touchdown &&
                      !any_standing(standing, prev->touchdown, s->liftoff);
        int first = -1, last = -1;
        int lo = prev ? prev->touchdown : 0;
        if (chained)
            first = prev->touchdown;
        else if (lo >= 0)
            for (int f = s->liftoff - 1; f >= lo; f--)
                if (standing[f]) {
                    first = f;
                    break;
                }
        if (first < 0) continue; /* neither chained nor from standing */
        int hi = next ? (next->liftoff >= 0 ? next->liftoff : s->touchdown) : t->n - 1;
        for (int f = s->touchdown; f <= hi; f++)
            if (standing[f]) {
                last = f;
                break;
            }
        int ends = last >= 0;
        if (chained && !ends) { /* a step of a walk: classified below */
            double turn = (t->heading[s->touchdown] - t->heading[first]) / GEOM_DEG;
            cand[ncand++] = (step_candidate){first, s->touchdown, s->foot, travel(t, p, first, s->touchdown), turn, 0};
            continue;
        }
        if (!chained && ends) continue; /* one step from standing to standing */
        seg_segment *seg = seg_push(out);
        if (!seg) {
            failed = 1;
            break;
        }
        seg->first = first;
        seg->last = ends ? last : s->touchdown;
        seg->primitive = chained ? (s->foot ? SEG_END_RIGHT_STANCE : SEG_END_LEFT_STANCE)
                                 : (s->foot ? SEG_BEGIN_RIGHT_STANCE : SEG_BEGIN_LEFT_STANCE);
        measure(t, seg);
        label_feet(seg, sw, nsw);
    }
    mark_turns(cand, ncand, p);
    for (int i = 0; i < ncand && !failed; i++) {
        const step_candidate *c = &cand[i];
        seg_segment seg = {0};
        seg.first = c->first;
        seg.last = c->last;
        if (c->dir == TRAVEL_LEFT || c->dir == TRAVEL_RIGHT) {
            /* a side-step cycle: the lead foot (the one on the travel side) steps
             * out, the other closes right after */
            int lead = c->dir == TRAVEL_LEFT ? 0 : 1;
            const step_candidate *close = i + 1 < ncand ? &cand[i + 1] : NULL;
            if (c->foot != lead || !close || close->dir != c->dir || close->first != c->last) continue;
            seg.last = close->last;
            seg.primitive = lead == 0 ? SEG_SIDESTEP_LEFT : SEG_SIDESTEP_RIGHT;
            i++;
        } else if (c->dir == TRAVEL_BACK) {
            seg.primitive = c->foot ? SEG_BACK_RIGHT_STANCE : SEG_BACK_LEFT_STANCE;
        } else if (c->turn) {
            seg.primitive = c->foot ? SEG_TURN_LEFT_RIGHT_STANCE : SEG_TURN_RIGHT_LEFT_STANCE;
        } else {
            seg.primitive = c->foot ? SEG_RIGHT_STANCE : SEG_LEFT_STANCE;
        }
        seg_segment *dst = seg_push(out);
        if (!dst) {
            failed = 1;
            break;
        }
        *dst = seg;
        measure(t, dst);
        label_feet(dst, sw, nsw);
    }
    free(sw);
    free(standing);
    free(cand);
    return failed ? -1 : 0;
}

/* ---------------------------------------------------------------- reaches */

typedef struct {
    int start, contact, end;
    int hold_first, hold_last; /* -1 without a hold */
    double peak_ext;           /* largest extension, cm */
} reach_event;

static const int hand_roles[2] = {SEG_ROLE_LEFT_HAND, SEG_ROLE_RIGHT_HAND};

/* Per-frame extension, world speed and speed relative to the hips of one hand. */
typedef struct {
    double *ext, *speed, *rel_speed;
} hand_track;

static void hand_track_fill(const tracks *t, const seg_params *p, int hand, hand_track *h)
{
    int n = t->n, role = hand_roles[hand];
    for (int f = 0; f < n; f++) h->ext[f] = vec3_dist(at(t, f, role), at(t, f, SEG_ROLE_HIPS));
    memcpy(h->speed, h->ext, (size_t)n * sizeof *h->ext);
    double rest = quantile(h->speed, n, p->hand_rest_percentile);
    for (int f = 0; f < n; f++) {
        h->ext[f] -= rest;
        int a, b;
        window(t, f, &a, &b);
        h->speed[f] = speed_of(t, at(t, a, role), at(t, b, role), a, b, 0);
        vec3 ra = vec3_sub(at(t, a, role), at(t, a, SEG_ROLE_HIPS));
        vec3 rb = vec3_sub(at(t, b, role), at(t, b, SEG_ROLE_HIPS));
        h->rel_speed[f] = speed_of(t, ra, rb, a, b, 0);
    }
}

/* Start (dir -1) or end (dir +1) of the motion from an event boundary frame
 * towards limit: the nearest frame whose extension is within rest_band_cm of
 * the lowest in that range — where the hand leaves its low.  The hand-to-hips
 * distance may first shrink as the hand rises past the hip, so when the
 * extension keeps rising monotonically beyond that frame up to a frame where
 * the hand is still relative to the hips, the motion starts there instead. */
static int motion_bound(const hand_track *h, const seg_params *p, int from, int limit, int dir)
{
    double low = h->ext[from];
    for (int f = from; f != limit + dir; f += dir) low = fmin(low, h->ext[f]);
    int f = from;
    while (f != limit && h->ext[f] > low + p->rest_band_cm) f += dir;
    int g = f;
    while (g != limit && h->ext[g + dir] <= h->ext[g]) g += dir; /* down to the low itself */
    while (g != limit && h->rel_speed[g] >= p->hand_rest_speed_cms && h->ext[g + dir] >= h->ext[g]) g += dir;
    return h->rel_speed[g] < p->hand_rest_speed_cms ? g : f;
}

/* Extension events of one hand. */
static int hand_events(const tracks *t, const seg_params *p, const hand_track *h, reach_event **out, int *count)
{
    int n = t->n, cap = 4, ne = 0, min_len = (int)lround(p->reach_min_s * t->fps);
    const double *ext = h->ext, *speed = h->speed;
    reach_event *ev = malloc((size_t)cap * sizeof *ev);
    if (!ev) return -1;
    for (int f = 0; f < n;) {
        if (ext[f] <= p->reach_enter_cm) {
            f++;
            continue;
        }
        int e = f;
        while (e < n && ext[e] >= p->reach_leave_cm) e++;
        int a = f, b = e - 1;
        f = e;
        if (b - a + 1 < min_len) continue;
        /* the hand stops at its target: the slowest extended frame */
        int peak = a, contact = a;
        for (int g = a; g <= b; g++) {
            if (ext[g] > ext[peak]) peak = g;
            if (speed[g] < speed[contact]) contact = g;
        }
        if (speed[contact] >= p->reach_contact_speed_cms) continue; /* an arm swing, not a target */
        int h0 = contact, h1 = contact;
        while (h0 > a && speed[h0 - 1] < p->hold_speed_cms) h0--;
        while (h1 < b && speed[h1 + 1] < p->hold_speed_cms) h1++;
        int held = speed[contact] < p->hold_speed_cms && (h1 - h0) / t->fps >= p->hold_min_s;
        if (ne == cap) {
            reach_event *grown = realloc(ev, (size_t)cap * 2 * sizeof *ev);
            if (!grown) {
                free(ev);
                return -1;
            }
            ev = grown;
            cap *= 2;
        }
        /* start/end: the event's entry and exit for now, widened below */
        ev[ne++] = (reach_event){a, contact, b, held ? h0 : -1, held ? h1 : -1, ext[peak]};
    }
    for (int i = 0; i < ne; i++) {
        ev[i].start = motion_bound(h, p, ev[i].start, i > 0 ? ev[i - 1].end : 0, -1);
        ev[i].end = motion_bound(h, p, ev[i].end, i + 1 < ne ? ev[i + 1].start : n - 1, +1);
    }
    *out = ev;
    *count = ne;
    return 0;
}

/* Hand position at contact in the body frame of the reach's first frame. */
static vec3 contact_local(const tracks *t, double floor_cm, int first, int contact, int hand)
{
    vec3 origin = at(t, first, SEG_ROLE_HIPS);
    origin.y = floor_cm;
    vec3 r = vec3_sub(at(t, contact, hand_roles[hand]), origin);
    double th = t->heading[first], c = cos(th), s = sin(th);
    return vec3_make(r.x * c - r.z * s, r.y, r.x * s + r.z * c);
}

static int push_reach(const tracks *t, double floor_cm, seg_list *out, seg_hand hand, const reach_event *e)
{
    if (!(e->start < e->contact && e->contact < e->end)) return 0;
    for (int part = 0; part < 2; part++) {
        seg_segment *s = seg_push(out);
        if (!s) return -1;
        s->primitive = part ? SEG_RETRIEVE : SEG_REACH;
        s->hand = hand;
        s->first = part ? e->contact : e->start;
        s->last = part ? e->end : e->contact;
        measure(t, s);
        int primary = hand == SEG_HAND_LEFT ? 0 : 1;
        s->contact_local_cm = contact_local(t, floor_cm, e->start, e->contact, primary);
        if (hand == SEG_HAND_BOTH) s->contact_local2_cm = contact_local(t, floor_cm, e->start, e->contact, 0);
        if (e->hold_first >= 0 && !part) add_label(s, SEG_LABEL_START_CONTACT, e->hold_first);
        add_label(s, SEG_LABEL_CONTACT, e->contact);
        if (e->hold_last >= 0 && part) add_label(s, SEG_LABEL_END_CONTACT, e->hold_last);
    }
    return 0;
}

static int reach_segments(const tracks *t, const seg_params *p, double floor_cm, seg_list *out)
{
    size_t bytes = (size_t)t->n * sizeof(double);
    hand_track h = {malloc(bytes), malloc(bytes), malloc(bytes)};
    reach_event *ev[2] = {NULL, NULL};
    int nev[2] = {0, 0}, rc = -1;
    if (!h.ext || !h.speed || !h.rel_speed) goto done;
    for (int hand = 0; hand < 2; hand++) {
        hand_track_fill(t, p, hand, &h);
        if (hand_events(t, p, &h, &ev[hand], &nev[hand])) goto done;
    }
    /* Simultaneous events of both hands (overlapping, contacts close in time)
     * are one two-hand reach when they are alike — extensions and contact
     * heights close; otherwise the weaker is the other hand following the
     * body (a hand on the knee in a squat) and only the stronger is kept. */
    int pair_gap = (int)lround(p->both_hands_s * t->fps);
    unsigned char *left_used = calloc((size_t)(nev[0] ? nev[0] : 1), 1);
    if (!left_used) goto done;
    for (int i = 0; i < nev[1]; i++) {
        const reach_event *r = &ev[1][i];
        int match = -1;
        for (int j = 0; j < nev[0] && match < 0; j++) {
            const reach_event *l = &ev[0][j];
            if (!left_used[j] && l->start <= r->end && r->start <= l->end && abs(l->contact - r->contact) <= pair_gap)
                match = j;
        }
        if (match < 0) {
            if (push_reach(t, floor_cm, out, SEG_HAND_RIGHT, r)) goto free_used;
            continue;
        }
        const reach_event *l = &ev[0][match];
        left_used[match] = 1;
        double weaker = fmin(l->peak_ext, r->peak_ext), stronger = fmax(l->peak_ext, r->peak_ext);
        double dy = at(t, l->contact, SEG_ROLE_LEFT_HAND).y - at(t, r->contact, SEG_ROLE_RIGHT_HAND).y;
        if (weaker < p->both_hands_ratio * stronger || fabs(dy) > p->both_hands_height_cm) {
            int right_leads = r->peak_ext >= l->peak_ext;
            if (push_reach(t, floor_cm, out, right_leads ? SEG_HAND_RIGHT : SEG_HAND_LEFT, right_leads ? r : l))
                goto free_used;
            continue;
        }
        reach_event both = {l->start < r->start ? l->start : r->start, (l->contact + r->contact) / 2,
                            l->end > r->end ? l->end : r->end, -1, -1, stronger};
        int h0 = l->hold_first > r->hold_first ? l->hold_first : r->hold_first;
        int h1 = l->hold_last < r->hold_last ? l->hold_last : r->hold_last;
        if (l->hold_first >= 0 && r->hold_first >= 0 && h0 <= both.contact && both.contact <= h1 &&
            (h1 - h0) / t->fps >= p->hold_min_s) {
            both.hold_first = h0;
            both.hold_last = h1;
        }
        if (push_reach(t, floor_cm, out, SEG_HAND_BOTH, &both)) goto free_used;
    }
    for (int j = 0; j < nev[0]; j++)
        if (!left_used[j] && push_reach(t, floor_cm, out, SEG_HAND_LEFT, &ev[0][j])) goto free_used;
    rc = 0;
free_used:
    free(left_used);
done:
    free(h.ext);
    free(h.speed);
    free(h.rel_speed);
    free(ev[0]);
    free(ev[1]);
    return rc;
}

/* ------------------------------------------------------------------- clip */

static int cmp_segment(const void *a, const void *b)
{
    const seg_segment *x = a, *y = b;
    if (x->first != y->first) return x->first < y->first ? -1 : 1;
    if (x->primitive != y->primitive) return x->primitive < y->primitive ? -1 : 1;
    if (x->hand != y->hand) return x->hand < y->hand ? -1 : 1;
    return (x->last > y->last) - (x->last < y->last);
}

void seg_result_free(seg_result *r)
{
    free(r->foot_contact[0]);
    free(r->foot_contact[1]);
    free(r->segments);
    memset(r, 0, sizeof *r);
}

int seg_clip(const skeleton *s, const motion *m, const seg_body *b, const seg_params *p, int what,
             seg_result *out, const char *file, diag_sink *d)
{
    memset(out, 0, sizeof *out);
    if (check_params(p, file, d)) return -1;
    if (m->njoints != s->njoints)
        return diag_error(d, file, 0, 0, "motion has %d joints, skeleton %d", m->njoints, s->njoints);
    if (!(m->fps > 0) || !isfinite(m->fps)) return diag_error(d, file, 0, 0, "frame rate must be > 0");
    if (!(s->unit_cm > 0) || !isfinite(s->unit_cm))
        return diag_error(d, file, 0, 0, "skeleton unit (cm per unit) must be > 0");
    if (m->nframes < 2) return diag_error(d, file, 0, 0, "a clip of %d frame(s) cannot be segmented", m->nframes);
    for (int r = 0; r < SEG_ROLE_COUNT; r++)
        if (b->joint[r] < 0 || b->joint[r] >= s->njoints)
            return diag_error(d, file, 0, 0, "body role %s: joint index %d out of range", role_names[r], b->joint[r]);

    tracks t;
    if (tracks_build(&t, s, m, b, p, file, d)) return -1;
    seg_list list = {0};
    double level[2];
    out->nframes = t.n;
    out->fps = t.fps;
    out->foot_contact[0] = malloc((size_t)t.n);
    out->foot_contact[1] = malloc((size_t)t.n);
    int failed = !out->foot_contact[0] || !out->foot_contact[1] || floor_levels(&t, p, level, &out->floor_cm);
    if (!failed) {
        detect_contacts(&t, p, level, 0, out->foot_contact[0]);
        detect_contacts(&t, p, level, 1, out->foot_contact[1]);
        if (what & SEG_WALK) failed = walk_segments(&t, p, out->foot_contact, &list, &out->nswings);
    }
    if (!failed && (what & SEG_REACHES)) failed = reach_segments(&t, p, out->floor_cm, &list);
    tracks_free(&t);
    if (failed) {
        free(list.items);
        seg_result_free(out);
        return diag_error(d, file, 0, 0, "out of memory segmenting the clip");
    }
    if (list.count) qsort(list.items, (size_t)list.count, sizeof *list.items, cmp_segment);
    out->segments = list.items;
    out->nsegments = list.count;
    return 0;
}

/* ----------------------------------------------------------------- report */

void seg_report_init(seg_report *r) { memset(r, 0, sizeof *r); }

void seg_report_add(seg_report *r, const seg_result *res)
{
    unsigned char seen[SEG_PRIMITIVE_COUNT][SEG_HAND_COUNT] = {{0}};
    r->clips++;
    r->swings += res->nswings;
    for (int i = 0; i < res->nsegments; i++) {
        const seg_segment *s = &res->segments[i];
        r->segments[s->primitive][s->hand]++;
        if (!seen[s->primitive][s->hand]) {
            seen[s->primitive][s->hand] = 1;
            r->sources[s->primitive][s->hand]++;
        }
    }
}

void seg_report_print(const seg_report *r, FILE *out)
{
    fprintf(out, "segmentation: %d clips, %d foot swings\n", r->clips, r->swings);
    fprintf(out, "%-22s %-6s %9s %6s\n", "primitive", "hand", "segments", "clips");
    for (int p = 0; p < SEG_PRIMITIVE_COUNT; p++) {
        int first = seg_primitive_is_walk(p) ? SEG_HAND_NONE : SEG_HAND_LEFT;
        int last = seg_primitive_is_walk(p) ? SEG_HAND_NONE : SEG_HAND_BOTH;
        for (int h = first; h <= last; h++)
            fprintf(out, "%-22s %-6s %9d %6d%s\n", primitive_names[p], seg_hand_name(h), r->segments[p][h],
                    r->sources[p][h], r->segments[p][h] ? "" : "   no data");
    }
}
