/* footlock.c — plant detection, analytic two-bone leg IK, pelvis drop. */
#include "runtime/synth/footlock.h"

#include <stdlib.h>
#include <string.h>

#include "runtime/synth/ik.h" /* ik_blend_weight */

#define FOOTLOCK_MAX_LEGS 4
/* Pins stop this short of a fully straight leg, where the knee would snap. */
#define FOOTLOCK_REACH 0.995

void footlock_options_default(footlock_options *o)
{
    o->height_cm = 3.0;
    o->speed_cm_s = 30.0;
    o->min_frames = 3;
    o->blend_frames = 6;
}

int footlock_leg_find(const skeleton *s, footlock_side side, footlock_leg *leg, diag_sink *d)
{
    const char *x = side == FOOTLOCK_LEFT ? "L" : "R";
    char name[4][SKEL_NAME_MAX];
    snprintf(name[0], sizeof name[0], "UpperLeg_%s", x);
    snprintf(name[1], sizeof name[1], "LowerLeg_%s", x);
    snprintf(name[2], sizeof name[2], "Foot_%s", x);
    snprintf(name[3], sizeof name[3], "Toes_%s", x);
    int j[4];
    for (int i = 0; i < 4; i++) {
        j[i] = skel_find(s, name[i]);
        if (j[i] < 0 && i < 3) return diag_error(d, NULL, 0, 0, "footlock: skeleton has no joint '%s'", name[i]);
    }
    if (s->joints[j[1]].parent != j[0] || s->joints[j[2]].parent != j[1])
        return diag_error(d, NULL, 0, 0, "footlock: %s, %s, %s are not a chain", name[0], name[1], name[2]);
    leg->hip = j[0];
    leg->knee = j[1];
    leg->ankle = j[2];
    leg->toe = j[3];
    return 0;
}

static int check_leg(const skeleton *s, const footlock_leg *l, diag_sink *d)
{
    if (l->hip < 0 || l->knee < 0 || l->ankle < 0 || l->hip >= s->njoints || l->knee >= s->njoints ||
        l->ankle >= s->njoints || l->toe >= s->njoints || s->joints[l->knee].parent != l->hip ||
        s->joints[l->ankle].parent != l->knee || s->joints[l->hip].parent < 0)
        return diag_error(d, NULL, 0, 0, "footlock: leg joints are not a hip-knee-ankle chain below a pelvis");
    return 0;
}

/* Fills 0-runs shorter than min between contacts, then drops 1-runs shorter than min. */
static void clean_runs(unsigned char *c, int n, int min)
{
    for (int pass = 0; pass < 2; pass++) {
        unsigned char v = pass == 0 ? 0 : 1;
        for (int f = 0; f < n;) {
            if (c[f] != v) { f++; continue; }
            int end = f;
            while (end < n && c[end] == v) end++;
            int inner = v == 0 ? f > 0 && end < n : 1; /* gaps only between contacts */
            if (inner && end - f < min) memset(c + f, !v, (size_t)(end - f));
            f = end;
        }
    }
}

int footlock_detect(const skeleton *s, const motion *m, const footlock_leg *leg, const footlock_options *o,
                    unsigned char *contact, diag_sink *d)
{
    if (check_leg(s, leg, d) != 0) return -1;
    if (m->njoints != s->njoints || m->nframes < 1 || !(m->fps > 0))
        return diag_error(d, NULL, 0, 0, "footlock: motion does not fit the skeleton");
    vec3 *ankle = malloc(sizeof(vec3) * (size_t)m->nframes);
    if (!ankle) return diag_error(d, NULL, 0, 0, "footlock: out of memory");
    vec3 g[SKEL_MAX_JOINTS];
    double lowest = HUGE_VAL;
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(s, m, f, g, NULL);
        ankle[f] = g[leg->ankle];
        lowest = fmin(lowest, ankle[f].y);
    }
    for (int f = 0; f < m->nframes; f++) {
        int a = f > 0 ? f - 1 : f, b = f + 1 < m->nframes ? f + 1 : f;
        vec3 step = vec3_sub(ankle[b], ankle[a]);
        step.y = 0;
        double speed = b > a ? vec3_len(step) * m->fps / (b - a) : 0;
        contact[f] = ankle[f].y - lowest < o->height_cm && speed < o->speed_cm_s;
    }
    clean_runs(contact, m->nframes, o->min_frames);
    free(ankle);
    return 0;
}

