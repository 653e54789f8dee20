/* asf.c — Acclaim ASF/AMC reader (conventions in asf.h).
 *
 * Both formats are line oriented: a reader hands out lines (control bytes are
 * refused, CR and tabs are white space, '#' starts a comment) and
 * white-space-separated tokens that remember their position, so every error
 * points at the offending token. */
#include "runtime/core/asf.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/fileio.h"

/* ------------------------------------------------------------------ reader */

typedef struct {
    const char *s;
    int n;
    int line, col;
    const char *ls, *le; /* the token's line, for the caret display */
} token;

typedef struct {
    const char *name;
    const char *end;
    const char *next;    /* start of the next line */
    const char *ls, *le; /* current line without its line end */
    const char *pos;     /* scan position in the current line */
    int line;
    int held;            /* next_line hands out the current line again */
    diag_sink *d;
} reader;

static void reader_init(reader *r, const char *name, const char *text, size_t len, diag_sink *d)
{
    memset(r, 0, sizeof *r);
    r->name = name;
    r->next = r->ls = r->le = r->pos = text;
    r->end = text + len;
    r->d = d;
}

static int verror(diag_sink *d, const char *file, int line, int col, const char *ls, const char *le,
                  int span, const char *fmt, va_list ap)
{
    char msg[512];
    vsnprintf(msg, sizeof msg, fmt, ap);
    diag_error(d, file, line, col, "%s", msg);
    if (ls) diag_attach_source(d, ls, (size_t)(le - ls), span);
    return -1;
}

static int __attribute__((format(printf, 3, 4))) err_tok(reader *r, const token *t, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verror(r->d, r->name, t->line, t->col, t->ls, t->le, t->n, fmt, ap);
    va_end(ap);
    return -1;
}

/* At the end of the current line: used for "missing value" and end-of-file errors. */
static int __attribute__((format(printf, 2, 3))) err_eol(reader *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    if (r->line)
        verror(r->d, r->name, r->line, (int)(r->le - r->ls) + 1, r->ls, r->le, 1, fmt, ap);
    else
        verror(r->d, r->name, 1, 1, NULL, NULL, 1, fmt, ap);
    va_end(ap);
    return -1;
}

/* 1: a line, 0: end of input, -1: error (a control byte). */
static int next_line(reader *r)
{
    if (r->held) {
        r->held = 0;
        r->pos = r->ls;
        return 1;
    }
    if (r->next >= r->end) return 0;
    const char *ls = r->next;
    const char *nl = memchr(ls, '\n', (size_t)(r->end - ls));
    const char *le = nl ? nl : r->end;
    r->next = nl ? nl + 1 : r->end;
    while (le > ls && le[-1] == '\r') le--;
    r->ls = r->pos = ls;
    r->le = le;
    r->line++;
    for (const char *p = ls; p < le; p++) {
        unsigned char c = (unsigned char)*p;
        if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f) {
            token t = {p, 1, r->line, (int)(p - ls) + 1, ls, le};
            return err_tok(r, &t, "unexpected control byte 0x%02x", c);
        }
    }
    return 1;
}

static void unread_line(reader *r) { r->held = 1; }

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

/* Next token of the current line; 0 at its end or at a '#' comment.  With
 * parens, '(' and ')' are tokens of their own (ASF limits). */
static int next_token_p(reader *r, token *t, int parens)
{
    const char *p = r->pos;
    while (p < r->le && is_space(*p)) p++;
    if (p == r->le || *p == '#') {
        r->pos = r->le;
        return 0;
    }
    const char *s = p;
    if (parens && (*p == '(' || *p == ')'))
        p++;
    else
        while (p < r->le && !is_space(*p) && !(parens && (*p == '(' || *p == ')'))) p++;
    r->pos = p;
    t->s = s;
    t->n = (int)(p - s);
    t->line = r->line;
    t->col = (int)(s - r->ls) + 1;
    t->ls = r->ls;
    t->le = r->le;
    return 1;
}

static int next_token(reader *r, token *t) { return next_token_p(r, t, 0); }

static char lower(char c) { return c >= 'A' && c <= 'Z' ? (char)(c - 'A' + 'a') : c; }

static int tok_is(const token *t, const char *word)
{
    size_t n = strlen(word);
    if ((size_t)t->n != n) return 0;
    for (size_t i = 0; i < n; i++)
        if (lower(t->s[i]) != lower(word[i])) return 0;
    return 1;
}

static int tok_eq_name(const token *t, const char *name)
{
    return strlen(name) == (size_t)t->n && memcmp(t->s, name, (size_t)t->n) == 0;
}

/* Printable token text for messages (truncated). */
static const char *tok_text(const token *t, char *buf, size_t size)
{
    size_t n = (size_t)t->n < size - 1 ? (size_t)t->n : size - 1;
    memcpy(buf, t->s, n);
    buf[n] = 0;
    return buf;
}
#define TOK(t) tok_text((t), (char[72]){0}, 72)

