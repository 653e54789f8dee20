#include "runtime/core/skeleton.h"

#include <stdlib.h>
#include <string.h>

int skel_init(skeleton *s, int njoints)
{
    memset(s, 0, sizeof *s);
    s->unit_cm = 1.0;
    if (njoints <= 0 || njoints > SKEL_MAX_JOINTS) return -1;
    s->joints = calloc((size_t)njoints, sizeof *s->joints);
    if (!s->joints) return -1;
    s->njoints = njoints;
    return 0;
}

void skel_free(skeleton *s)
{
    free(s->joints);
    memset(s, 0, sizeof *s);
}

int skel_copy(skeleton *dst, const skeleton *src)
{
    if (skel_init(dst, src->njoints)) return -1;
    memcpy(dst->joints, src->joints, (size_t)src->njoints * sizeof *src->joints);
    dst->unit_cm = src->unit_cm;
    return 0;
}

int skel_find(const skeleton *s, const char *name)
{
    for (int i = 0; i < s->njoints; i++)
        if (strcmp(s->joints[i].name, name) == 0) return i;
    return -1;
}

int skel_channel_count(const skeleton *s)
{
    int n = 0;
    for (int i = 0; i < s->njoints; i++) n += s->joints[i].nchannels;
    return n;
}

euler_order skel_rotation_order(const skel_joint *j)
{
    int axes[3], n = 0;
    for (int c = 0; c < j->nchannels && n < 3; c++)
        if (j->channels[c] >= CHAN_XROT) axes[n++] = j->channels[c] - CHAN_XROT;
    if (n >= 2) return euler_order_of(axes[0], axes[1]);
    if (n == 1) return euler_order_of(axes[0], (axes[0] + 1) % 3);
    return EULER_ZXY;
}

int motion_init(motion *m, int nframes, int njoints, double fps)
{
    memset(m, 0, sizeof *m);
    if (nframes < 0 || njoints <= 0) return -1;
    size_t n = (size_t)nframes * (size_t)njoints;
    m->trans = calloc(n ? n : 1, sizeof *m->trans);
    m->rot = malloc((n ? n : 1) * sizeof *m->rot);
    if (!m->trans || !m->rot) {
        motion_free(m);
        return -1;
    }
    for (size_t i = 0; i < n; i++) m->rot[i] = quat_identity();
    m->nframes = nframes;
    m->njoints = njoints;
    m->fps = fps;
    return 0;
}

void motion_free(motion *m)
{
    free(m->trans);
    free(m->rot);
    memset(m, 0, sizeof *m);
}

int motion_copy(motion *dst, const motion *src)
{
    if (motion_init(dst, src->nframes, src->njoints, src->fps)) return -1;
    size_t n = (size_t)src->nframes * (size_t)src->njoints;
    memcpy(dst->trans, src->trans, n * sizeof *src->trans);
    memcpy(dst->rot, src->rot, n * sizeof *src->rot);
    return 0;
}

static int has_position_channels(const skel_joint *j)
{
    for (int c = 0; c < j->nchannels; c++)
        if (j->channels[c] <= CHAN_ZPOS) return 1;
    return 0;
}

void motion_apply_rest_offsets(motion *m, const skeleton *s)
{
    for (int j = 0; j < s->njoints && j < m->njoints; j++) {
        if (has_position_channels(&s->joints[j])) continue;
        for (int f = 0; f < m->nframes; f++) motion_trans(m, f)[j] = s->joints[j].offset;
    }
}

void fk_pose(const skeleton *s, const vec3 *trans, const quat *rot, vec3 *gpos, quat *grot)
{
    /* Parents come first, so one forward pass suffices; a local buffer keeps
     * the global rotations when the caller does not want them. */
    quat local_grot[SKEL_MAX_JOINTS];
    quat *g = grot ? grot : local_grot;
    vec3 local_gpos[SKEL_MAX_JOINTS];
    vec3 *p = gpos ? gpos : local_gpos;
    for (int j = 0; j < s->njoints; j++) {
        int parent = s->joints[j].parent;
        if (parent < 0) {
            g[j] = rot[j];
            p[j] = trans[j];
        } else {
            g[j] = quat_mul(g[parent], rot[j]);
            p[j] = vec3_add(p[parent], quat_rotate(g[parent], trans[j]));
        }
    }
}

void fk_frame(const skeleton *s, const motion *m, int frame, vec3 *gpos, quat *grot)
{
    fk_pose(s, motion_trans(m, frame), motion_rot(m, frame), gpos, grot);
}

void fk_range(const skeleton *s, const motion *m, int first, int count, vec3 *gpos)
{
    for (int f = 0; f < count; f++)
        fk_frame(s, m, first + f, gpos + (size_t)f * s->njoints, NULL);
}

vec3 fk_end_site(const skeleton *s, int joint, const vec3 *gpos, const quat *grot)
{
    const skel_joint *j = &s->joints[joint];
    if (!j->has_end_site) return gpos[joint];
    return vec3_add(gpos[joint], quat_rotate(grot[joint], j->end_site));
}
