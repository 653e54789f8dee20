/* mirror.c — sagittal mirroring of poses (see mirror.h). */
#include "runtime/synth/mirror.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* P q P for the plane through facing a: the rotation seen in the mirror.  In
 * the frame facing +Z the plane is x = 0, where it is (w, x, -y, -z). */
static quat reflect_rot(quat q, double facing)
{
    quat h = quat_from_axis_angle(vec3_make(0, 1, 0), facing);
    quat l = quat_mul(quat_mul(quat_conj(h), q), h);
    return quat_mul(quat_mul(h, quat_make(l.w, l.x, -l.y, -l.z)), quat_conj(h));
}

vec3 mirror_point(vec3 p, vec3 origin, double facing)
{
    vec3 left = vec3_make(cos(facing), 0, -sin(facing)); /* the plane's normal */
    double d = vec3_dot(vec3_sub(p, origin), left);
    return vec3_sub(p, vec3_scale(left, 2 * d));
}

/* The name with its side swapped, or "" when it has no side. */
static void swapped_name(const char *name, char *out, size_t cap)
{
    static const char *const pairs[][2] = {{"Left", "Right"}, {"left", "right"}, {"_L", "_R"}, {"_l", "_r"}};
    snprintf(out, cap, "%s", "");
    size_t n = strlen(name);
    for (size_t k = 0; k < sizeof pairs / sizeof pairs[0]; k++)
        for (int s = 0; s < 2; s++) {
            const char *from = pairs[k][s], *to = pairs[k][1 - s];
            const char *at = strstr(name, from);
            size_t fl = strlen(from);
            /* suffixes only for the short _L/_R forms */
            if (!at || (fl == 2 && at + fl != name + n)) continue;
            snprintf(out, cap, "%.*s%s%s", (int)(at - name), name, to, at + fl);
            return;
        }
}

/* The axis-aligned rotation (a signed permutation of the axes) nearest q, or
 * q when none is near: mirror conventions of local frames are such
 * rotations, and a captured stance is never exactly symmetric (arms and legs
 * a few degrees apart would skew every mirrored pose by as much). */
static quat snap_axes(quat q)
{
    mat3 r = quat_to_mat3(q), snapped = {{{0}}};
    int used = 0;
    for (int i = 0; i < 3; i++) {
        int best = 0;
        for (int k = 1; k < 3; k++)
            if (fabs(r.m[i][k]) > fabs(r.m[i][best])) best = k;
        if (fabs(r.m[i][best]) < 0.7 || (used & (1 << best))) return q;
        used |= 1 << best;
        snapped.m[i][best] = r.m[i][best] > 0 ? 1 : -1;
    }
    const double (*a)[3] = snapped.m;
    double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                 a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    return det > 0 ? quat_hemisphere(mat3_to_quat(snapped), q) : q;
}

static void global_rotations(const skeleton *s, const quat *rot, quat *g)
{
    for (int j = 0; j < s->njoints; j++) {
        int p = s->joints[j].parent;
        g[j] = p < 0 ? rot[j] : quat_mul(g[p], rot[j]);
    }
}

int mirror_init(mirror_map *m, const skeleton *s, const quat *ref_rot, double facing, diag_sink *d)
{
    memset(m, 0, sizeof *m);
    int n = s->njoints;
    m->skel = s;
    m->facing = facing;
    m->joint = malloc((size_t)n * sizeof *m->joint);
    m->corr = malloc((size_t)n * sizeof *m->corr);
    quat *g = malloc((size_t)n * sizeof *g);
    if (!m->joint || !m->corr || !g) {
        free(g);
        mirror_free(m);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    for (int j = 0; j < n; j++) {
        char other[SKEL_NAME_MAX];
        swapped_name(s->joints[j].name, other, sizeof other);
        int k = other[0] ? skel_find(s, other) : -1;
        m->joint[j] = k >= 0 ? k : j;
    }
    for (int j = 0; j < n; j++) {
        int p = s->joints[j].parent, mp = s->joints[m->joint[j]].parent;
        if ((p < 0) != (mp < 0) || (p >= 0 && m->joint[p] != mp)) {
            free(g);
            int bad = j;
            mirror_free(m);
            return diag_error(d, NULL, 0, 0, "mirror: joint %s and its mirror have unmatched parents",
                              s->joints[bad].name);
        }
    }
    global_rotations(s, ref_rot, g);
    for (int j = 0; j < n; j++)
        m->corr[j] = snap_axes(quat_normalize(quat_mul(quat_conj(reflect_rot(g[j], facing)), g[m->joint[j]])));
    free(g);
    return 0;
}

void mirror_free(mirror_map *m)
{
    free(m->joint);
    free(m->corr);
    m->joint = NULL;
    m->corr = NULL;
}

/* Local rotations from global ones (parents first). */
static void local_rotations(const skeleton *s, const quat *g, quat *rot)
{
    for (int j = 0; j < s->njoints; j++) {
        int p = s->joints[j].parent;
        rot[j] = p < 0 ? g[j] : quat_normalize(quat_mul(quat_conj(g[p]), g[j]));
    }
}

void mirror_pose(const mirror_map *m, double facing, const quat *rot, quat *out)
{
    const skeleton *s = m->skel;
    quat g[SKEL_MAX_JOINTS], gm[SKEL_MAX_JOINTS];
    global_rotations(s, rot, g);
    for (int j = 0; j < s->njoints; j++) gm[m->joint[j]] = quat_mul(reflect_rot(g[j], facing), m->corr[j]);
    local_rotations(s, gm, out);
    for (int j = 0; j < s->njoints; j++) out[j] = quat_hemisphere(out[j], rot[m->joint[j]]);
}

void mirror_copy_side(const mirror_map *m, int side_root, quat *rot)
{
    const skeleton *s = m->skel;
    quat g[SKEL_MAX_JOINTS];
    unsigned char in[SKEL_MAX_JOINTS] = {0};
    quat gm[SKEL_MAX_JOINTS]; /* the mirrored pose's global rotations, where needed */
    global_rotations(s, rot, g);
    /* the side's local rotations are the mirror image's, relative to its own parent (the chest seen in the
     * mirror), across the reference pose's plane: relative rotations mirror the same way whatever the body
     * does, where a mirror of the world pose would turn the arm against a chest that leans or twists */
    double facing = m->facing;
    int top = s->joints[side_root].parent;
    if (top >= 0) gm[top] = quat_mul(reflect_rot(g[m->joint[top]], facing), m->corr[m->joint[top]]);
    for (int j = 0; j < s->njoints; j++) {
        int p = s->joints[j].parent;
        in[j] = j == side_root || (p >= 0 && in[p]);
        if (!in[j]) continue;
        int src = m->joint[j];
        gm[j] = quat_mul(reflect_rot(g[src], facing), m->corr[src]);
        quat local = p >= 0 ? quat_mul(quat_conj(gm[p]), gm[j]) : gm[j];
        rot[j] = quat_hemisphere(quat_normalize(local), rot[j]);
    }
}
