#include "runtime/core/retarget.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/fileio.h"

/* ================================================================ joint maps */

void joint_map_free(joint_map *map)
{
    free(map->src);
    free(map->dst);
    free(map->line);
    free(map->name);
    free(map->hinge);
    free(map->hinge_line);
    memset(map, 0, sizeof *map);
}

static int map_error(diag_sink *d, const char *name, const char *line_start, int line, int col, int span,
                     const char *fmt, ...) __attribute__((format(printf, 7, 8)));

static int map_error(diag_sink *d, const char *name, const char *line_start, int line, int col, int span,
                     const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    diag_error(d, name, line, col, "%s", msg);
    diag_attach_source(d, line_start, strcspn(line_start, "\r\n"), span);
    return -1;
}

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }
static int ends_token(char c) { return c == 0 || c == '\n' || c == '#' || is_blank(c); }

/* The line on which an earlier pair names `joint` on one side, or 0. */
static int mapped_line(const joint_map *map, char (*side)[SKEL_NAME_MAX], const char *joint)
{
    for (int i = 0; i < map->count; i++)
        if (strcmp(side[i], joint) == 0) return map->line[i];
    return 0;
}

static int map_grow(joint_map *map, int *cap)
{
    int n = *cap ? 2 * *cap : 32;
    if (n > SKEL_MAX_JOINTS) n = SKEL_MAX_JOINTS;
    void *src = realloc(map->src, (size_t)n * sizeof *map->src);
    if (src) map->src = src;
    void *dst = realloc(map->dst, (size_t)n * sizeof *map->dst);
    if (dst) map->dst = dst;
    void *line = realloc(map->line, (size_t)n * sizeof *map->line);
    if (line) map->line = line;
    if (!src || !dst || !line) return -1;
    *cap = n;
    return 0;
}

#define HINGE_KEYWORD "hinge:"

/* The target joints of a "hinge: A B ..." line (p just after the keyword). */
static int parse_hinges(joint_map *map, const char *name, const char *ls, const char *p, int line, diag_sink *d)
{
    int before = map->nhinges;
    for (;;) {
        while (is_blank(*p)) p++;
        if (ends_token(*p)) break;
        const char *start = p;
        for (; !ends_token(*p); p++)
            if ((unsigned char)*p < 0x20 || *p == 0x7f)
                return map_error(d, name, ls, line, (int)(p - ls) + 1, 1, "unexpected control character 0x%02x",
                                 (unsigned char)*p);
        size_t len = (size_t)(p - start);
        if (len >= SKEL_NAME_MAX)
            return map_error(d, name, ls, line, (int)(start - ls) + 1, (int)len, "joint name longer than %d characters",
                             SKEL_NAME_MAX - 1);
        if (map->nhinges == SKEL_MAX_JOINTS)
            return map_error(d, name, ls, line, (int)(start - ls) + 1, (int)len, "more than %d hinges",
                             SKEL_MAX_JOINTS);
        if (!map->hinge) {
            map->hinge = malloc(SKEL_MAX_JOINTS * sizeof *map->hinge);
            map->hinge_line = malloc(SKEL_MAX_JOINTS * sizeof *map->hinge_line);
            if (!map->hinge || !map->hinge_line) return diag_error(d, name, line, 0, "out of memory");
        }
        char *h = map->hinge[map->nhinges];
        memcpy(h, start, len);
        h[len] = 0;
        for (int i = 0; i < map->nhinges; i++)
            if (strcmp(map->hinge[i], h) == 0)
                return map_error(d, name, ls, line, (int)(start - ls) + 1, (int)len,
                                 "hinge '%s' is already declared on line %d", h, map->hinge_line[i]);
        map->hinge_line[map->nhinges++] = line;
    }
    if (map->nhinges == before)
        return map_error(d, name, ls, line, (int)(p - ls) + 1, 1, "expected target joint names after '%s'",
                         HINGE_KEYWORD);
    return 0;
}