/* A vector perpendicular to u, as close to want as possible (fallback when want is parallel). */
static vec3 perpendicular(vec3 u, vec3 want, vec3 fallback)
{
    vec3 p = vec3_sub(want, vec3_scale(u, vec3_dot(want, u)));
    if (vec3_len(p) < 1e-6 * (vec3_len(want) + 1e-12)) p = vec3_sub(fallback, vec3_scale(u, vec3_dot(fallback, u)));
    if (vec3_len(p) < 1e-9) p = vec3_cross(u, fabs(u.x) < 0.9 ? vec3_make(1, 0, 0) : vec3_make(0, 0, 1));
    return vec3_norm(p);
}

static quat frame_quat(vec3 u, vec3 v)
{
    vec3 n = vec3_cross(u, v);
    mat3 r = {{{u.x, v.x, n.x}, {u.y, v.y, n.y}, {u.z, v.z, n.z}}};
    return mat3_to_quat(r);
}

/* How far from the hip a pinned ankle may be: FOOTLOCK_REACH of the leg's
 * length, or as far as it is in the pose when that leg is straighter (so no
 * pop as a pin ramps in on a straight leg). */
static double leg_reach(const skeleton *s, const footlock_leg *l, const vec3 *gpos)
{
    double length = vec3_len(s->joints[l->knee].offset) + vec3_len(s->joints[l->ankle].offset);
    double now = vec3_dist(gpos[l->ankle], gpos[l->hip]);
    return fmax(length * FOOTLOCK_REACH, fmin(now, length * (1 - 1e-9)));
}

/* Two-bone IK: turns hip and knee so the ankle is at target (or as near as the
 * leg reaches), the knee staying in the leg's plane; the foot keeps its global
 * rotation.  gpos/grot are the pose's globals (updated for the leg). */
static void two_bone(const skeleton *s, const footlock_leg *l, vec3 target, quat *rot, vec3 *gpos, quat *grot)
{
    vec3 H = gpos[l->hip], K = gpos[l->knee], A = gpos[l->ankle];
    double l1 = vec3_dist(K, H), l2 = vec3_dist(A, K);
    vec3 to = vec3_sub(target, H);
    double d = vec3_len(to);
    if (d < 1e-9 || l1 < 1e-9 || l2 < 1e-9) return;
    d = fmin(fmax(d, fabs(l1 - l2) + 1e-6), leg_reach(s, l, gpos));
    vec3 fallback = l->toe >= 0 ? vec3_sub(gpos[l->toe], A) : vec3_make(0, 0, 1); /* knees face the toes */
    vec3 u0 = vec3_norm(vec3_sub(A, H));
    vec3 v0 = perpendicular(u0, vec3_sub(K, H), fallback);
    vec3 u = vec3_norm(to), v = perpendicular(u, v0, fallback);
    double alpha0 = atan2(vec3_dot(vec3_sub(K, H), v0), vec3_dot(vec3_sub(K, H), u0));
    double c = (l1 * l1 + d * d - l2 * l2) / (2 * l1 * d);
    double alpha = acos(fmin(1, fmax(-1, c)));
    /* the leg's plane onto the new one, then the thigh about the plane's normal */
    quat plane = quat_mul(frame_quat(u, v), quat_conj(frame_quat(u0, v0)));
    quat thigh = quat_mul(quat_from_axis_angle(vec3_cross(u, v), alpha - alpha0), plane);
    vec3 K1 = vec3_add(H, quat_rotate(thigh, vec3_sub(K, H)));
    vec3 A1 = vec3_add(K1, quat_rotate(thigh, vec3_sub(A, K)));
    vec3 A2 = vec3_add(H, vec3_scale(u, d));
    quat shank = quat_mul(quat_between(vec3_sub(A1, K1), vec3_sub(A2, K1)), thigh);
    quat g_hip = quat_normalize(quat_mul(thigh, grot[l->hip]));
    quat g_knee = quat_normalize(quat_mul(shank, grot[l->knee]));
    quat g_foot = grot[l->ankle];
    int pelvis = s->joints[l->hip].parent;
    rot[l->hip] = quat_hemisphere(quat_normalize(quat_mul(quat_conj(grot[pelvis]), g_hip)), rot[l->hip]);
    rot[l->knee] = quat_hemisphere(quat_normalize(quat_mul(quat_conj(g_hip), g_knee)), rot[l->knee]);
    rot[l->ankle] = quat_hemisphere(quat_normalize(quat_mul(quat_conj(g_knee), g_foot)), rot[l->ankle]);
}

