/* bvh.c — BVH reader and writer.
 *
 * Reader: a small tokenizer for the hierarchy, then a line-at-a-time frame
 * loop.  The frame loop is the hot path (hundreds of MB of numbers): values are
 * read by an inline decimal scanner into a row buffer, and precomputed
 * per-joint slots say which row entries are positions and angles.  Positions
 * of problems are computed only when one is reported.
 *
 * Writer: Euler angles are chosen frame to frame for continuity and numbers
 * are printed by an exact fixed-point formatter (same digits as printf %.6f). */
#include "runtime/core/bvh.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "runtime/core/fileio.h"

/* ================================================================ numbers */

static const double pow10_exact[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

static inline int is_digit(char c) { return (unsigned char)(c - '0') < 10; }

/* Reads a decimal number ([+-] digits [. digits] [e [+-] digits], digits on at
 * least one side of the point) starting at p.  Returns the first byte after it,
 * or NULL when p does not start with one.  The buffer must hold a byte that
 * cannot continue a number before its end (the frame loop guarantees a '\n').
 * Results are correctly rounded: mantissas of up to 19 digits with a power of
 * ten up to 22 are exact doubles combined by one rounded operation (Clinger's
 * fast path); anything else goes to strtod. */
static inline const char *scan_number(const char *p, double *out)
{
    const char *start = p;
    int neg = *p == '-';
    if (*p == '-' || *p == '+') p++;
    uint64_t mant = 0;
    int ndigits = 0, any = 0, dropped = 0;
    long long exp10 = 0;
    while (*p == '0') {
        p++;
        any = 1;
    }
    for (; is_digit(*p); p++, any = 1) {
        if (ndigits < 19) {
            mant = mant * 10 + (uint64_t)(*p - '0');
            ndigits++;
        } else {
            exp10++;
            dropped |= *p != '0';
        }
    }
    if (*p == '.') {
        p++;
        if (ndigits == 0)
            for (; *p == '0'; p++, any = 1) exp10--;
        for (; is_digit(*p); p++, any = 1) {
            if (ndigits < 19) {
                mant = mant * 10 + (uint64_t)(*p - '0');
                ndigits++;
                exp10--;
            } else {
                dropped |= *p != '0';
            }
        }
    }
    if (!any) return NULL;
    if (*p == 'e' || *p == 'E') {
        p++;
        int eneg = *p == '-';
        if (*p == '-' || *p == '+') p++;
        if (!is_digit(*p)) return NULL;
        long long e = 0;
        for (; is_digit(*p); p++)
            if (e < 100000000) e = e * 10 + (*p - '0');
        exp10 += eneg ? -e : e;
    }
    if (mant == 0) {
        *out = neg ? -0.0 : 0.0;
    } else if (!dropped && mant <= (UINT64_C(1) << 53) && exp10 >= -22 && exp10 <= 22) {
        double v = (double)mant;
        v = exp10 < 0 ? v / pow10_exact[-exp10] : v * pow10_exact[exp10];
        *out = neg ? -v : v;
    } else {
        *out = strtod(start, NULL); /* same syntax, stops at the same byte */
    }
    return p;
}

static inline int is_value_end(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/* ================================================================ reader */

typedef struct {
    const char *s;
    size_t len; /* 0 at end of file */
} token;

typedef struct {
    const char *file;
    const char *text, *end, *p;
    diag_sink *d;
    skel_joint *joints; /* SKEL_MAX_JOINTS entries while parsing */
    int njoints;
} parser;

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

static void position_of(const parser *ps, const char *pos, int *line, int *col, const char **line_start)
{
    const char *ls = ps->text, *nl;
    int n = 1;
    while ((nl = memchr(ls, '\n', (size_t)(pos - ls))) != NULL) {
        ls = nl + 1;
        n++;
    }
    *line = n;
    *col = (int)(pos - ls) + 1;
    *line_start = ls;
}

static int error_at(const parser *ps, const char *pos, size_t span, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int error_at(const parser *ps, const char *pos, size_t span, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int line, col;
    const char *ls;
    position_of(ps, pos, &line, &col, &ls);
    diag_error(ps->d, ps->file, line, col, "%s", msg);
    const char *le = memchr(ls, '\n', (size_t)(ps->end - ls));
    size_t n = (size_t)((le ? le : ps->end) - ls);
    if (n && ls[n - 1] == '\r') n--;
    if (n <= 256) diag_attach_source(ps->d, ls, n, (int)(span ? span : 1));
    return -1;
}

/* A token quoted for a message ("'abc'", shortened), or "end of file". */
static const char *describe(token t, char *buf, size_t size)
{
    if (!t.len) return "end of file";
    if (t.len > 40)
        snprintf(buf, size, "'%.40s...'", t.s);
    else
        snprintf(buf, size, "'%.*s'", (int)t.len, t.s);
    return buf;
}

static int error_tok(const parser *ps, token t, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int error_tok(const parser *ps, token t, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return error_at(ps, t.s, t.len, "%s", msg);
}

static token next_token(parser *ps)
{
    const char *p = ps->p, *end = ps->end;
    while (p < end && is_space(*p)) p++;
    token t = {p, 0};
    if (p < end) {
        if (*p == '{' || *p == '}') {
            t.len = 1;
        } else {
            const char *q = p;
            while (q < end && !is_space(*q) && *q != '{' && *q != '}') q++;
            t.len = (size_t)(q - p);
        }
    }
    ps->p = p + t.len;
    return t;
}

static int tok_is(token t, const char *word) { return t.len == strlen(word) && memcmp(t.s, word, t.len) == 0; }

static int looks_nonfinite(const char *s, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        if (s[i] == '#') return 1; /* MSVC's 1.#INF, -1.#IND */
        if (i + 3 <= len && (strncasecmp(s + i, "nan", 3) == 0 || strncasecmp(s + i, "inf", 3) == 0)) return 1;
    }
    return 0;
}

/* Reports why the token at s (up to the next value separator) is not a usable
 * number; context names where it stood ("OFFSET", "frame 3 of 10"). */
static int number_error(const parser *ps, const char *s, size_t len, const char *context)
{
    char quoted[64], copy[256];
    token t = {s, len};
    describe(t, quoted, sizeof quoted);
    if (!len) return error_tok(ps, t, "%s: expected a number, found end of file", context);
    if (len >= sizeof copy) return error_tok(ps, t, "%s: number %s is too long", context, quoted);
    memcpy(copy, s, len);
    copy[len] = 0;
    double v;
    const char *e = scan_number(copy, &v);
    if (e == copy + len) return error_tok(ps, t, "%s: value %s is out of range", context, quoted);
    if (looks_nonfinite(s, len)) return error_tok(ps, t, "%s: value %s is not finite", context, quoted);
    if (is_digit(*s) || *s == '-' || *s == '+' || *s == '.')
        return error_tok(ps, t, "%s: malformed number %s", context, quoted);
    return error_tok(ps, t, "%s: expected a number, found %s", context, quoted);
}

/* A token of the hierarchy or header that must be a finite number. */
static int token_number(const parser *ps, token t, const char *context, double *out)
{
    char copy[256];
    if (t.len && t.len < sizeof copy) {
        memcpy(copy, t.s, t.len);
        copy[t.len] = 0;
        const char *e = scan_number(copy, out);
        if (e == copy + t.len && isfinite(*out)) return 0;
    }
    return number_error(ps, t.s, t.len, context);
}

static int header_number(parser *ps, const char *context, double *out)
{
    return token_number(ps, next_token(ps), context, out);
}

static const char *const channel_names[6] = {"Xposition", "Yposition", "Zposition",
                                             "Xrotation", "Yrotation", "Zrotation"};

static int channel_of(token t)
{
    for (int c = 0; c < 6; c++)
        if (tok_is(t, channel_names[c])) return c;
    return -1;
}

static int is_structure(token t)
{
    static const char *const words[] = {"{", "}", "ROOT", "JOINT", "End", "OFFSET", "CHANNELS", "MOTION"};
    if (!t.len) return 1;
    for (size_t i = 0; i < sizeof words / sizeof words[0]; i++)
        if (tok_is(t, words[i])) return 1;
    return 0;
}

static int parse_channels(parser *ps, skel_joint *j)
{
    char buf[64];
    token t = next_token(ps);
    if (t.len != 1 || t.s[0] < '0' || t.s[0] > '6')
        return error_tok(ps, t, "CHANNELS: expected a channel count from 0 to 6, found %s", describe(t, buf, sizeof buf));
    int n = t.s[0] - '0';
    for (int i = 0; i < n; i++) {
        t = next_token(ps);
        int c = channel_of(t);
        if (c < 0) {
            if (is_structure(t))
                return error_tok(ps, t, "CHANNELS: expected %d channel names, found %d before %s", n, i,
                                 describe(t, buf, sizeof buf));
            return error_tok(ps, t, "unknown channel %s", describe(t, buf, sizeof buf));
        }
        for (int k = 0; k < i; k++)
            if (j->channels[k] == c) return error_tok(ps, t, "duplicate channel %s in joint '%s'",
                                                      describe(t, buf, sizeof buf), j->name);
        j->channels[i] = (unsigned char)c;
    }
    j->nchannels = n;
    return 0;
}

/* The joint name: the rest of the line after ROOT/JOINT, up to a brace. */
static int parse_name(parser *ps, token keyword, char name[SKEL_NAME_MAX])
{
    const char *p = ps->p, *end = ps->end;
    while (p < end && (*p == ' ' || *p == '\t')) p++;
    const char *start = p;
    while (p < end && *p != '\n' && *p != '{' && *p != '}') p++;
    const char *stop = p;
    while (stop > start && is_space(stop[-1])) stop--;
    size_t len = (size_t)(stop - start);
    if (!len) return error_at(ps, start, 1, "expected a joint name after '%.*s'", (int)keyword.len, keyword.s);
    if (len >= SKEL_NAME_MAX)
        return error_at(ps, start, len, "joint name is longer than %d characters", SKEL_NAME_MAX - 1);
    for (size_t i = 0; i < len; i++)
        if ((unsigned char)start[i] < 0x20 && start[i] != '\t')
            return error_at(ps, start + i, 1, "control character in joint name");
    memcpy(name, start, len);
    name[len] = 0;
    for (int i = 0; i < ps->njoints; i++)
        if (strcmp(ps->joints[i].name, name) == 0)
            return error_at(ps, start, len, "duplicate joint name '%s'", name);
    ps->p = p;
    return 0;
}

static int parse_end_site(parser *ps, skel_joint *j, token end_kw)
{
    char buf[64];
    token t = next_token(ps);
    if (!tok_is(t, "Site")) return error_tok(ps, t, "expected 'Site' after 'End', found %s", describe(t, buf, sizeof buf));
    if (j->has_end_site) return error_tok(ps, end_kw, "joint '%s' has more than one End Site", j->name);
    t = next_token(ps);
    if (!tok_is(t, "{")) return error_tok(ps, t, "expected '{' after 'End Site', found %s", describe(t, buf, sizeof buf));
    t = next_token(ps);
    if (!tok_is(t, "OFFSET"))
        return error_tok(ps, t, "expected 'OFFSET' in the End Site of '%s', found %s", j->name,
                         describe(t, buf, sizeof buf));
    double v[3];
    for (int i = 0; i < 3; i++)
        if (header_number(ps, "OFFSET", &v[i])) return -1;
    t = next_token(ps);
    if (!tok_is(t, "}"))
        return error_tok(ps, t, "expected '}' to close the End Site of '%s', found %s", j->name,
                         describe(t, buf, sizeof buf));
    j->has_end_site = 1;
    j->end_site = vec3_make(v[0], v[1], v[2]);
    return 0;
}

/* keyword is the ROOT or JOINT token; depth counts the root as 1. */
static int parse_joint(parser *ps, token keyword, int parent, int depth)
{
    char buf[64];
    if (ps->njoints == SKEL_MAX_JOINTS) return error_tok(ps, keyword, "more than %d joints", SKEL_MAX_JOINTS);
    if (depth > SKEL_MAX_DEPTH) return error_tok(ps, keyword, "joints nested more than %d deep", SKEL_MAX_DEPTH);
    skel_joint *j = &ps->joints[ps->njoints];
    if (parse_name(ps, keyword, j->name)) return -1;
    int self = ps->njoints++;
    j->parent = parent;
    token open = next_token(ps);
    if (!tok_is(open, "{"))
        return error_tok(ps, open, "expected '{' after joint name '%s', found %s", j->name, describe(open, buf, sizeof buf));

    int has_offset = 0, has_channels = 0;
    token t = next_token(ps);
    for (;; t = next_token(ps)) {
        if (tok_is(t, "OFFSET")) {
            if (has_offset) return error_tok(ps, t, "duplicate OFFSET in joint '%s'", j->name);
            double v[3];
            for (int i = 0; i < 3; i++)
                if (header_number(ps, "OFFSET", &v[i])) return -1;
            j->offset = vec3_make(v[0], v[1], v[2]);
            has_offset = 1;
        } else if (tok_is(t, "CHANNELS")) {
            if (has_channels) return error_tok(ps, t, "duplicate CHANNELS in joint '%s'", j->name);
            if (parse_channels(ps, j)) return -1;
            has_channels = 1;
        } else {
            break;
        }
    }
    if (!has_offset)
        return error_tok(ps, t, "expected 'OFFSET' in joint '%s', found %s", j->name, describe(t, buf, sizeof buf));

    for (;; t = next_token(ps)) {
        if (tok_is(t, "}")) return 0;
        if (tok_is(t, "JOINT")) {
            if (parse_joint(ps, t, self, depth + 1)) return -1;
        } else if (tok_is(t, "End")) {
            if (parse_end_site(ps, j, t)) return -1;
        } else if (tok_is(t, "OFFSET") || tok_is(t, "CHANNELS")) {
            return error_tok(ps, t, "%.*s of joint '%s' must come before its children", (int)t.len, t.s, j->name);
        } else if (!t.len) {
            return error_tok(ps, t, "unexpected end of file inside joint '%s'", j->name);
        } else if (tok_is(t, "MOTION") || tok_is(t, "ROOT") || tok_is(t, "HIERARCHY")) {
            int line, col;
            const char *ls;
            position_of(ps, open.s, &line, &col, &ls);
            return error_tok(ps, t, "missing '}' to close joint '%s' (opened at line %d)", j->name, line);
        } else if (is_digit(t.s[0]) || t.s[0] == '-' || t.s[0] == '+' || t.s[0] == '.') {
            return error_tok(ps, t, "unexpected number %s in joint '%s'", describe(t, buf, sizeof buf), j->name);
        } else {
            return error_tok(ps, t, "unknown keyword %s", describe(t, buf, sizeof buf));
        }
    }
}

/* Where a joint's values sit in a frame's row of numbers. */
typedef struct {
    int pos[3];           /* row index of the x, y, z position, or -1 */
    int rot[3];           /* row index of the angle about axes[i] (order of application), or -1 */
    unsigned char axes[3];
    unsigned char has_pos, has_rot;
} joint_slots;

static void make_slots(const skeleton *s, joint_slots *slots)
{
    int k = 0;
    for (int j = 0; j < s->njoints; j++) {
        const skel_joint *jt = &s->joints[j];
        joint_slots *js = &slots[j];
        int by_axis[3] = {-1, -1, -1};
        js->pos[0] = js->pos[1] = js->pos[2] = -1;
        js->has_pos = js->has_rot = 0;
        for (int c = 0; c < jt->nchannels; c++, k++) {
            int ch = jt->channels[c];
            if (ch <= CHAN_ZPOS) {
                js->pos[ch] = k;
                js->has_pos = 1;
            } else {
                by_axis[ch - CHAN_XROT] = k;
                js->has_rot = 1;
            }
        }
        int axes[3];
        euler_axes(skel_rotation_order(jt), axes);
        for (int i = 0; i < 3; i++) {
            js->axes[i] = (unsigned char)axes[i];
            js->rot[i] = by_axis[axes[i]];
        }
    }
}

static inline quat axis_quat(int axis, double angle)
{
    double h = 0.5 * angle, s = sin(h);
    quat q = quat_make(cos(h), 0, 0, 0);
    if (axis == 0) q.x = s; else if (axis == 1) q.y = s; else q.z = s;
    return q;
}

static void row_to_pose(const skeleton *s, const joint_slots *slots, const double *row, vec3 *trans, quat *rot)
{
    for (int j = 0; j < s->njoints; j++) {
        const joint_slots *js = &slots[j];
        vec3 t = s->joints[j].offset;
        if (js->has_pos) {
            if (js->pos[0] >= 0) t.x = row[js->pos[0]];
            if (js->pos[1] >= 0) t.y = row[js->pos[1]];
            if (js->pos[2] >= 0) t.z = row[js->pos[2]];
        }
        quat q = quat_identity();
        if (js->has_rot)
            for (int i = 0; i < 3; i++)
                if (js->rot[i] >= 0) q = quat_mul(q, axis_quat(js->axes[i], row[js->rot[i]] * GEOM_DEG));
        trans[j] = t;
        rot[j] = q;
    }
}

/* Reads one frame line (it ends with '\n' inside the buffer) into row.
 * text_line is where the line starts in the text, for positions. */
static int parse_frame_line(const parser *ps, const char *line, const char *text_line, int frame, int nframes,
                            int nchan, double *row)
{
    const char *c = line;
    int k = 0;
    for (;;) {
        while (*c == ' ' || *c == '\t' || *c == '\r') c++;
        if (*c == '\n') break;
        if (k == nchan) {
            const char *extra = c;
            int n = k;
            while (*c != '\n') {
                n++;
                while (!is_value_end(*c)) c++;
                while (*c == ' ' || *c == '\t' || *c == '\r') c++;
            }
            const char *te = extra;
            while (!is_value_end(*te)) te++;
            return error_at(ps, text_line + (extra - line), (size_t)(te - extra),
                            "frame %d of %d: expected %d values, found %d", frame + 1, nframes, nchan, n);
        }
        double v;
        const char *e = scan_number(c, &v);
        if (__builtin_expect(!e || !is_value_end(*e) || !isfinite(v), 0)) {
            const char *te = c;
            while (!is_value_end(*te)) te++;
            char context[48];
            snprintf(context, sizeof context, "frame %d of %d", frame + 1, nframes);
            return number_error(ps, text_line + (c - line), (size_t)(te - c), context);
        }
        row[k++] = v;
        c = e;
    }
    if (k < nchan)
        return error_at(ps, text_line + (c - line), 1, "frame %d of %d: expected %d values, found %d", frame + 1,
                        nframes, nchan, k);
    return 0;
}

static int parse_frames(parser *ps, const skeleton *s, motion *m, const joint_slots *slots, int nchan)
{
    double *row = malloc((size_t)(nchan ? nchan : 1) * sizeof *row);
    if (!row) return error_at(ps, ps->p, 1, "out of memory");
    char *tail = NULL; /* copy of an unterminated last line, with a '\n' appended */
    const char *p = ps->p, *end = ps->end;
    int rc = 0;
    for (int f = 0; f < m->nframes && !rc; f++) {
        if (p == end) {
            rc = error_at(ps, end, 1, "file ends after %d of %d frames", f, m->nframes);
            break;
        }
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        const char *line = p;
        if (!nl) {
            size_t n = (size_t)(end - p);
            tail = malloc(n + 1);
            if (!tail) {
                rc = error_at(ps, p, 1, "out of memory");
                break;
            }
            memcpy(tail, p, n);
            tail[n] = '\n';
            line = tail;
        }
        rc = parse_frame_line(ps, line, p, f, m->nframes, nchan, row);
        if (!rc) row_to_pose(s, slots, row, motion_trans(m, f), motion_rot(m, f));
        p = nl ? nl + 1 : end;
    }
    if (!rc) {
        while (p < end && is_space(*p)) p++;
        if (p < end) {
            const char *te = p;
            while (te < end && !is_space(*te)) te++;
            rc = error_at(ps, p, (size_t)(te - p), "more frame lines than the %d given by 'Frames:'", m->nframes);
        }
    }
    free(tail);
    free(row);
    return rc;
}

/* MOTION section up to the first frame line; allocates the motion. */
static int parse_motion_header(parser *ps, const skeleton *s, motion *m, int nchan)
{
    char buf[64];
    token t = next_token(ps);
    if (tok_is(t, "ROOT")) return error_tok(ps, t, "more than one ROOT (only one skeleton per file is supported)");
    if (!tok_is(t, "MOTION"))
        return error_tok(ps, t, "expected 'MOTION' after the hierarchy, found %s", describe(t, buf, sizeof buf));
    t = next_token(ps);
    if (!tok_is(t, "Frames:")) return error_tok(ps, t, "expected 'Frames:', found %s", describe(t, buf, sizeof buf));
    token count = next_token(ps);
    long long nframes = 0;
    for (size_t i = 0; i < count.len && nframes <= BVH_MAX_FRAMES; i++) {
        if (!is_digit(count.s[i])) {
            nframes = -1;
            break;
        }
        nframes = nframes * 10 + (count.s[i] - '0');
    }
    if (!count.len || nframes < 0)
        return error_tok(ps, count, "expected a frame count after 'Frames:', found %s", describe(count, buf, sizeof buf));
    if (nframes > BVH_MAX_FRAMES)
        return error_tok(ps, count, "frame count %s exceeds the limit of %d", describe(count, buf, sizeof buf),
                         BVH_MAX_FRAMES);
    t = next_token(ps);
    token t2 = next_token(ps);
    if (!tok_is(t, "Frame") || !tok_is(t2, "Time:"))
        return error_tok(ps, t, "expected 'Frame Time:', found %s", describe(t, buf, sizeof buf));
    token ft_tok = next_token(ps);
    double frame_time;
    if (token_number(ps, ft_tok, "Frame Time", &frame_time)) return -1;
    if (!(frame_time > 0))
        return error_tok(ps, ft_tok, "frame time must be positive, found %s", describe(ft_tok, buf, sizeof buf));
    if (!isfinite(1.0 / frame_time))
        return error_tok(ps, ft_tok, "frame time %s is too small", describe(ft_tok, buf, sizeof buf));
    const char *p = ps->p;
    while (p < ps->end && (*p == ' ' || *p == '\t' || *p == '\r')) p++;
    if (p < ps->end && *p != '\n') {
        ps->p = p;
        t = next_token(ps);
        return error_tok(ps, t, "unexpected %s after the frame time (frames start on the next line)",
                         describe(t, buf, sizeof buf));
    }
    ps->p = p < ps->end ? p + 1 : p;

    /* Every value takes at least one byte and one separator: refuse counts the
     * remaining bytes cannot hold before allocating for them. */
    size_t remaining = (size_t)(ps->end - ps->p);
    size_t need = nframes == 0 ? 0 : (size_t)nframes * (size_t)(2 * nchan > 1 ? 2 * nchan : 1) - 1;
    if (need > remaining)
        return error_tok(ps, count, "'Frames: %lld' needs at least %zu bytes of frame data but only %zu follow",
                         nframes, need, remaining);
    if ((size_t)nframes * (size_t)s->njoints > BVH_MAX_SAMPLES)
        return error_tok(ps, count, "%lld frames of %d joints exceed the limit of %zu samples", nframes, s->njoints,
                         BVH_MAX_SAMPLES);
    /* Frame times are printed with few digits (0.0333333, .0083333): a rate
     * that close to a whole number is that number. */
    double fps = 1.0 / frame_time;
    if (fabs(fps - round(fps)) <= 2e-5 * fps) fps = round(fps);
    if (motion_init(m, (int)nframes, s->njoints, fps))
        return error_tok(ps, count, "out of memory for %lld frames", nframes);
    return 0;
}

int bvh_parse(const char *name, const char *text, size_t len, skeleton *s, motion *m, diag_sink *d)
{
    memset(s, 0, sizeof *s);
    memset(m, 0, sizeof *m);
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0) {
        text += 3;
        len -= 3;
    }
    parser ps = {name, text, text + len, text, d, NULL, 0};
    char buf[64];
    ps.joints = calloc(SKEL_MAX_JOINTS, sizeof *ps.joints);
    if (!ps.joints) return diag_error(d, name, 0, 0, "out of memory");

    int rc = 0;
    token t = next_token(&ps);
    if (!tok_is(t, "HIERARCHY")) rc = error_tok(&ps, t, "expected 'HIERARCHY', found %s", describe(t, buf, sizeof buf));
    if (!rc) {
        t = next_token(&ps);
        if (!tok_is(t, "ROOT")) rc = error_tok(&ps, t, "expected 'ROOT', found %s", describe(t, buf, sizeof buf));
    }
    if (!rc) rc = parse_joint(&ps, t, -1, 1);
    if (rc) {
        free(ps.joints);
        return -1;
    }
    skel_joint *shrunk = realloc(ps.joints, (size_t)ps.njoints * sizeof *ps.joints);
    s->joints = shrunk ? shrunk : ps.joints;
    s->njoints = ps.njoints;
    s->unit_cm = 1.0;

    int nchan = skel_channel_count(s);
    joint_slots *slots = malloc((size_t)s->njoints * sizeof *slots);
    if (!slots)
        rc = diag_error(d, name, 0, 0, "out of memory");
    else
        make_slots(s, slots);
    if (!rc) rc = parse_motion_header(&ps, s, m, nchan);
    if (!rc) rc = parse_frames(&ps, s, m, slots, nchan);
    free(slots);
    if (rc) {
        skel_free(s);
        motion_free(m);
        return -1;
    }
    return 0;
}

int bvh_read_file(const char *path, skeleton *s, motion *m, diag_sink *d)
{
    memset(s, 0, sizeof *s);
    memset(m, 0, sizeof *m);
    char *text;
    size_t len;
    if (file_read_all(path, BVH_MAX_FILE_BYTES, &text, &len, d)) return -1;
    int rc = bvh_parse(path, text, len, s, m, d);
    free(text);
    return rc;
}

/* ================================================================ writer */

/* Decimal digits of n, most significant first. */
static char *format_uint(char *o, uint64_t n)
{
    char tmp[20];
    int k = 0;
    do {
        tmp[k++] = (char)('0' + n % 10);
        n /= 10;
    } while (n);
    while (k) *o++ = tmp[--k];
    return o;
}

/* v rounded to BVH_WRITE_DECIMALS places exactly as printf's %.6f rounds it
 * (the binary value times 10^6, halves to even), trailing zeros and a
 * negative zero dropped.  |v| >= 1e12, where the decimals carry no
 * information, prints the shortest exact form with %.17g instead. */
static char *format_value(char *o, double v)
{
    if (!(fabs(v) < 1e12)) return o + snprintf(o, 32, "%.17g", v);
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t mant = bits & ((UINT64_C(1) << 52) - 1);
    if (biased) mant |= UINT64_C(1) << 52;
    else biased = 1;
    int e2 = biased - 1075; /* |v| = mant * 2^e2, e2 < 0 below 1e12 */
    unsigned __int128 x = (unsigned __int128)mant * 1000000u;
    uint64_t q = 0;
    if (e2 >= 0) {
        q = (uint64_t)(x << e2);
    } else if (e2 > -128) {
        int sh = -e2;
        q = (uint64_t)(x >> sh);
        unsigned __int128 rem = x & ((((unsigned __int128)1) << sh) - 1);
        unsigned __int128 half = ((unsigned __int128)1) << (sh - 1);
        if (rem > half || (rem == half && (q & 1))) q++;
    }
    if (q == 0) {
        *o++ = '0';
        return o;
    }
    if (bits >> 63) *o++ = '-';
    o = format_uint(o, q / 1000000);
    unsigned frac = (unsigned)(q % 1000000);
    if (frac) {
        char d[6];
        for (int i = 5; i >= 0; i--, frac /= 10) d[i] = (char)('0' + frac % 10);
        int n = 6;
        while (d[n - 1] == '0') n--;
        *o++ = '.';
        memcpy(o, d, (size_t)n);
        o += n;
    }
    return o;
}

#define VALUE_CHARS 32 /* bound on format_value's output plus a separator */

static int write_error(diag_sink *d, const char *path, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int write_error(diag_sink *d, const char *path, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return diag_error(d, path, 0, 0, "%s", msg);
}

static int name_writable(const char *name)
{
    size_t n = strnlen(name, SKEL_NAME_MAX);
    if (n == 0 || n == SKEL_NAME_MAX || is_space(name[0]) || is_space(name[n - 1])) return 0;
    for (size_t i = 0; i < n; i++)
        if (name[i] == '{' || name[i] == '}' || ((unsigned char)name[i] < 0x20 && name[i] != '\t')) return 0;
    return 1;
}

static int vec3_finite_all(const vec3 *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!vec3_isfinite(v[i])) return 0;
    return 1;
}

static int quat_finite_all(const quat *q, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(q[i].w) || !isfinite(q[i].x) || !isfinite(q[i].y) || !isfinite(q[i].z)) return 0;
    return 1;
}

/* Everything the reader would refuse, or the writer could not express. */
static int check_writable(const skeleton *s, const motion *m, const char *path, diag_sink *d)
{
    if (s->njoints < 1 || s->njoints > SKEL_MAX_JOINTS)
        return write_error(d, path, "cannot write a skeleton of %d joints", s->njoints);
    if (m->njoints != s->njoints)
        return write_error(d, path, "the motion has %d joints but the skeleton %d", m->njoints, s->njoints);
    if (m->nframes < 0 || m->nframes > BVH_MAX_FRAMES)
        return write_error(d, path, "cannot write %d frames", m->nframes);
    if (!(m->fps > 0) || !isfinite(1.0 / m->fps) || !isfinite(m->fps))
        return write_error(d, path, "frame rate %g is not positive and finite", m->fps);
    int depth[SKEL_MAX_JOINTS];
    for (int j = 0; j < s->njoints; j++) {
        const skel_joint *jt = &s->joints[j];
        if (!name_writable(jt->name)) return write_error(d, path, "joint %d: name cannot be written to BVH", j);
        for (int k = 0; k < j; k++)
            if (strncmp(s->joints[k].name, jt->name, SKEL_NAME_MAX) == 0)
                return write_error(d, path, "duplicate joint name '%s'", jt->name);
        if (j == 0 && jt->parent != -1) return write_error(d, path, "joint 0 '%s' is not the root", jt->name);
        if (j > 0 && (jt->parent < 0 || jt->parent >= j))
            return write_error(d, path, "joint '%s': parent %d is not an earlier joint (BVH has one root)", jt->name,
                               jt->parent);
        depth[j] = j ? depth[jt->parent] + 1 : 1;
        if (depth[j] > SKEL_MAX_DEPTH)
            return write_error(d, path, "joint '%s' is nested more than %d deep", jt->name, SKEL_MAX_DEPTH);
        if (jt->nchannels < 0 || jt->nchannels > 6)
            return write_error(d, path, "joint '%s' has %d channels", jt->name, jt->nchannels);
        unsigned seen = 0;
        for (int c = 0; c < jt->nchannels; c++) {
            if (jt->channels[c] > CHAN_ZROT || (seen & (1u << jt->channels[c])))
                return write_error(d, path, "joint '%s' has an invalid or repeated channel", jt->name);
            seen |= 1u << jt->channels[c];
        }
        if (!vec3_isfinite(jt->offset) || (jt->has_end_site && !vec3_isfinite(jt->end_site)))
            return write_error(d, path, "joint '%s' has a non-finite offset", jt->name);
    }
    size_t n = (size_t)m->nframes * (size_t)m->njoints;
    if (!vec3_finite_all(m->trans, n) || !quat_finite_all(m->rot, n))
        return write_error(d, path, "the motion has non-finite values");
    return 0;
}

/* The channels a joint is written with: its own, or ZXY rotations when it has none. */
typedef struct {
    unsigned char channels[6];
    int nchannels, nrot;
    euler_order order;
    int axes[3];
} out_joint;

typedef struct {
    FILE *out;
    const skeleton *s;
    out_joint *oj;
    int *order; /* joints in depth-first order, as the hierarchy text lists them */
    int norder;
} writer;

static void indent(FILE *out, int depth)
{
    for (int i = 0; i < depth; i++) fputc('\t', out);
}

static void write_vec3_line(FILE *out, int depth, const char *keyword, vec3 v)
{
    char line[3 * VALUE_CHARS + 16], *o = line;
    o = format_value(o, v.x);
    *o++ = ' ';
    o = format_value(o, v.y);
    *o++ = ' ';
    o = format_value(o, v.z);
    indent(out, depth);
    fprintf(out, "%s %.*s\n", keyword, (int)(o - line), line);
}

static void write_joint(writer *w, int j, int depth)
{
    const skel_joint *jt = &w->s->joints[j];
    const out_joint *oj = &w->oj[j];
    w->order[w->norder++] = j;
    indent(w->out, depth);
    fprintf(w->out, "%s %s\n", depth ? "JOINT" : "ROOT", jt->name);
    indent(w->out, depth);
    fputs("{\n", w->out);
    write_vec3_line(w->out, depth + 1, "OFFSET", jt->offset);
    indent(w->out, depth + 1);
    fprintf(w->out, "CHANNELS %d", oj->nchannels);
    for (int c = 0; c < oj->nchannels; c++) fprintf(w->out, " %s", channel_names[oj->channels[c]]);
    fputc('\n', w->out);
    for (int k = j + 1; k < w->s->njoints; k++)
        if (w->s->joints[k].parent == j) write_joint(w, k, depth + 1);
    if (jt->has_end_site) {
        indent(w->out, depth + 1);
        fputs("End Site\n", w->out);
        indent(w->out, depth + 1);
        fputs("{\n", w->out);
        write_vec3_line(w->out, depth + 2, "OFFSET", jt->end_site);
        indent(w->out, depth + 1);
        fputs("}\n", w->out);
    }
    indent(w->out, depth);
    fputs("}\n", w->out);
}

static double unwrap_deg(double a, double ref) { return a + 360.0 * nearbyint((ref - a) / 360.0); }

static double angle_distance(const double a[3], const double b[3])
{
    return fabs(a[0] - b[0]) + fabs(a[1] - b[1]) + fabs(a[2] - b[2]);
}

/* Replaces the Euler triple a (degrees, in order of application) by the
 * equivalent one nearest prev: each angle moved by whole turns, and for three
 * rotation channels also the other branch (a+180, 180-b, c+180). */
static void continue_euler(double a[3], const double prev[3], int three_axes)
{
    double best[3], alt[3];
    for (int i = 0; i < 3; i++) best[i] = unwrap_deg(a[i], prev[i]);
    if (three_axes) {
        alt[0] = unwrap_deg(a[0] + 180.0, prev[0]);
        alt[1] = unwrap_deg(180.0 - a[1], prev[1]);
        alt[2] = unwrap_deg(a[2] + 180.0, prev[2]);
        if (angle_distance(alt, prev) < angle_distance(best, prev)) memcpy(best, alt, sizeof best);
    }
    memcpy(a, best, sizeof best);
}

/* The first frame takes quat_to_euler's triple (middle angle within +-90,
 * the others within +-180), as most exporters write it; later frames follow
 * continuously from there. */
static int write_frames(writer *w, const motion *m, double *prev, char *line)
{
    for (int f = 0; f < m->nframes; f++) {
        const vec3 *trans = motion_trans(m, f);
        const quat *rot = motion_rot(m, f);
        char *o = line;
        for (int k = 0; k < w->norder; k++) {
            int j = w->order[k];
            const out_joint *oj = &w->oj[j];
            double by_axis[3] = {0, 0, 0};
            if (oj->nrot) {
                vec3 e = quat_to_euler(rot[j], oj->order);
                double a[3];
                for (int i = 0; i < 3; i++) a[i] = vec3_get(e, oj->axes[i]) * (180.0 / GEOM_PI);
                if (f > 0) continue_euler(a, prev + 3 * j, oj->nrot == 3);
                for (int i = 0; i < 3; i++) {
                    prev[3 * j + i] = a[i];
                    by_axis[oj->axes[i]] = a[i];
                }
            }
            for (int c = 0; c < oj->nchannels; c++) {
                int ch = oj->channels[c];
                double v = ch <= CHAN_ZPOS ? vec3_get(trans[j], ch) : by_axis[ch - CHAN_XROT];
                o = format_value(o, v);
                *o++ = ' ';
            }
        }
        if (o > line) o--; /* the last separator becomes the newline */
        *o++ = '\n';
        if (fwrite(line, 1, (size_t)(o - line), w->out) != (size_t)(o - line)) return -1;
    }
    return 0;
}

/* Writes a motion that check_writable accepted. */
static int emit(FILE *out, const skeleton *s, const motion *m)
{
    int n = s->njoints, nvalues = 0;
    writer w = {out, s, calloc((size_t)n, sizeof(out_joint)), malloc((size_t)n * sizeof(int)), 0};
    double *prev = calloc((size_t)n * 3, sizeof *prev);
    char *line = NULL;
    int rc = -1;
    if (!w.oj || !w.order || !prev) goto done;
    for (int j = 0; j < n; j++) {
        const skel_joint *jt = &s->joints[j];
        out_joint *oj = &w.oj[j];
        static const unsigned char zxy[3] = {CHAN_ZROT, CHAN_XROT, CHAN_YROT};
        oj->nchannels = jt->nchannels ? jt->nchannels : 3;
        memcpy(oj->channels, jt->nchannels ? jt->channels : zxy, (size_t)oj->nchannels);
        for (int c = 0; c < oj->nchannels; c++) oj->nrot += oj->channels[c] >= CHAN_XROT;
        oj->order = skel_rotation_order(&s->joints[j]);
        euler_axes(oj->order, oj->axes);
        nvalues += oj->nchannels;
    }
    line = malloc((size_t)nvalues * VALUE_CHARS + 2);
    if (!line) goto done;
    fputs("HIERARCHY\n", out);
    write_joint(&w, 0, 0);
    fprintf(out, "MOTION\nFrames: %d\nFrame Time: %.9g\n", m->nframes, 1.0 / m->fps);
    rc = write_frames(&w, m, prev, line);
    if (ferror(out)) rc = -1;
done:
    free(line);
    free(prev);
    free(w.order);
    free(w.oj);
    return rc;
}

int bvh_write(FILE *out, const skeleton *s, const motion *m)
{
    diag_sink quiet;
    diag_sink_init(&quiet);
    int rc = check_writable(s, m, "<bvh>", &quiet);
    diag_sink_free(&quiet);
    return rc ? -1 : emit(out, s, m);
}

int bvh_write_file(const char *path, const skeleton *s, const motion *m, diag_sink *d)
{
    if (check_writable(s, m, path, d)) return -1;
    atomic_file af;
    if (atomic_open(&af, path, d)) return -1;
    if (emit(af.fp, s, m)) {
        atomic_abort(&af);
        return diag_error(d, path, 0, 0, "write error");
    }
    return atomic_commit(&af, d);
}