int joint_map_parse(const char *name, const char *text, joint_map *map, diag_sink *d)
{
    memset(map, 0, sizeof *map);
    map->name = strdup(name ? name : "<map>");
    if (!map->name) return diag_error(d, name, 0, 0, "out of memory");
    int cap = 0, line = 1;
    for (const char *ls = text; *ls; line++) {
        const char *tok[3] = {0};
        size_t len[3] = {0};
        int ntok = 0;
        const char *p = ls;
        while (is_blank(*p)) p++;
        if (strncmp(p, HINGE_KEYWORD, strlen(HINGE_KEYWORD)) == 0 && ends_token(p[strlen(HINGE_KEYWORD)])) {
            if (parse_hinges(map, name, ls, p + strlen(HINGE_KEYWORD), line, d)) goto fail;
            ntok = -1;
        }
        while (ntok >= 0 && *p && *p != '\n' && *p != '#' && ntok < 3) {
            if (is_blank(*p)) {
                p++;
                continue;
            }
            const char *start = p;
            for (; !ends_token(*p); p++)
                if ((unsigned char)*p < 0x20 || *p == 0x7f) {
                    map_error(d, name, ls, line, (int)(p - ls) + 1, 1, "unexpected control character 0x%02x",
                              (unsigned char)*p);
                    goto fail;
                }
            tok[ntok] = start;
            len[ntok++] = (size_t)(p - start);
        }
        if (ntok == 1) {
            map_error(d, name, ls, line, (int)(tok[0] + len[0] - ls) + 1, 1,
                      "expected a target joint name after '%.*s'", (int)len[0], tok[0]);
            goto fail;
        }
        if (ntok == 3) {
            map_error(d, name, ls, line, (int)(tok[2] - ls) + 1, (int)len[2],
                      "unexpected '%.*s' after the joint pair (one 'SOURCE TARGET' pair per line)",
                      len[2] > 40 ? 40 : (int)len[2], tok[2]);
            goto fail;
        }
        if (ntok == 2) {
            for (int k = 0; k < 2; k++)
                if (len[k] >= SKEL_NAME_MAX) {
                    map_error(d, name, ls, line, (int)(tok[k] - ls) + 1, (int)len[k],
                              "joint name longer than %d characters", SKEL_NAME_MAX - 1);
                    goto fail;
                }
            if (map->count == SKEL_MAX_JOINTS) {
                map_error(d, name, ls, line, (int)(tok[0] - ls) + 1, (int)len[0],
                          "more than %d joint pairs", SKEL_MAX_JOINTS);
                goto fail;
            }
            if (map->count == cap && map_grow(map, &cap)) {
                diag_error(d, name, line, 0, "out of memory");
                goto fail;
            }
            char *src = map->src[map->count], *dst = map->dst[map->count];
            memcpy(src, tok[0], len[0]);
            src[len[0]] = 0;
            memcpy(dst, tok[1], len[1]);
            dst[len[1]] = 0;
            int before = mapped_line(map, map->src, src);
            if (before) {
                map_error(d, name, ls, line, (int)(tok[0] - ls) + 1, (int)len[0],
                          "source joint '%s' is already mapped on line %d", src, before);
                goto fail;
            }
            before = mapped_line(map, map->dst, dst);
            if (before) {
                map_error(d, name, ls, line, (int)(tok[1] - ls) + 1, (int)len[1],
                          "target joint '%s' is already mapped on line %d", dst, before);
                goto fail;
            }
            map->line[map->count++] = line;
        }
        const char *nl = strchr(ls, '\n');
        if (!nl) break;
        ls = nl + 1;
    }
    if (map->count == 0) {
        diag_error(d, name, 0, 0, "no joint pairs (expected lines 'SOURCE_JOINT TARGET_JOINT')");
        goto fail;
    }
    return 0;
fail:
    joint_map_free(map);
    return -1;
}

int joint_map_read_file(const char *path, joint_map *map, diag_sink *d)
{
    memset(map, 0, sizeof *map);
    char *text;
    size_t len;
    if (file_read_all(path, JOINT_MAP_MAX_BYTES, &text, &len, d)) return -1;
    const char *nul = memchr(text, 0, len);
    if (nul) {
        int line = 1;
        const char *ls = text;
        for (const char *p = text; p < nul; p++)
            if (*p == '\n') {
                line++;
                ls = p + 1;
            }
        diag_error(d, path, line, (int)(nul - ls) + 1, "unexpected NUL byte");
        free(text);
        return -1;
    }
    int rc = joint_map_parse(path, text, map, d);
    free(text);
    return rc;
}

/* ================================================================ resampling */

/* BVH frame times carry 5-7 significant digits (".0083333", "0.0333333"), so
 * the ratio of two rates is taken as the simplest fraction p/q (q <= 1000)
 * within 10 ppm of it; frame positions f * p / q are then exact rationals, and
 * common times fall exactly on input frames. */
#define RATE_PRECISION 1e-5
#define RATE_MAX_DENOMINATOR 1000
#define RESAMPLE_MAX_FRAMES 10000000

/* Continued-fraction convergents of x > 0 until one is within RATE_PRECISION. */
static int simple_fraction(double x, long long *p, long long *q)
{
    long long h0 = 0, h1 = 1, k0 = 1, k1 = 0;
    double v = x;
    for (int i = 0; i < 64; i++) {
        double a = floor(v);
        if (a > 1e9) return 0;
        long long h2 = (long long)a * h1 + h0, k2 = (long long)a * k1 + k0;
        if (k2 > RATE_MAX_DENOMINATOR) return 0;
        h0 = h1, h1 = h2, k0 = k1, k1 = k2;
        if (fabs((double)h1 / (double)k1 - x) <= RATE_PRECISION * x) {
            *p = h1;
            *q = k1;
            return 1;
        }
        if (v - a < 1e-12) return 0;
        v = 1 / (v - a);
    }
    return 0;
}