typedef struct {
    int first, last;
    vec3 at;
} plant;

int footlock_apply(const skeleton *s, motion *m, const footlock_leg *legs, int nlegs,
                   const unsigned char *const *contact, const footlock_options *o, footlock_report *report,
                   diag_sink *d)
{
    if (nlegs < 1 || nlegs > FOOTLOCK_MAX_LEGS)
        return diag_error(d, NULL, 0, 0, "footlock: needs 1..%d legs", FOOTLOCK_MAX_LEGS);
    for (int i = 0; i < nlegs; i++) {
        if (check_leg(s, &legs[i], d) != 0) return -1;
        if (s->joints[legs[i].hip].parent != s->joints[legs[0].hip].parent)
            return diag_error(d, NULL, 0, 0, "footlock: the legs hang from different pelvis joints");
    }
    if (m->njoints != s->njoints || m->nframes < 1)
        return diag_error(d, NULL, 0, 0, "footlock: motion does not fit the skeleton");
    if (o->blend_frames < 0) return diag_error(d, NULL, 0, 0, "footlock: blend window must be >= 0 frames");
    int nf = m->nframes, blend = o->blend_frames;
    int pelvis = s->joints[legs[0].hip].parent, above = s->joints[pelvis].parent;
    size_t cells = (size_t)nf * (size_t)nlegs;
    vec3 *ankle = malloc(sizeof(vec3) * cells), *target = malloc(sizeof(vec3) * cells);
    double *weight = malloc(sizeof(double) * cells), *drop = malloc(sizeof(double) * (size_t)nf);
    double *drop_smooth = malloc(sizeof(double) * (size_t)nf);
    plant *plants = malloc(sizeof(plant) * (size_t)(nf / 2 + 1) * (size_t)nlegs);
    int *nplants = calloc((size_t)nlegs, sizeof(int));
    if (!ankle || !target || !weight || !drop || !drop_smooth || !plants || !nplants) {
        free(ankle), free(target), free(weight), free(drop), free(drop_smooth), free(plants), free(nplants);
        return diag_error(d, NULL, 0, 0, "footlock: out of memory");
    }
    vec3 g[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    for (int f = 0; f < nf; f++) {
        fk_frame(s, m, f, g, NULL);
        for (int i = 0; i < nlegs; i++) ankle[(size_t)f * nlegs + i] = g[legs[i].ankle];
    }
    /* plants: runs of contact, pinned at their mean horizontal ankle position */
    footlock_report rep = {0};
    for (int i = 0; i < nlegs; i++) {
        plant *pl = plants + (size_t)i * (nf / 2 + 1);
        for (int f = 0; f < nf;) {
            if (!contact[i][f]) { f++; continue; }
            int end = f;
            vec3 sum = vec3_zero();
            while (end < nf && contact[i][end]) sum = vec3_add(sum, ankle[(size_t)end++ * nlegs + i]);
            pl[nplants[i]++] = (plant){f, end - 1, vec3_scale(sum, 1.0 / (end - f))}; /* height unused */
            f = end;
        }
        rep.plants += nplants[i];
    }
    /* per frame and leg: the pin, blended from the unedited ankle by the plants' weights */
    for (int f = 0; f < nf; f++)
        for (int i = 0; i < nlegs; i++) {
            size_t c = (size_t)f * nlegs + i;
            const plant *pl = plants + (size_t)i * (nf / 2 + 1);
            double wsum = 0;
            vec3 pull = vec3_zero();
            for (int p = 0; p < nplants[i]; p++) {
                int dist = f < pl[p].first ? pl[p].first - f : f > pl[p].last ? f - pl[p].last : 0;
                double w = dist == 0 ? 1 : blend > 0 ? ik_blend_weight(1.0 - (double)dist / blend) : 0;
                wsum += w;
                vec3 to_pin = vec3_sub(pl[p].at, ankle[c]);
                to_pin.y = 0; /* the heel still rolls: only the horizontal position is pinned */
                pull = vec3_add(pull, vec3_scale(to_pin, w));
            }
            weight[c] = fmin(1, wsum);
            target[c] = vec3_add(ankle[c], vec3_scale(pull, 1.0 / fmax(1, wsum)));
            rep.max_pin_cm = fmax(rep.max_pin_cm, vec3_dist(target[c], ankle[c]));
        }
    /* pelvis drop where a pin is beyond the leg's reach */
    for (int f = 0; f < nf; f++) {
        drop[f] = 0;
        fk_frame(s, m, f, g, NULL);
        for (int i = 0; i < nlegs; i++) {
            size_t c = (size_t)f * nlegs + i;
            if (weight[c] <= 0) continue;
            double reach = leg_reach(s, &legs[i], g);
            vec3 delta = vec3_sub(target[c], g[legs[i].hip]);
            if (vec3_len(delta) <= reach) continue;
            double horizontal2 = delta.x * delta.x + delta.z * delta.z;
            double disc = reach * reach - horizontal2;
            /* smallest downward shift y of the hip with |delta + y up| = reach */
            double need = disc >= 0 ? -delta.y - sqrt(disc) : -delta.y;
            drop[f] = fmax(drop[f], fmax(0, need));
        }
    }
    for (int f = 0; f < nf; f++) {
        drop_smooth[f] = 0;
        for (int k = f - blend; k <= f + blend; k++)
            if (k >= 0 && k < nf && drop[k] > 0)
                drop_smooth[f] = fmax(drop_smooth[f], drop[k] * ik_blend_weight(1.0 - (double)abs(k - f) / (blend + 1)));
        rep.max_hips_drop_cm = fmax(rep.max_hips_drop_cm, drop_smooth[f]);
    }
    for (int f = 0; f < nf; f++) {
        vec3 *trans = motion_trans(m, f);
        quat *rot = motion_rot(m, f);
        if (drop_smooth[f] > 0) {
            fk_frame(s, m, f, g, gr);
            quat to_local = above >= 0 ? quat_conj(gr[above]) : quat_identity();
            trans[pelvis] = vec3_add(trans[pelvis], quat_rotate(to_local, vec3_make(0, -drop_smooth[f], 0)));
        }
        int any = 0;
        for (int i = 0; i < nlegs; i++) any |= weight[(size_t)f * nlegs + i] > 0;
        if (!any) continue;
        fk_frame(s, m, f, g, gr);
        for (int i = 0; i < nlegs; i++) {
            size_t c = (size_t)f * nlegs + i;
            if (weight[c] <= 0) continue;
            two_bone(s, &legs[i], target[c], rot, g, gr);
        }
        if (report) {
            fk_frame(s, m, f, g, NULL);
            for (int i = 0; i < nlegs; i++) {
                size_t c = (size_t)f * nlegs + i;
                if (weight[c] >= 1) rep.max_error_cm = fmax(rep.max_error_cm, vec3_dist(g[legs[i].ankle], target[c]));
            }
        }
    }
    free(ankle), free(target), free(weight), free(drop), free(drop_smooth), free(plants), free(nplants);
    if (report) *report = rep;
    return 0;
}