static int expect_eol(reader *r, const char *after)
{
    token t;
    if (next_token(r, &t)) return err_tok(r, &t, "unexpected '%s' after %s", TOK(&t), after);
    return 0;
}

static int tok_number(reader *r, const token *t, int allow_inf, double *v)
{
    char buf[64];
    int ok = t->n > 0 && (size_t)t->n < sizeof buf;
    for (int i = 0; ok && i < t->n; i++) {
        char c = t->s[i];
        ok = (c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.' || c == 'e' || c == 'E';
    }
    const char *mag = t->s + (t->n > 0 && (t->s[0] == '-' || t->s[0] == '+'));
    token rest = {mag, t->n - (int)(mag - t->s), 0, 0, NULL, NULL};
    int inf = allow_inf && (tok_is(&rest, "inf") || tok_is(&rest, "infinity"));
    if (!ok && !inf) {
        if (tok_is(&rest, "nan") || tok_is(&rest, "inf") || tok_is(&rest, "infinity"))
            return err_tok(r, t, "'%s' is not a finite number", TOK(t));
        return err_tok(r, t, "expected a number, got '%s'", TOK(t));
    }
    memcpy(buf, t->s, (size_t)t->n);
    buf[t->n] = 0;
    char *e;
    *v = strtod(buf, &e);
    if (e != buf + t->n) return err_tok(r, t, "expected a number, got '%s'", TOK(t));
    if (!inf && !isfinite(*v)) return err_tok(r, t, "number '%s' is out of range", TOK(t));
    return 0;
}

/* n numbers on the rest of the current line. */
static int read_numbers(reader *r, const token *key, int n, double *v)
{
    for (int i = 0; i < n; i++) {
        token t;
        if (!next_token(r, &t))
            return err_eol(r, "'%s' needs %d value%s, got %d", TOK(key), n, n == 1 ? "" : "s", i);
        if (tok_number(r, &t, 0, &v[i])) return -1;
    }
    return expect_eol(r, "the values");
}

static int tok_uint(reader *r, const token *t, int *v)
{
    if (t->n > 9) return err_tok(r, t, "number '%s' is too large", TOK(t));
    int x = 0;
    for (int i = 0; i < t->n; i++) {
        if (t->s[i] < '0' || t->s[i] > '9') return err_tok(r, t, "expected a whole number, got '%s'", TOK(t));
        x = x * 10 + (t->s[i] - '0');
    }
    *v = x;
    return 0;
}

static int is_uint(const token *t)
{
    if (t->n < 1) return 0;
    for (int i = 0; i < t->n; i++)
        if (t->s[i] < '0' || t->s[i] > '9') return 0;
    return 1;
}

/* -------------------------------------------------------------- rotations */

/* Rotations about the given axes, the first applied first. */
static quat rotation_in_order(const int *axes, const double *angles, int n)
{
    quat q = quat_identity();
    for (int i = 0; i < n; i++) q = quat_mul(quat_from_axis_angle(vec3_axis(axes[i]), angles[i]), q);
    return q;
}

/* "XYZ" (any case, any permutation) → axes. */
static int parse_axis_order(reader *r, const token *t, int axes[3])
{
    int used = 0;
    if (t->n == 3)
        for (int i = 0; i < 3; i++) {
            char c = lower(t->s[i]);
            int a = c == 'x' ? 0 : c == 'y' ? 1 : c == 'z' ? 2 : -1;
            if (a < 0 || (used & (1 << a))) break;
            used |= 1 << a;
            axes[i] = a;
        }
    if (used != 7) return err_tok(r, t, "bad rotation order '%s' (expected a permutation of XYZ)", TOK(t));
    return 0;
}

/* ------------------------------------------------------------------- ASF */

typedef struct {
    char name[SKEL_NAME_MAX];
    token name_tok;     /* where the bone was named */
    vec3 dir;
    double length;
    vec3 axis_angles;   /* about x, y, z as written, in the file's angle unit */
    int axis_order[3];
    int ndof;
    unsigned char dof[6];
    int parent;         /* node index (0 = root), -1 until the hierarchy says */
    token parent_tok;   /* where it was listed as a child */
    int first_child, last_child, next_sibling;
} asf_node;

typedef struct {
    reader r;
    asf_node *nodes; /* [SKEL_MAX_JOINTS]; node 0 is the root */
    int nnodes;
    double length_unit;
    int degrees;
    vec3 root_position;
    int seen_units, seen_root, seen_bonedata, seen_hierarchy;
} asf_parser;

static int find_node(const asf_parser *p, const token *t)
{
    for (int i = 0; i < p->nnodes; i++)
        if (tok_eq_name(t, p->nodes[i].name)) return i;
    return -1;
}

/* Reads the next line that has a token; 0 at end of input. */
static int next_content_line(reader *r, token *first)
{
    int rc;
    while ((rc = next_line(r)) > 0)
        if (next_token(r, first)) return 1;
    return rc;
}

/* Reads the next content line of the current section; 0 at the next
 * ':keyword' line (left unread for the section loop) or at end of input. */
static int next_section_line(reader *r, token *first)
{
    int rc = next_content_line(r, first);
    if (rc > 0 && first->s[0] == ':') {
        unread_line(r);
        return 0;
    }
    return rc;
}

static int parse_units(asf_parser *p)
{
    reader *r = &p->r;
    token t;
    int rc;
    while ((rc = next_section_line(r, &t)) > 0) {
        token v;
        if (!next_token(r, &v)) return err_eol(r, "'%s' needs a value", TOK(&t));
        if (tok_is(&t, "angle")) {
            if (tok_is(&v, "deg"))
                p->degrees = 1;
            else if (tok_is(&v, "rad"))
                p->degrees = 0;
            else
                return err_tok(r, &v, "unknown angle unit '%s' (expected deg or rad)", TOK(&v));
        } else if (tok_is(&t, "length") || tok_is(&t, "mass")) {
            double x;
            if (tok_number(r, &v, 0, &x)) return -1;
            if (!(x > 0)) return err_tok(r, &v, "'%s' must be positive", TOK(&t));
            if (tok_is(&t, "length")) p->length_unit = x;
        } else {
            return err_tok(r, &t, "unknown unit '%s' (expected mass, length or angle)", TOK(&t));
        }
        if (expect_eol(r, "the unit")) return -1;
    }
    return rc;
}

static int parse_documentation(reader *r)
{
    token t;
    int rc;
    do rc = next_section_line(r, &t); /* its text is free-form and ignored */
    while (rc > 0);
    return rc;
}

/* A dof or root channel name → skel_channel, or -1. */
static int channel_of(const token *t)
{
    static const char *names[6] = {"tx", "ty", "tz", "rx", "ry", "rz"};
    for (int c = 0; c < 6; c++)
        if (tok_is(t, names[c])) return c;
    return -1;
}

static int parse_root(asf_parser *p, const token *section)
{
    reader *r = &p->r;
    asf_node *root = &p->nodes[0];
    int have_order = 0, seen = 0;
    token t;
    int rc;
    while ((rc = next_section_line(r, &t)) > 0) {
        static const char *keys[4] = {"order", "axis", "position", "orientation"};
        int k = 0;
        while (k < 4 && !tok_is(&t, keys[k])) k++;
        if (k == 4)
            return err_tok(r, &t, "unknown root field '%s' (expected order, axis, position or orientation)",
                           TOK(&t));
        if (seen & (1 << k)) return err_tok(r, &t, "duplicate '%s' in ':root'", keys[k]);
        seen |= 1 << k;
        if (k == 0) {
            token c;
            while (next_token(r, &c)) {
                int ch = channel_of(&c);
                if (ch < 0) return err_tok(r, &c, "unknown root channel '%s' (expected tx ty tz rx ry rz)", TOK(&c));
                for (int i = 0; i < root->ndof; i++)
                    if (root->dof[i] == ch) return err_tok(r, &c, "duplicate root channel '%s'", TOK(&c));
                root->dof[root->ndof++] = (unsigned char)ch;
            }
            if (!root->ndof) return err_eol(r, "'order' lists no channels");
            have_order = 1;
        } else if (k == 1) {
            token o;
            if (!next_token(r, &o)) return err_eol(r, "'axis' needs a rotation order such as XYZ");
            if (parse_axis_order(r, &o, root->axis_order) || expect_eol(r, "the rotation order")) return -1;
        } else {
            double v[3];
            if (read_numbers(r, &t, 3, v)) return -1;
            if (k == 2)
                p->root_position = vec3_make(v[0], v[1], v[2]);
            else
                root->axis_angles = vec3_make(v[0], v[1], v[2]);
        }
    }
    if (rc < 0) return -1;
    if (!have_order) return err_tok(r, section, "':root' has no 'order'");
    return 0;
}

static int parse_dof(reader *r, asf_node *b)
{
    token c;
    while (next_token(r, &c)) {
        int ch = channel_of(&c);
        if (ch < 0 && tok_is(&c, "l")) return err_tok(r, &c, "bone length dof 'l' is not supported");
        if (ch < 0) return err_tok(r, &c, "unknown dof '%s' (expected rx, ry or rz)", TOK(&c));
        if (ch < CHAN_XROT) return err_tok(r, &c, "bone translation dof '%s' is not supported", TOK(&c));
        for (int i = 0; i < b->ndof; i++)
            if (b->dof[i] == ch) return err_tok(r, &c, "duplicate dof '%s'", TOK(&c));
        b->dof[b->ndof++] = (unsigned char)ch;
    }
    if (!b->ndof) return err_eol(r, "'dof' lists no degrees of freedom");
    return 0;
}

/* Next limits token, crossing lines: 1, or -1 (error, end of input included). */
static int limit_token(reader *r, token *t)
{
    while (!next_token_p(r, t, 1)) {
        int rc = next_line(r);
        if (rc < 0) return -1;
        if (rc == 0) return err_eol(r, "end of file inside 'limits'");
    }
    return 1;
}

/* ndof pairs "(lo hi)", possibly spread over several lines. */
static int parse_limits(reader *r, int ndof)
{
    for (int i = 0; i < ndof; i++) {
        token t;
        double lim[2];
        if (limit_token(r, &t) < 0) return -1;
        if (!(t.n == 1 && t.s[0] == '('))
            return err_tok(r, &t, "expected '(' to start limit %d of %d, got '%s'", i + 1, ndof, TOK(&t));
        for (int k = 0; k < 2; k++) {
            if (limit_token(r, &t) < 0) return -1;
            if (tok_number(r, &t, 1, &lim[k])) return -1;
        }
        if (lim[0] > lim[1]) return err_tok(r, &t, "limit maximum is below its minimum");
        if (limit_token(r, &t) < 0) return -1;
        if (!(t.n == 1 && t.s[0] == ')')) return err_tok(r, &t, "expected ')' to end limit %d, got '%s'", i + 1, TOK(&t));
    }
    return expect_eol(r, "the limits");
}

enum { BF_ID, BF_NAME, BF_DIRECTION, BF_LENGTH, BF_AXIS, BF_DOF, BF_LIMITS, BF_COUNT };
static const char *const bone_fields[BF_COUNT] = {"id", "name", "direction", "length", "axis", "dof", "limits"};

static int parse_bone_name(asf_parser *p, asf_node *b)
{
    reader *r = &p->r;
    token t;
    if (!next_token(r, &t)) return err_eol(r, "'name' needs a bone name");
    if (t.n >= SKEL_NAME_MAX) return err_tok(r, &t, "bone name is longer than %d bytes", SKEL_NAME_MAX - 1);
    if (tok_eq_name(&t, "root")) return err_tok(r, &t, "a bone cannot be named 'root'");
    if (find_node(p, &t) >= 0) return err_tok(r, &t, "duplicate bone name '%s'", TOK(&t));
    memcpy(b->name, t.s, (size_t)t.n);
    b->name[t.n] = 0;
    b->name_tok = t;
    return expect_eol(r, "the bone name");
}

static int parse_bone(asf_parser *p, const token *begin)
{
    reader *r = &p->r;
    if (expect_eol(r, "'begin'")) return -1;
    if (p->nnodes == SKEL_MAX_JOINTS) return err_tok(r, begin, "too many bones (the limit is %d)", SKEL_MAX_JOINTS - 1);
    asf_node *b = &p->nodes[p->nnodes];
    memset(b, 0, sizeof *b);
    int seen = 0;
    token t;
    int rc;
    while ((rc = next_content_line(r, &t)) > 0) {
        if (tok_is(&t, "end")) break;
        if (t.s[0] == ':' || tok_is(&t, "begin"))
            return err_tok(r, &t, "missing 'end' of the bone begun on line %d", begin->line);
        if (t.s[0] == '(') return err_tok(r, &t, "more limits than degrees of freedom");
        int k = 0;
        while (k < BF_COUNT && !tok_is(&t, bone_fields[k])) k++;
        if (k == BF_COUNT) return err_tok(r, &t, "unknown bone field '%s'", TOK(&t));
        if (seen & (1 << k)) return err_tok(r, &t, "duplicate '%s' in bone", bone_fields[k]);
        seen |= 1 << k;
        double v[3];
        token o;
        int bad = 0;
        switch (k) {
        case BF_ID: {
            int id;
            if (!next_token(r, &o)) return err_eol(r, "'id' needs a number");
            bad = tok_uint(r, &o, &id) || expect_eol(r, "the id");
            break;
        }
        case BF_NAME: bad = parse_bone_name(p, b); break;
        case BF_DIRECTION:
            bad = read_numbers(r, &t, 3, v);
            b->dir = vec3_make(v[0], v[1], v[2]);
            break;
        case BF_LENGTH:
            bad = read_numbers(r, &t, 1, v);
            if (!bad && v[0] < 0) return err_tok(r, &t, "bone length is negative");
            b->length = v[0];
            break;
        case BF_AXIS:
            for (int i = 0; i < 3 && !bad; i++) {
                if (!next_token(r, &o)) return err_eol(r, "'axis' needs three angles and a rotation order");
                bad = tok_number(r, &o, 0, &v[i]);
            }
            if (bad) break;
            if (!next_token(r, &o)) return err_eol(r, "'axis' needs a rotation order such as XYZ after the angles");
            bad = parse_axis_order(r, &o, b->axis_order) || expect_eol(r, "the rotation order");
            b->axis_angles = vec3_make(v[0], v[1], v[2]);
            break;
        case BF_DOF: bad = parse_dof(r, b); break;
        case BF_LIMITS:
            if (!(seen & (1 << BF_DOF))) return err_tok(r, &t, "'limits' before 'dof'");
            bad = parse_limits(r, b->ndof);
            break;
        }
        if (bad) return -1;
    }
    if (rc < 0) return -1;
    if (rc == 0) return err_eol(r, "end of file inside the bone begun on line %d", begin->line);
    if (expect_eol(r, "'end'")) return -1;
    static const int required[] = {BF_NAME, BF_DIRECTION, BF_LENGTH, BF_AXIS};
    for (size_t i = 0; i < sizeof required / sizeof *required; i++)
        if (!(seen & (1 << required[i]))) return err_tok(r, begin, "bone has no '%s'", bone_fields[required[i]]);
    b->parent = b->first_child = b->last_child = b->next_sibling = -1;
    p->nnodes++;
    return 0;
}

static int parse_bonedata(asf_parser *p, const token *section)
{
    reader *r = &p->r;
    token t;
    int rc;
    while ((rc = next_section_line(r, &t)) > 0) {
        if (!tok_is(&t, "begin")) return err_tok(r, &t, "expected 'begin' of a bone, got '%s'", TOK(&t));
        if (parse_bone(p, &t)) return -1;
    }
    if (rc < 0) return -1;
    if (p->nnodes == 1) return err_tok(r, section, "':bonedata' has no bones");
    return 0;
}

static int lookup_in_hierarchy(asf_parser *p, const token *t)
{
    int i = find_node(p, t);
    if (i < 0) err_tok(&p->r, t, "unknown bone '%s' in hierarchy", TOK(t));
    return i;
}

static int attach_child(asf_parser *p, int parent, const token *t)
{
    reader *r = &p->r;
    int c = lookup_in_hierarchy(p, t);
    if (c < 0) return -1;
    asf_node *child = &p->nodes[c];
    if (c == 0) return err_tok(r, t, "'root' cannot be a child");
    if (c == parent) return err_tok(r, t, "bone '%s' is listed as its own child", child->name);
    if (child->parent >= 0)
        return err_tok(r, t, "bone '%s' already has parent '%s'", child->name, p->nodes[child->parent].name);
    child->parent = parent;
    child->parent_tok = *t;
    asf_node *pa = &p->nodes[parent];
    if (pa->last_child < 0)
        pa->first_child = c;
    else
        p->nodes[pa->last_child].next_sibling = c;
    pa->last_child = c;
    return 0;
}

/* Every bone must hang below the root: report the unattached, then cycles. */
static int check_tree(asf_parser *p)
{
    for (int i = 1; i < p->nnodes; i++)
        if (p->nodes[i].parent < 0)
            return err_tok(&p->r, &p->nodes[i].name_tok, "bone '%s' has no parent in ':hierarchy'", p->nodes[i].name);
    for (int i = 1; i < p->nnodes; i++) {
        int a = i, steps = 0;
        while (a != 0 && steps++ < p->nnodes) a = p->nodes[a].parent;
        if (a != 0) { /* after nnodes steps a is on the cycle */
            const asf_node *c = &p->nodes[a];
            return err_tok(&p->r, &c->parent_tok, "cyclic hierarchy: bone '%s' is its own ancestor", c->name);
        }
    }
    return 0;
}

static int parse_hierarchy(asf_parser *p, const token *section)
{
    reader *r = &p->r;
    token t;
    int rc = next_content_line(r, &t);
    if (rc < 0) return -1;
    if (rc == 0) return err_eol(r, "end of file: expected 'begin' after ':hierarchy'");
    if (!tok_is(&t, "begin")) return err_tok(r, &t, "expected 'begin' after ':hierarchy', got '%s'", TOK(&t));
    if (expect_eol(r, "'begin'")) return -1;
    while ((rc = next_content_line(r, &t)) > 0) {
        if (tok_is(&t, "end")) break;
        if (t.s[0] == ':') return err_tok(r, &t, "missing 'end' of ':hierarchy' (begun on line %d)", section->line);
        int parent = lookup_in_hierarchy(p, &t);
        if (parent < 0) return -1;
        token c;
        int nchildren = 0;
        while (next_token(r, &c)) {
            if (attach_child(p, parent, &c)) return -1;
            nchildren++;
        }
        if (!nchildren) return err_tok(r, &t, "no children listed for '%s'", TOK(&t));
    }
    if (rc < 0) return -1;
    if (rc == 0) return err_eol(r, "end of file inside ':hierarchy' (missing 'end')");
    if (expect_eol(r, "'end'")) return -1;
    return check_tree(p);
}

static int parse_sections(asf_parser *p)
{
    reader *r = &p->r;
    token t;
    int rc;
    while ((rc = next_content_line(r, &t)) > 0) {
        if (t.s[0] != ':') return err_tok(r, &t, "expected a section keyword such as ':bonedata', got '%s'", TOK(&t));
        int *seen = tok_is(&t, ":units")       ? &p->seen_units
                    : tok_is(&t, ":root")      ? &p->seen_root
                    : tok_is(&t, ":bonedata")  ? &p->seen_bonedata
                    : tok_is(&t, ":hierarchy") ? &p->seen_hierarchy
                                               : NULL;
        if (seen) {
            if (*seen) return err_tok(r, &t, "duplicate section '%s'", TOK(&t));
            *seen = 1;
            if (expect_eol(r, "the section keyword")) return -1;
        }
        if (tok_is(&t, ":version") || tok_is(&t, ":name")) {
            continue; /* free text, unused */
        } else if (tok_is(&t, ":documentation")) {
            if (parse_documentation(r)) return -1;
        } else if (seen == &p->seen_units) {
            if (parse_units(p)) return -1;
        } else if (seen == &p->seen_root) {
            if (parse_root(p, &t)) return -1;
        } else if (seen == &p->seen_bonedata) {
            if (parse_bonedata(p, &t)) return -1;
        } else if (seen == &p->seen_hierarchy) {
            if (!p->seen_bonedata) return err_tok(r, &t, "':hierarchy' before ':bonedata'");
            if (parse_hierarchy(p, &t)) return -1;
        } else {
            return err_tok(r, &t, "unknown section '%s'", TOK(&t));
        }
    }
    if (rc < 0) return -1;
    const char *missing = !p->seen_root ? ":root" : !p->seen_bonedata ? ":bonedata" : !p->seen_hierarchy ? ":hierarchy" : NULL;
    if (missing) return err_eol(r, "end of file: no '%s' section", missing);
    return 0;
}

static void build_skeleton(const asf_parser *p, double cm, asf_skeleton *a)
{
    double ang = p->degrees ? GEOM_DEG : 1.0;
    int order[SKEL_MAX_JOINTS], joint_of[SKEL_MAX_JOINTS], stack[SKEL_MAX_JOINTS];
    int n = 0, top = 0;
    stack[top++] = 0;
    while (top) { /* depth-first, children in the order listed */
        int i = stack[--top];
        joint_of[i] = n;
        order[n++] = i;
        int k = top;
        for (int c = p->nodes[i].first_child; c >= 0; c = p->nodes[c].next_sibling) stack[top++] = c;
        for (int lo = k, hi = top - 1; lo < hi; lo++, hi--) {
            int tmp = stack[lo];
            stack[lo] = stack[hi];
            stack[hi] = tmp;
        }
    }
    for (int j = 0; j < n; j++) {
        const asf_node *b = &p->nodes[order[j]];
        skel_joint *sj = &a->skel.joints[j];
        snprintf(sj->name, sizeof sj->name, "%s", b->name);
        double angles[3] = {vec3_get(b->axis_angles, b->axis_order[0]) * ang,
                            vec3_get(b->axis_angles, b->axis_order[1]) * ang,
                            vec3_get(b->axis_angles, b->axis_order[2]) * ang};
        a->axis[j] = rotation_in_order(b->axis_order, angles, 3);
        a->ndof[j] = b->ndof;
        memcpy(a->dof[j], b->dof, sizeof b->dof);
        if (j == 0) {
            static const unsigned char root_channels[6] = {CHAN_XPOS, CHAN_YPOS, CHAN_ZPOS,
                                                           CHAN_ZROT, CHAN_YROT, CHAN_XROT};
            sj->parent = -1;
            sj->offset = vec3_scale(p->root_position, cm);
            sj->nchannels = 6;
            memcpy(sj->channels, root_channels, 6);
            continue;
        }
        const asf_node *pb = &p->nodes[b->parent];
        sj->parent = joint_of[b->parent];
        sj->offset = b->parent == 0 ? vec3_zero() : vec3_scale(pb->dir, pb->length * cm);
        if (b->ndof) {
            sj->nchannels = 3;
            sj->channels[0] = CHAN_ZROT;
            sj->channels[1] = CHAN_YROT;
            sj->channels[2] = CHAN_XROT;
        }
        if (b->first_child < 0) {
            sj->has_end_site = 1;
            sj->end_site = vec3_scale(b->dir, b->length * cm);
        }
    }
}

/* Depth of every bone (root = 1) within SKEL_MAX_DEPTH. */
static int check_depth(asf_parser *p)
{
    for (int i = 1; i < p->nnodes; i++) {
        int depth = 1;
        for (int a = i; a != 0; a = p->nodes[a].parent) depth++;
        if (depth > SKEL_MAX_DEPTH)
            return err_tok(&p->r, &p->nodes[i].parent_tok, "hierarchy is deeper than %d levels at bone '%s'",
                           SKEL_MAX_DEPTH, p->nodes[i].name);
    }
    return 0;
}

int asf_parse(const char *name, const char *text, size_t len, double cm_per_unit_override, asf_skeleton *a,
              diag_sink *d)
{
    memset(a, 0, sizeof *a);
    if (isnan(cm_per_unit_override) || isinf(cm_per_unit_override))
        return diag_error(d, name, 0, 0, "length scale must be a finite number");
    asf_parser p;
    memset(&p, 0, sizeof p);
    reader_init(&p.r, name, text, len, d);
    p.length_unit = 1.0;
    p.degrees = 1;
    p.nodes = calloc(SKEL_MAX_JOINTS, sizeof *p.nodes);
    if (!p.nodes) return diag_error(d, name, 0, 0, "out of memory");
    asf_node *root = &p.nodes[0];
    snprintf(root->name, sizeof root->name, "root");
    root->axis_order[0] = 0, root->axis_order[1] = 1, root->axis_order[2] = 2;
    root->parent = root->first_child = root->last_child = root->next_sibling = -1;
    p.nnodes = 1;
    int rc = parse_sections(&p);
    if (!rc) rc = check_depth(&p);
    if (rc) {
        free(p.nodes);
        return -1;
    }
    int n = p.nnodes;
    a->axis = calloc((size_t)n, sizeof *a->axis);
    a->ndof = calloc((size_t)n, sizeof *a->ndof);
    a->dof = calloc((size_t)n, sizeof *a->dof);
    if (!a->axis || !a->ndof || !a->dof || skel_init(&a->skel, n)) {
        free(p.nodes);
        asf_free(a);
        return diag_error(d, name, 0, 0, "out of memory");
    }
    a->cm_per_unit = cm_per_unit_override > 0 ? cm_per_unit_override : 2.54 / p.length_unit;
    a->angles_in_degrees = p.degrees;
    a->skel.unit_cm = 1.0;
    build_skeleton(&p, a->cm_per_unit, a);
    free(p.nodes);
    return 0;
}

int asf_read_file(const char *path, double cm_per_unit_override, asf_skeleton *a, diag_sink *d)
{
    memset(a, 0, sizeof *a);
    char *text;
    size_t len;
    if (file_read_all(path, ASF_MAX_FILE_BYTES, &text, &len, d)) return -1;
    int rc = asf_parse(path, text, len, cm_per_unit_override, a, d);
    free(text);
    return rc;
}

void asf_free(asf_skeleton *a)
{
    skel_free(&a->skel);
    free(a->axis);
    free(a->ndof);
    free(a->dof);
    memset(a, 0, sizeof *a);
}

/* ------------------------------------------------------------------- AMC */

typedef struct {
    reader r;
    const asf_skeleton *a;
    double angle_scale;
    int nframes, cap, max_frames;
    vec3 *trans;
    quat *rot;
    double (*values)[6];    /* [njoints] this frame's dof values */
    unsigned char *seen;    /* [njoints] */
    int *hint;              /* [njoints] joint on the k-th line of the previous frame */
    int frame_number, lines_in_frame;
} amc_parser;

static int find_joint(amc_parser *p, const token *t)
{
    const skeleton *s = &p->a->skel;
    int k = p->lines_in_frame < s->njoints ? p->lines_in_frame : s->njoints - 1;
    int h = p->hint[k];
    if (h >= 0 && tok_eq_name(t, s->joints[h].name)) return h;
    for (int j = 0; j < s->njoints; j++)
        if (tok_eq_name(t, s->joints[j].name)) return p->hint[k] = j;
    return -1;
}

static int grow_frames(amc_parser *p, const token *at)
{
    int nj = p->a->skel.njoints;
    if (p->nframes < p->cap) return 0;
    if (p->nframes >= p->max_frames)
        return err_tok(&p->r, at, "too many frames (the limit is %d for %d joints)", p->max_frames, nj);
    int cap = p->cap ? p->cap * 2 : 256; /* cap <= max_frames <= 2^25: no overflow */
    if (cap > p->max_frames) cap = p->max_frames;
    vec3 *t = realloc(p->trans, (size_t)cap * nj * sizeof *t);
    if (t) p->trans = t;
    quat *q = t ? realloc(p->rot, (size_t)cap * nj * sizeof *q) : NULL;
    if (q) p->rot = q;
    if (!t || !q) return err_tok(&p->r, at, "out of memory at frame %d", p->frame_number);
    p->cap = cap;
    return 0;
}

/* Checks the frame is complete and converts it; at is where it ended. */
static int finish_frame(amc_parser *p, const token *at)
{
    const asf_skeleton *a = p->a;
    const skeleton *s = &a->skel;
    for (int j = 0; j < s->njoints; j++)
        if (a->ndof[j] && !p->seen[j]) {
            if (at) return err_tok(&p->r, at, "frame %d: bone '%s' is missing", p->frame_number, s->joints[j].name);
            return err_eol(&p->r, "end of file: frame %d: bone '%s' is missing", p->frame_number, s->joints[j].name);
        }
    vec3 *trans = p->trans + (size_t)p->nframes * s->njoints;
    quat *rot = p->rot + (size_t)p->nframes * s->njoints;
    for (int j = 0; j < s->njoints; j++) {
        vec3 t = s->joints[j].offset;
        int axes[6];
        double angles[6];
        int nrot = 0;
        for (int k = 0; k < a->ndof[j]; k++) {
            int ch = a->dof[j][k];
            double v = p->values[j][k];
            if (ch >= CHAN_XROT) {
                axes[nrot] = ch - CHAN_XROT;
                angles[nrot++] = v * p->angle_scale;
            } else {
                t = vec3_set(t, ch - CHAN_XPOS, v * a->cm_per_unit);
            }
        }
        quat c = a->axis[j];
        trans[j] = t;
        rot[j] = quat_normalize(quat_mul(quat_mul(c, rotation_in_order(axes, angles, nrot)), quat_conj(c)));
    }
    p->nframes++;
    memset(p->seen, 0, (size_t)s->njoints);
    return 0;
}

static int parse_bone_line(amc_parser *p, const token *name)
{
    reader *r = &p->r;
    const asf_skeleton *a = p->a;
    int j = find_joint(p, name);
    if (j < 0) return err_tok(r, name, "unknown bone '%s'", TOK(name));
    if (p->seen[j]) return err_tok(r, name, "bone '%s' appears twice in frame %d", TOK(name), p->frame_number);
    p->seen[j] = 1;
    p->lines_in_frame++;
    for (int k = 0; k < a->ndof[j]; k++) {
        token v;
        if (!next_token(r, &v))
            return err_eol(r, "bone '%s' needs %d value%s, got %d", a->skel.joints[j].name, a->ndof[j],
                           a->ndof[j] == 1 ? "" : "s", k);
        if (tok_number(r, &v, 0, &p->values[j][k])) return -1;
    }
    token extra;
    if (next_token(r, &extra))
        return err_tok(r, &extra, "too many values for bone '%s' (it has %d)", a->skel.joints[j].name, a->ndof[j]);
    return 0;
}

static int parse_amc_lines(amc_parser *p)
{
    reader *r = &p->r;
    int in_frames = 0;
    token t;
    int rc;
    while ((rc = next_content_line(r, &t)) > 0) {
        if (t.s[0] == ':') {
            if (in_frames) return err_tok(r, &t, "'%s' after the first frame", TOK(&t));
            if (tok_is(&t, ":degrees"))
                p->angle_scale = GEOM_DEG;
            else if (tok_is(&t, ":radians"))
                p->angle_scale = 1.0;
            else if (!tok_is(&t, ":fully-specified"))
                return err_tok(r, &t, "unknown AMC keyword '%s'", TOK(&t));
            if (expect_eol(r, "the keyword")) return -1;
            continue;
        }
        token more;
        const char *after_first = r->pos;
        if (is_uint(&t) && !next_token(r, &more)) { /* a frame number */
            int number;
            if (tok_uint(r, &t, &number)) return -1;
            if (in_frames) {
                if (number != p->frame_number + 1)
                    return err_tok(r, &t, "frame number %d follows frame %d (expected %d)", number, p->frame_number,
                                   p->frame_number + 1);
                if (finish_frame(p, &t)) return -1;
            }
            if (grow_frames(p, &t)) return -1;
            in_frames = 1;
            p->frame_number = number;
            p->lines_in_frame = 0;
            continue;
        }
        r->pos = after_first;
        if (!in_frames) return err_tok(r, &t, "'%s' before the first frame number", TOK(&t));
        if (parse_bone_line(p, &t)) return -1;
    }
    if (rc < 0) return -1;
    if (!in_frames) return err_eol(r, "end of file: no frames");
    return finish_frame(p, NULL);
}

int amc_parse(const char *name, const char *text, size_t len, const asf_skeleton *a, double fps, motion *m,
              diag_sink *d)
{
    memset(m, 0, sizeof *m);
    if (!(fps > 0) || !isfinite(fps)) return diag_error(d, name, 0, 0, "frame rate must be a positive number");
    int nj = a->skel.njoints;
    amc_parser p;
    memset(&p, 0, sizeof p);
    reader_init(&p.r, name, text, len, d);
    p.a = a;
    p.angle_scale = a->angles_in_degrees ? GEOM_DEG : 1.0;
    p.max_frames = (int)(AMC_MAX_FRAME_JOINTS / (size_t)nj);
    p.values = calloc((size_t)nj, sizeof *p.values);
    p.seen = calloc((size_t)nj, 1);
    p.hint = malloc((size_t)nj * sizeof *p.hint);
    int rc = -1;
    if (!p.values || !p.seen || !p.hint) {
        diag_error(d, name, 0, 0, "out of memory");
    } else {
        for (int j = 0; j < nj; j++) p.hint[j] = -1;
        rc = parse_amc_lines(&p);
    }
    free(p.values);
    free(p.seen);
    free(p.hint);
    if (rc) {
        free(p.trans);
        free(p.rot);
        return -1;
    }
    m->nframes = p.nframes;
    m->njoints = nj;
    m->fps = fps;
    m->trans = p.trans;
    m->rot = p.rot;
    return 0;
}

int amc_read_file(const char *path, const asf_skeleton *a, double fps, motion *m, diag_sink *d)
{
    memset(m, 0, sizeof *m);
    char *text;
    size_t len;
    if (file_read_all(path, AMC_MAX_FILE_BYTES, &text, &len, d)) return -1;
    int rc = amc_parse(path, text, len, a, fps, m, d);
    free(text);
    return rc;
}