int motion_resample(const motion *in, double fps, motion *out)
{
    memset(out, 0, sizeof *out);
    if (!(fps > 0) || !isfinite(fps) || !(in->fps > 0) || !isfinite(in->fps) || in->nframes < 0) return -1;
    /* input frames per output frame: p / q when simple */
    long long p = 0, q = 0;
    int rational = simple_fraction(in->fps / fps, &p, &q) && p > 0;
    double count = 0;
    if (in->nframes > 0)
        count = (rational ? (double)((long long)(in->nframes - 1) * q / p)
                          : floor((double)(in->nframes - 1) * fps / in->fps)) + 1;
    if (count > RESAMPLE_MAX_FRAMES) return -1;
    int nframes = (int)count;
    if (motion_init(out, nframes, in->njoints, fps)) return -1;
    for (int f = 0; f < nframes; f++) {
        int k;
        double t;
        if (rational) {
            k = (int)((long long)f * p / q);
            t = (double)((long long)f * p % q) / (double)q;
        } else {
            double u = (double)f * in->fps / fps;
            k = (int)floor(u);
            t = u - k;
        }
        if (k >= in->nframes - 1) {
            k = in->nframes - 1;
            t = 0;
        }
        vec3 *tr = motion_trans(out, f);
        quat *rot = motion_rot(out, f);
        const vec3 *t0 = motion_trans(in, k);
        const quat *r0 = motion_rot(in, k);
        if (t == 0) {
            memcpy(tr, t0, (size_t)in->njoints * sizeof *tr);
            memcpy(rot, r0, (size_t)in->njoints * sizeof *rot);
            continue;
        }
        const vec3 *t1 = motion_trans(in, k + 1);
        const quat *r1 = motion_rot(in, k + 1);
        for (int j = 0; j < in->njoints; j++) {
            tr[j] = vec3_lerp(t0[j], t1[j], t);
            rot[j] = quat_hemisphere(quat_normalize(quat_slerp(r0[j], r1[j], t)), r0[j]);
        }
    }
    return 0;
}

/* ================================================================ retargeting */

/* Offsets and End Sites shorter than this (in skeleton units) have no direction. */
#define MIN_BONE 1e-6
/* Directions whose cross products with the first stay below this (about 6
 * degrees) are treated as collinear: they fix no twist. */
#define COLLINEAR_SIN 0.1
/* The source rest pose counts as standing when its root is at least this
 * fraction of the mapped joints' extent above its lowest mapped joint. */
#define STANDING_MIN_LEG 0.25
/* Foot joints: mapped joints within this fraction of the leg length above the
 * lowest mapped joint in the source rest pose. */
#define FOOT_ZONE 0.25

typedef struct {
    int dst_of[SKEL_MAX_JOINTS]; /* source joint -> mapped target joint, -1 */
    int src_of[SKEL_MAX_JOINTS]; /* target joint -> mapped source joint, -1 */
    int line_of[SKEL_MAX_JOINTS]; /* target joint -> map line, 0 */
    quat align[SKEL_MAX_JOINTS];  /* target joint: A_j */
    quat ref_local[SKEL_MAX_JOINTS]; /* target joint: local rotation in the reference pose */
    int is_foot[SKEL_MAX_JOINTS]; /* source joint is a foot joint */
    int hinge_line[SKEL_MAX_JOINTS]; /* target joint: its hinge declaration's line, 0 */
    int roll_to[SKEL_MAX_JOINTS];    /* target joint: the hinge whose bone carries its roll, -1 */
    int pelvis;                   /* target joint mapped from the source root */
    double scale;                 /* target units per source unit for the root path */
    double dst_clearance;         /* target foot joints' lowest height in the reference frame */
} retarget_plan;

static int is_target_foot(const retarget_plan *p, int t) { return p->src_of[t] >= 0 && p->is_foot[p->src_of[t]]; }

/* Nearest mapped proper ancestor of joint j, or -1. */
static int mapped_ancestor(const skeleton *s, const int *mapped, int j)
{
    for (int a = s->joints[j].parent; a >= 0; a = s->joints[a].parent)
        if (mapped[a] >= 0) return a;
    return -1;
}

/* The one child of target joint j with a bone (-1 when none or several), and
 * j's bone direction in its local frame (to that child, else to its End Site). */
static int bone_of(const skeleton *s, int j, vec3 *axis)
{
    int child = -1, n = 0;
    for (int c = j + 1; c < s->njoints; c++)
        if (s->joints[c].parent == j && vec3_len(s->joints[c].offset) >= MIN_BONE) {
            child = c;
            n++;
        }
    if (n > 1) return -2;
    if (n == 1) *axis = vec3_norm(s->joints[child].offset);
    else if (s->joints[j].has_end_site && vec3_len(s->joints[j].end_site) >= MIN_BONE)
        *axis = vec3_norm(s->joints[j].end_site);
    else
        return -2;
    return child;
}

/* Resolves names and checks that the two mapped sub-hierarchies agree. */
static int resolve_map(const skeleton *src, const skeleton *dst, const joint_map *map, retarget_plan *p,
                       diag_sink *d)
{
    for (int j = 0; j < SKEL_MAX_JOINTS; j++) p->dst_of[j] = p->src_of[j] = -1;
    for (int i = 0; i < map->count; i++) {
        int s = skel_find(src, map->src[i]), t = skel_find(dst, map->dst[i]);
        if (s < 0) return diag_error(d, map->name, map->line[i], 0, "'%s' is not a joint of the source skeleton",
                                     map->src[i]);
        if (t < 0) return diag_error(d, map->name, map->line[i], 0, "'%s' is not a joint of the target skeleton",
                                     map->dst[i]);
        if (p->dst_of[s] >= 0 || p->src_of[t] >= 0)
            return diag_error(d, map->name, map->line[i], 0, "'%s' or '%s' is mapped twice", map->src[i],
                              map->dst[i]);
        p->dst_of[s] = t;
        p->src_of[t] = s;
        p->line_of[t] = map->line[i];
    }
    if (p->dst_of[0] < 0)
        return diag_error(d, map->name, 0, 0, "the source root '%s' is not mapped (it carries the translation)",
                          src->joints[0].name);
    p->pelvis = p->dst_of[0];
    for (int i = 0; i < map->nhinges; i++) {
        int t = skel_find(dst, map->hinge[i]), above = t >= 0 ? dst->joints[t].parent : -1;
        vec3 axis;
        if (t < 0)
            return diag_error(d, map->name, map->hinge_line[i], 0, "hinge '%s' is not a joint of the target skeleton",
                              map->hinge[i]);
        if (p->src_of[t] < 0 || above < 0 || p->src_of[above] < 0 || bone_of(dst, above, &axis) != t)
            return diag_error(d, map->name, map->hinge_line[i], 0,
                              "hinge '%s' needs to be mapped, below a mapped joint whose bone ends at it alone",
                              map->hinge[i]);
        p->hinge_line[t] = map->hinge_line[i];
    }
    for (int t = 0; t < dst->njoints; t++) {
        int s = p->src_of[t];
        if (s < 0) continue;
        int ta = mapped_ancestor(dst, p->src_of, t), sa = mapped_ancestor(src, p->dst_of, s);
        if ((ta >= 0 ? p->src_of[ta] : -1) != sa)
            return diag_error(d, map->name, p->line_of[t], 0,
                              "'%s %s' does not follow the hierarchies: the nearest mapped joint above '%s' is "
                              "'%s', above '%s' it is '%s'",
                              src->joints[s].name, dst->joints[t].name, src->joints[s].name,
                              sa >= 0 ? src->joints[sa].name : "(none)", dst->joints[t].name,
                              ta >= 0 ? dst->joints[ta].name : "(none)");
    }
    return 0;
}

/* ---- best rotation between direction sets (Horn 1987, unit quaternions) */

/* Eigenvector of the largest eigenvalue of a symmetric 4x4 matrix (cyclic Jacobi). */
static void sym4_top_eigenvector(double a[4][4], double out[4])
{
    double v[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 64; sweep++) {
        double off = 0, diag = 0;
        for (int p = 0; p < 4; p++) {
            diag += fabs(a[p][p]);
            for (int q = p + 1; q < 4; q++) off += fabs(a[p][q]);
        }
        if (off <= 1e-15 * diag || off == 0) break;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++) {
                if (a[p][q] == 0) continue;
                double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 4; k++) {
                    double kp = a[k][p], kq = a[k][q];
                    a[k][p] = c * kp - s * kq;
                    a[k][q] = s * kp + c * kq;
                }
                for (int k = 0; k < 4; k++) {
                    double pk = a[p][k], qk = a[q][k];
                    a[p][k] = c * pk - s * qk;
                    a[q][k] = s * pk + c * qk;
                }
                for (int k = 0; k < 4; k++) {
                    double kp = v[k][p], kq = v[k][q];
                    v[k][p] = c * kp - s * kq;
                    v[k][q] = s * kp + c * kq;
                }
            }
    }
    int best = 0;
    for (int i = 1; i < 4; i++)
        if (a[i][i] > a[best][best]) best = i;
    for (int k = 0; k < 4; k++) out[k] = v[k][best];
}

static int collinear(const vec3 *u, int n)
{
    for (int i = 1; i < n; i++)
        if (vec3_len(vec3_cross(u[0], u[i])) > COLLINEAR_SIN) return 0;
    return 1;
}

/* The rotation R minimising sum |R a_i - b_i|^2 over unit directions; when
 * either set is collinear only a swing is defined: the shortest rotation
 * between the sums (which keeps the twist about the bone). */
static quat best_rotation(const vec3 *a, const vec3 *b, int n)
{
    if (collinear(a, n) || collinear(b, n)) {
        vec3 sa = vec3_zero(), sb = vec3_zero();
        for (int i = 0; i < n; i++) {
            sa = vec3_add(sa, a[i]);
            sb = vec3_add(sb, b[i]);
        }
        if (vec3_len(sa) < 1e-9 || vec3_len(sb) < 1e-9) return quat_between(a[0], b[0]);
        return quat_between(sa, sb);
    }
    double s[3][3] = {{0}};
    for (int i = 0; i < n; i++)
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) s[r][c] += vec3_get(a[i], r) * vec3_get(b[i], c);
    double xx = s[0][0], xy = s[0][1], xz = s[0][2], yx = s[1][0], yy = s[1][1], yz = s[1][2];
    double zx = s[2][0], zy = s[2][1], zz = s[2][2];
    double k[4][4] = {{xx + yy + zz, yz - zy, zx - xz, xy - yx},
                      {yz - zy, xx - yy - zz, xy + yx, zx + xz},
                      {zx - xz, xy + yx, -xx + yy - zz, yz + zy},
                      {xy - yx, zx + xz, yz + zy, -xx - yy + zz}};
    double q[4];
    sym4_top_eigenvector(k, q);
    return quat_normalize(quat_make(q[0], q[1], q[2], q[3]));
}

/* ---- reference poses */

static void rest_pose(const skeleton *s, vec3 *trans, quat *rot)
{
    for (int j = 0; j < s->njoints; j++) {
        trans[j] = s->joints[j].offset;
        rot[j] = quat_identity();
    }
}

/* Foot joints, leg length and the standing check, from the source rest pose. */
static int measure_source(const skeleton *src, retarget_plan *p, const vec3 *pos, double *leg, const char *map_name,
                          diag_sink *d)
{
    double lowest = pos[0].y, extent = 0;
    for (int j = 0; j < src->njoints; j++) {
        if (p->dst_of[j] < 0) continue;
        if (pos[j].y < lowest) lowest = pos[j].y;
        double r = vec3_dist(pos[j], pos[0]);
        if (r > extent) extent = r;
    }
    *leg = pos[0].y - lowest;
    if (!(*leg > STANDING_MIN_LEG * extent) || !(*leg > 0))
        return diag_error(d, map_name, 0, 0,
                          "the source rest pose is not a standing pose (root '%s' %.3g units above its lowest "
                          "mapped joint, mapped joints reach %.3g units from it): retargeting needs a source "
                          "whose rest pose stands (ASF, T-pose BVH)",
                          src->joints[0].name, *leg, extent);
    for (int j = 0; j < src->njoints; j++)
        p->is_foot[j] = p->dst_of[j] >= 0 && pos[j].y <= lowest + FOOT_ZONE * *leg;
    return 0;
}

/* Unit directions from target joint t to its nearest mapped descendants below
 * `from` (a: target, current pose; b: source rest pose; via: the target
 * joint), appended at n.  A zero-length link on either side (CMU's
 * zero-offset joints) has no direction: it is looked through to the mapped
 * joints below it. */
static int collect_directions(const skeleton *dst, const vec3 *pos, const vec3 *src_pos, const retarget_plan *p,
                              int t, int from, vec3 *a, vec3 *b, int *via, int n)
{
    for (int k = from + 1; k < dst->njoints; k++) {
        if (p->src_of[k] < 0 || mapped_ancestor(dst, p->src_of, k) != from) continue;
        vec3 va = vec3_sub(pos[k], pos[t]), vb = vec3_sub(src_pos[p->src_of[k]], src_pos[p->src_of[t]]);
        if (vec3_len(va) < MIN_BONE || vec3_len(vb) < MIN_BONE) {
            n = collect_directions(dst, pos, src_pos, p, t, k, a, b, via, n);
            continue;
        }
        a[n] = vec3_norm(va);
        b[n] = vec3_norm(vb);
        via[n++] = k;
    }
    return n;
}

/* Re-poses the target (local rotations rot, from its reference frame) to match
 * the source rest pose (src_pos/src_rot), top-down.  A branching joint whose
 * branches leave in one direction (ASF: neck and clavicles all start at the
 * thorax's end) is aligned with the directions one level further down. */
static void align_target(const skeleton *src, const vec3 *src_pos, const quat *src_rot, const skeleton *dst,
                         const vec3 *trans, quat *rot, const retarget_plan *p)
{
    vec3 pos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    vec3 a[SKEL_MAX_JOINTS + 1], b[SKEL_MAX_JOINTS + 1];
    int via[SKEL_MAX_JOINTS + 1];
    for (int t = 0; t < dst->njoints; t++) {
        int s = p->src_of[t];
        if (s < 0) continue;
        fk_pose(dst, trans, rot, pos, grot);
        int n = collect_directions(dst, pos, src_pos, p, t, t, a, b, via, 0);
        for (int level = 0; n >= 2 && (collinear(a, n) || collinear(b, n));) {
            int end = n;
            for (int i = level; i < end; i++) n = collect_directions(dst, pos, src_pos, p, t, via[i], a, b, via, n);
            if (n == end) break;
            level = end;
        }
        const skel_joint *jt = &dst->joints[t], *js = &src->joints[s];
        if (jt->has_end_site && js->has_end_site && vec3_len(jt->end_site) >= MIN_BONE &&
            vec3_len(js->end_site) >= MIN_BONE) {
            a[n] = vec3_norm(quat_rotate(grot[t], jt->end_site));
            b[n++] = vec3_norm(quat_rotate(src_rot[s], js->end_site));
        }
        if (n == 0) continue;
        quat g = quat_mul(best_rotation(a, b, n), grot[t]);
        int parent = jt->parent;
        rot[t] = quat_normalize(parent >= 0 ? quat_mul(quat_conj(grot[parent]), g) : g);
    }
}

static int build_plan(const skeleton *src, const skeleton *dst, const motion *dst_ref, const joint_map *map,
                      retarget_plan *p, diag_sink *d)
{
    if (resolve_map(src, dst, map, p, d)) return -1;

    vec3 src_trans[SKEL_MAX_JOINTS], src_pos[SKEL_MAX_JOINTS];
    quat src_lrot[SKEL_MAX_JOINTS], src_rot[SKEL_MAX_JOINTS];
    rest_pose(src, src_trans, src_lrot);
    fk_pose(src, src_trans, src_lrot, src_pos, src_rot);
    double src_leg;
    if (measure_source(src, p, src_pos, &src_leg, map->name, d)) return -1;

    vec3 trans[SKEL_MAX_JOINTS], pos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    rest_pose(dst, trans, p->ref_local);
    p->dst_clearance = 0;
    if (dst_ref) {
        memcpy(p->ref_local, motion_rot(dst_ref, 0), (size_t)dst->njoints * sizeof *p->ref_local);
        /* the frame's own translations stand it on its floor; the lowest
         * mapped joint is a foot joint, so there is one */
        fk_pose(dst, motion_trans(dst_ref, 0), p->ref_local, pos, NULL);
        p->dst_clearance = INFINITY;
        for (int t = 0; t < dst->njoints; t++)
            if (is_target_foot(p, t)) p->dst_clearance = fmin(p->dst_clearance, pos[t].y);
    }
    align_target(src, src_pos, src_rot, dst, trans, p->ref_local, p);

    fk_pose(dst, trans, p->ref_local, pos, grot);
    double lowest = pos[p->pelvis].y;
    for (int t = 0; t < dst->njoints; t++) {
        int s = p->src_of[t];
        if (s < 0) continue;
        p->align[t] = quat_normalize(quat_mul(quat_conj(src_rot[s]), grot[t]));
        if (is_target_foot(p, t) && pos[t].y < lowest) lowest = pos[t].y;
    }
    double dst_leg = pos[p->pelvis].y - lowest;
    if (!(dst_leg > 0))
        return diag_error(d, map->name, p->line_of[p->pelvis], 0,
                          "the target's foot joints are not below '%s' once posed like the source",
                          dst->joints[p->pelvis].name);
    p->scale = dst_leg / src_leg;
    return 0;
}

/* ---- limb rolls
 *
 * Rest poses fix the bones' directions but not their roll about themselves: a
 * T-pose's straight arm does not say which way its elbow bends.  Global
 * rotation transfer keeps the source's roll, so where the two skeletons' rest
 * rolls differ the target's elbow bends about a wrong axis of its upper arm
 * (tens of degrees out of the hinge plane, while every joint position is
 * right).  The roll is therefore taken from the motion: the source's hinge
 * axis is the principal axis of the hinge joint's rotations over the clip, the
 * target's is the bend of its reference frame, and the limb from the bone
 * above the hinge down is rolled about its own bones (which moves no joint)
 * until the two axes agree.  Then, frame by frame, the roll of the limb's end
 * (hand) about the bone it hangs from moves into that bone: a forearm turns,
 * a wrist does not (ASF keeps the forearm's turn in the wrist). */
#define HINGE_MIN_BEND (10 * GEOM_DEG)  /* a reference limb bent less shows no hinge plane */
#define HINGE_MIN_SWEEP (20 * GEOM_DEG) /* a source hinge bending less shows no axis */
#define HINGE_MIN_SHARE 0.8             /* of the hinge's rotation energy about its principal axis */
#define HINGE_MIN_OFF_BONE 0.3          /* sine between a hinge axis and the bone it turns about */

/* The source hinge's axis in the frame of the bone above it: the principal
 * axis of its rotations from the rest pose over the clip, signed the way it
 * mostly bends.  0 when the clip shows no clear hinge. */
static int source_hinge_axis(const skeleton *src, const motion *m, const quat *rest_rot, int above, int hinge,
                             vec3 *axis)
{
    double cov[4][4] = {{0}}, sweep = 0;
    vec3 sum = vec3_zero();
    vec3 pos[SKEL_MAX_JOINTS];
    quat rot[SKEL_MAX_JOINTS];
    quat rest = quat_mul(quat_conj(rest_rot[above]), rest_rot[hinge]);
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(src, m, f, pos, rot);
        quat rel = quat_mul(quat_mul(quat_conj(rot[above]), rot[hinge]), quat_conj(rest));
        vec3 v = vec3_scale(quat_log(rel), 2.0);
        sweep = fmax(sweep, vec3_len(v));
        sum = vec3_add(sum, v);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) cov[r][c] += vec3_get(v, r) * vec3_get(v, c);
    }
    double trace = cov[0][0] + cov[1][1] + cov[2][2];
    if (sweep < HINGE_MIN_SWEEP || !(trace > 0)) return 0;
    double work[4][4], e[4];
    memcpy(work, cov, sizeof work);
    sym4_top_eigenvector(work, e); /* diagonalises work in place */
    vec3 a = vec3_norm(vec3_make(e[0], e[1], e[2]));
    double along = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) along += vec3_get(a, r) * cov[r][c] * vec3_get(a, c);
    if (along < HINGE_MIN_SHARE * trace) return 0;
    *axis = vec3_dot(sum, a) < 0 ? vec3_scale(a, -1) : a;
    return 1;
}
static int mapped_below(const skeleton *s, const retarget_plan *p, int j)
{
    for (int k = j + 1; k < s->njoints; k++)
        if (p->src_of[k] >= 0)
            for (int a = s->joints[k].parent; a >= 0; a = s->joints[a].parent)
                if (a == j) return 1;
    return 0;
}

/* A limb end's roll about the bone it hangs from (its offset, in its
 * parent's frame), relative to the reference, in its local rotation rot. */
static vec3 end_axis(const skeleton *dst, int h) { return vec3_norm(dst->joints[h].offset); }

static quat end_roll(const skeleton *dst, const retarget_plan *p, int h, quat rot)
{
    return quat_twist(quat_mul(rot, quat_conj(p->ref_local[h])), end_axis(dst, h));
}

/* Turns limb end h with the bone it hangs from by angle (its alignment). */
static void turn_end(const skeleton *dst, retarget_plan *p, int h, double angle)
{
    vec3 along = quat_rotate(quat_conj(p->ref_local[h]), end_axis(dst, h));
    p->align[h] = quat_normalize(quat_mul(p->align[h], quat_from_axis_angle(along, angle)));
}

/* Rolls every hinge limb of the target so that its hinge axis is the source's
 * (see above) and records the limb ends that pass their roll up. */
static void align_limb_rolls(const skeleton *src, const motion *m, const skeleton *dst, const motion *dst_ref,
                             retarget_plan *p)
{
    vec3 trans[SKEL_MAX_JOINTS], pos[SKEL_MAX_JOINTS], ref_pos[SKEL_MAX_JOINTS];
    quat local[SKEL_MAX_JOINTS], src_rest[SKEL_MAX_JOINTS], ref_rot[SKEL_MAX_JOINTS];
    rest_pose(src, trans, local);
    fk_pose(src, trans, local, pos, src_rest);
    /* the target's own reference frame shows its bends */
    rest_pose(dst, trans, local);
    if (dst_ref) memcpy(local, motion_rot(dst_ref, 0), (size_t)dst->njoints * sizeof *local);
    fk_pose(dst, trans, local, ref_pos, ref_rot);
    for (int j = 0; j < SKEL_MAX_JOINTS; j++) p->roll_to[j] = -1;
    for (int t = 0; t < dst->njoints; t++) {
        if (!p->hinge_line[t]) continue;
        int above = dst->joints[t].parent;
        vec3 b, bt;
        bone_of(dst, above, &b);
        int end = bone_of(dst, t, &bt);
        if (end == -2) continue;
        if (end >= 0 && p->src_of[end] >= 0 && !mapped_below(dst, p, end)) p->roll_to[end] = t;
        vec3 hs;
        if (!source_hinge_axis(src, m, src_rest, p->src_of[above], p->src_of[t], &hs)) continue;
        vec3 up = vec3_norm(vec3_sub(ref_pos[t], ref_pos[above])), down = quat_rotate(ref_rot[t], bt);
        vec3 bend = vec3_cross(up, down);
        if (atan2(vec3_len(bend), vec3_dot(up, down)) < HINGE_MIN_BEND) continue;
        vec3 ht = quat_rotate(quat_conj(ref_rot[above]), vec3_norm(bend));
        vec3 x = quat_rotate(quat_conj(p->align[above]), hs);
        ht = vec3_sub(ht, vec3_scale(b, vec3_dot(ht, b)));
        x = vec3_sub(x, vec3_scale(b, vec3_dot(x, b)));
        if (vec3_len(ht) < HINGE_MIN_OFF_BONE || vec3_len(x) < HINGE_MIN_OFF_BONE) continue;
        double roll = atan2(vec3_dot(b, vec3_cross(ht, x)), vec3_dot(ht, x));
        /* the bone above the hinge and the hinge's bone roll about themselves;
         * a limb end hanging from it (a hand) turns with it */
        p->align[above] = quat_normalize(quat_mul(p->align[above], quat_from_axis_angle(b, roll)));
        p->align[t] = quat_normalize(quat_mul(p->align[t], quat_from_axis_angle(bt, roll)));
        if (end >= 0 && p->roll_to[end] == t) turn_end(dst, p, end, roll);
    }
}

/* One frame; the pelvis follows the scaled source root, the floor comes later. */
static void retarget_frame(const skeleton *src, const motion *m, int f, const skeleton *dst, const retarget_plan *p,
                           motion *out)
{
    vec3 spos[SKEL_MAX_JOINTS], pos[SKEL_MAX_JOINTS];
    quat srot[SKEL_MAX_JOINTS], grot[SKEL_MAX_JOINTS];
    fk_frame(src, m, f, spos, srot);
    vec3 *trans = motion_trans(out, f);
    quat *rot = motion_rot(out, f);
    const quat *prev = f > 0 ? motion_rot(out, f - 1) : p->ref_local;
    for (int t = 0; t < dst->njoints; t++) {
        const skel_joint *jt = &dst->joints[t];
        int parent = jt->parent, s = p->src_of[t];
        quat gp = parent >= 0 ? grot[parent] : quat_identity();
        vec3 pp = parent >= 0 ? pos[parent] : vec3_zero();
        quat local = s >= 0 ? quat_normalize(quat_mul(quat_conj(gp), quat_mul(srot[s], p->align[t])))
                            : p->ref_local[t];
        rot[t] = quat_hemisphere(local, prev[t]);
        grot[t] = quat_mul(gp, rot[t]);
        trans[t] = jt->offset;
        if (t == p->pelvis) {
            trans[t] = quat_rotate(quat_conj(gp), vec3_sub(vec3_scale(spos[0], p->scale), pp));
        }
        pos[t] = vec3_add(pp, quat_rotate(gp, trans[t]));
    }
}

/* Limb ends pass their roll up into the hinge's bone (no joint moves); prev:
 * the frame before's local rotations (hemispheres). */
static void pass_rolls(const skeleton *dst, const retarget_plan *p, const quat *prev, quat *rot)
{
    for (int h = 0; h < dst->njoints; h++) {
        int t = p->roll_to[h];
        if (t < 0) continue;
        quat roll = end_roll(dst, p, h, rot[h]);
        rot[t] = quat_hemisphere(quat_normalize(quat_mul(rot[t], roll)), prev[t]);
        rot[h] = quat_hemisphere(quat_normalize(quat_mul(quat_conj(roll), rot[h])), prev[h]);
    }
}

/* A limb end's roll in the source's first frame (a standing start) is the two
 * skeletons' conventions, not a turn of the forearm: it is taken into the end's
 * alignment, so only the roll the clip adds moves into the forearm. */
static int cancel_start_roll(const skeleton *src, const motion *m, const skeleton *dst, retarget_plan *p)
{
    if (m->nframes < 1) return 0;
    motion first;
    if (motion_init(&first, 1, dst->njoints, m->fps)) return -1;
    retarget_frame(src, m, 0, dst, p, &first);
    for (int h = 0; h < dst->njoints; h++)
        if (p->roll_to[h] >= 0)
            turn_end(dst, p, h, -quat_twist_angle(end_roll(dst, p, h, motion_rot(&first, 0)[h]), end_axis(dst, h)));
    motion_free(&first);
    return 0;
}

/* Shifts the pelvis path vertically so that the target's lowest foot point over
 * the clip sits at the reference clearance.  The pelvis' ancestors are unmapped
 * (the map follows the hierarchies), so its parent's frame never changes. */
static void put_on_floor(const skeleton *dst, const retarget_plan *p, motion *out)
{
    vec3 pos[SKEL_MAX_JOINTS];
    quat grot[SKEL_MAX_JOINTS];
    double lowest = INFINITY;
    for (int f = 0; f < out->nframes; f++) {
        fk_frame(dst, out, f, pos, grot);
        for (int t = 0; t < dst->njoints; t++)
            if (is_target_foot(p, t) && pos[t].y < lowest) lowest = pos[t].y;
    }
    if (out->nframes == 0) return;
    int parent = dst->joints[p->pelvis].parent;
    vec3 lift = vec3_make(0, p->dst_clearance - lowest, 0);
    if (parent >= 0) lift = quat_rotate(quat_conj(grot[parent]), lift);
    for (int f = 0; f < out->nframes; f++) {
        vec3 *tr = &motion_trans(out, f)[p->pelvis];
        *tr = vec3_add(*tr, lift);
    }
}

int retarget_motion_ref(const skeleton *src_skel, const motion *src, const skeleton *dst_skel,
                        const motion *dst_ref, const joint_map *map, motion *out, diag_sink *d)
{
    memset(out, 0, sizeof *out);
    const char *name = map->name;
    if (src->njoints != src_skel->njoints)
        return diag_error(d, name, 0, 0, "source motion has %d joints, its skeleton %d", src->njoints,
                          src_skel->njoints);
    if (dst_ref && (dst_ref->njoints != dst_skel->njoints || dst_ref->nframes < 1))
        return diag_error(d, name, 0, 0, "the target reference motion needs %d joints and a frame, it has %d "
                          "joints and %d frames", dst_skel->njoints, dst_ref->njoints, dst_ref->nframes);
    retarget_plan *p = calloc(1, sizeof *p);
    if (!p) return diag_error(d, name, 0, 0, "out of memory");
    int rc = build_plan(src_skel, dst_skel, dst_ref, map, p, d);
    if (rc == 0) align_limb_rolls(src_skel, src, dst_skel, dst_ref, p);
    if (rc == 0 && cancel_start_roll(src_skel, src, dst_skel, p))
        rc = diag_error(d, name, 0, 0, "out of memory");
    if (rc == 0 && motion_init(out, src->nframes, dst_skel->njoints, src->fps)) {
        rc = diag_error(d, name, 0, 0, "out of memory for %d frames", src->nframes);
    }
    if (rc == 0) {
        for (int f = 0; f < src->nframes; f++) {
            retarget_frame(src_skel, src, f, dst_skel, p, out);
            pass_rolls(dst_skel, p, f > 0 ? motion_rot(out, f - 1) : p->ref_local, motion_rot(out, f));
        }
        put_on_floor(dst_skel, p, out);
    }
    free(p);
    return rc;
}

int retarget_motion(const skeleton *src_skel, const motion *src, const skeleton *dst_skel,
                    const joint_map *map, motion *out, diag_sink *d)
{
    return retarget_motion_ref(src_skel, src, dst_skel, NULL, map, out, d);
}
