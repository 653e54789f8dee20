/* train_manifest.c — reading training manifests (format in train.h). */
#include "runtime/offline/train_internal.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/fileio.h"

#define MANIFEST_MAX_BYTES ((size_t)1 << 20)

static const struct {
    const char *name;
    size_t offset;
} seg_param_table[] = {
    {"turn_deg", offsetof(seg_params, turn_deg)},
    {"lateral_min_deg", offsetof(seg_params, lateral_min_deg)},
    {"reach_enter_cm", offsetof(seg_params, reach_enter_cm)},
    {"reach_leave_cm", offsetof(seg_params, reach_leave_cm)},
    {"contact_height_on_cm", offsetof(seg_params, contact_height_on_cm)},
    {"contact_height_off_cm", offsetof(seg_params, contact_height_off_cm)},
};

void train_manifest_free(train_manifest *mf)
{
    if (!mf) return;
    for (int i = 0; i < mf->nsources; i++) {
        for (int k = 0; k < mf->sources[i].nglobs; k++) free(mf->sources[i].globs[k]);
        free(mf->sources[i].globs);
        free(mf->sources[i].asf_pattern);
        free(mf->sources[i].map_path);
    }
    free(mf->sources);
    free(mf->actions);
    free(mf->path);
    free(mf->data_root);
    free(mf->target);
    free(mf);
}

/* dir of path + "/" + rel, or rel itself when absolute. */
static char *join_path(const char *base_file_or_dir, int is_file, const char *rel)
{
    if (rel[0] == '/') return strdup(rel);
    size_t n = strlen(base_file_or_dir);
    if (is_file) {
        while (n > 0 && base_file_or_dir[n - 1] != '/') n--;
    }
    size_t len = n + strlen(rel) + 2;
    char *out = malloc(len);
    if (!out) return NULL;
    if (n == 0) snprintf(out, len, "%s", rel);
    else if (base_file_or_dir[n - 1] == '/' || !is_file) snprintf(out, len, "%.*s%s%s", (int)n, base_file_or_dir,
                                                                    base_file_or_dir[n - 1] == '/' ? "" : "/", rel);
    else snprintf(out, len, "%.*s/%s", (int)n, base_file_or_dir, rel);
    return out;
}

char *train_data_path(const train_manifest *mf, const char *rel) { return join_path(mf->data_root, 0, rel); }

static int split_words(char *line, char **words, int max)
{
    int n = 0;
    char *p = line;
    while (*p && n < max) {
        while (*p && isspace((unsigned char)*p)) p++;
        if (!*p) break;
        words[n++] = p;
        while (*p && !isspace((unsigned char)*p)) p++;
        if (*p) *p++ = 0;
    }
    while (*p && isspace((unsigned char)*p)) p++;
    return *p ? -1 : n; /* -1: too many words */
}

static int parse_number(const char *s, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

static int parse_int(const char *s, int lo, int hi, int *out)
{
    double v;
    if (parse_number(s, &v) || v != (int)v || v < lo || v > hi) return -1;
    *out = (int)v;
    return 0;
}

static int copy_name(char *dst, const char *src)
{
    size_t n = strlen(src);
    if (n == 0 || n >= TRAIN_ACTION_MAX) return -1;
    for (size_t i = 0; i < n; i++)
        if (!isalnum((unsigned char)src[i])) return -1;
    memcpy(dst, src, n + 1);
    return 0;
}

typedef struct {
    train_manifest *mf;
    const char *file;
    int line;
    diag_sink *d;
} parser;

static int perr(parser *p, const char *msg, const char *word)
{
    return diag_error(p->d, p->file, p->line, 0, "%s%s%s%s", msg, word ? " '" : "", word ? word : "",
                      word ? "'" : "");
}

static void *grow(void *arr, int count, size_t elem)
{
    return realloc(arr, (size_t)(count + 1) * elem);
}

static int parse_action(parser *p, char **w, int n)
{
    train_manifest *mf = p->mf;
    if (n < 3) return perr(p, "expected 'action NAME walk|reach [PARAM=VALUE ...]'", NULL);
    train_action *na = grow(mf->actions, mf->nactions, sizeof *mf->actions);
    if (!na) return perr(p, "out of memory", NULL);
    mf->actions = na;
    train_action *a = &mf->actions[mf->nactions];
    memset(a, 0, sizeof *a);
    if (copy_name(a->name, w[1])) return perr(p, "bad action name (letters and digits)", w[1]);
    for (int i = 0; i < mf->nactions; i++)
        if (strcmp(mf->actions[i].name, a->name) == 0) return perr(p, "action declared twice:", w[1]);
    if (strcmp(w[2], "walk") == 0) a->rule = TRAIN_RULE_WALK;
    else if (strcmp(w[2], "reach") == 0) a->rule = TRAIN_RULE_REACH;
    else return perr(p, "unknown segmentation rule (walk or reach):", w[2]);
    seg_params_default(&a->params);
    for (int i = 3; i < n; i++) {
        char *eq = strchr(w[i], '=');
        double v;
        if (!eq) return perr(p, "expected PARAM=VALUE, got", w[i]);
        *eq = 0;
        size_t k = 0, nk = sizeof seg_param_table / sizeof seg_param_table[0];
        while (k < nk && strcmp(seg_param_table[k].name, w[i]) != 0) k++;
        if (k == nk) return perr(p, "unknown segmentation parameter", w[i]);
        if (parse_number(eq + 1, &v) || v < 0) return perr(p, "bad value for", w[i]);
        *(double *)((char *)&a->params + seg_param_table[k].offset) = v;
    }
    mf->nactions++;
    return 0;
}

static int parse_source_line(parser *p, train_source *s, char **w, int n)
{
    if (n != 2) return perr(p, "expected one value after", w[0]);
    if (strcmp(w[0], "format") == 0) {
        if (strcmp(w[1], "bvh") == 0) s->format = TRAIN_FORMAT_BVH;
        else if (strcmp(w[1], "amc") == 0) s->format = TRAIN_FORMAT_AMC;
        else return perr(p, "unknown format (bvh or amc):", w[1]);
    } else if (strcmp(w[0], "files") == 0) {
        char **ng = grow(s->globs, s->nglobs, sizeof *s->globs);
        if (!ng) return perr(p, "out of memory", NULL);
        s->globs = ng;
        if (!(s->globs[s->nglobs] = strdup(w[1]))) return perr(p, "out of memory", NULL);
        s->nglobs++;
    } else if (strcmp(w[0], "asf") == 0) {
        free(s->asf_pattern);
        if (!(s->asf_pattern = strdup(w[1]))) return perr(p, "out of memory", NULL);
    } else if (strcmp(w[0], "map") == 0) {
        free(s->map_path);
        if (!(s->map_path = join_path(p->file, 1, w[1]))) return perr(p, "out of memory", NULL);
    } else if (strcmp(w[0], "unit_cm") == 0) {
        if (parse_number(w[1], &s->unit_cm) || s->unit_cm < 0) return perr(p, "bad unit_cm", w[1]);
    } else if (strcmp(w[0], "fps") == 0) {
        if (parse_number(w[1], &s->fps) || s->fps <= 0 || s->fps > 10000) return perr(p, "bad fps", w[1]);
    } else if (strcmp(w[0], "drop_first") == 0) {
        if (parse_int(w[1], 0, 1000000, &s->drop_first)) return perr(p, "bad drop_first", w[1]);
    } else if (strcmp(w[0], "action") == 0) {
        int k = 0;
        while (k < p->mf->nactions && strcmp(p->mf->actions[k].name, w[1]) != 0) k++;
        if (k == p->mf->nactions) return perr(p, "action not declared (before the source):", w[1]);
        s->action = k;
    } else {
        return perr(p, "unknown source setting", w[0]);
    }
    return 0;
}

static int parse_global(parser *p, char **w, int n, int *handled)
{
    train_manifest *mf = p->mf;
    *handled = 1;
    const char *k = w[0];
    if (strcmp(k, "data_root") == 0 || strcmp(k, "target") == 0) {
        if (n != 2) return perr(p, "expected one path after", k);
        char **dst = k[0] == 'd' ? &mf->data_root : &mf->target;
        if (k[0] == 'd' && mf->data_root_fixed) return 0;
        free(*dst);
        *dst = k[0] == 'd' ? join_path(p->file, 1, w[1]) : strdup(w[1]);
        return *dst ? 0 : perr(p, "out of memory", NULL);
    }
    struct {
        const char *name;
        double *dst;
        double lo, hi;
    } reals[] = {{"fps", &mf->fps, 1, 1000},
                 {"spatial_tolerance_cm", &mf->spatial_tolerance_cm, 0, 100},
                 {"recon_tolerance_cm", &mf->recon_tolerance_cm, 0, 100},
                 {"recon_tolerance_time", &mf->recon_tolerance_time, 0, 1},
                 {"temporal_tolerance", &mf->temporal_tolerance, 0, 1},
                 {"variance", &mf->variance, 0.5, 1}};
    for (size_t i = 0; i < sizeof reals / sizeof reals[0]; i++)
        if (strcmp(k, reals[i].name) == 0) {
            double v;
            if (n != 2 || parse_number(w[1], &v) || v <= reals[i].lo || v > reals[i].hi)
                return perr(p, "bad value for", k);
            *reals[i].dst = v;
            return 0;
        }
    struct {
        const char *name;
        int *dst, lo, hi;
    } ints[] = {{"max_samples", &mf->max_samples, 2, 1000000},
                {"min_samples", &mf->min_samples, 2, 1000000},
                {"gmm_kmax", &mf->gmm_kmax, 1, 64}};
    for (size_t i = 0; i < sizeof ints / sizeof ints[0]; i++)
        if (strcmp(k, ints[i].name) == 0) {
            if (n != 2 || parse_int(w[1], ints[i].lo, ints[i].hi, ints[i].dst)) return perr(p, "bad value for", k);
            return 0;
        }
    if (strcmp(k, "seed") == 0) {
        double v;
        if (n != 2 || parse_number(w[1], &v) || v < 0 || v != (double)(unsigned long long)v)
            return perr(p, "bad seed", w[1]);
        mf->seed = (uint64_t)v;
        return 0;
    }
    if (strcmp(k, "action") == 0) return parse_action(p, w, n);
    *handled = 0;
    return 0;
}

static int check_source(parser *p, const train_source *s)
{
    if (!s) return 0;
    if (s->nglobs == 0) return diag_error(p->d, p->file, s->line, 0, "source %s has no 'files'", s->name);
    if (s->action < 0) return diag_error(p->d, p->file, s->line, 0, "source %s has no 'action'", s->name);
    if (s->format == TRAIN_FORMAT_AMC && !s->asf_pattern)
        return diag_error(p->d, p->file, s->line, 0, "source %s: amc needs 'asf'", s->name);
    return 0;
}

int train_manifest_read(const char *path, const char *mocap_root, train_manifest **out, diag_sink *d)
{
    *out = NULL;
    char *text;
    size_t len;
    if (file_read_all(path, MANIFEST_MAX_BYTES, &text, &len, d)) return -1;
    train_manifest *mf = calloc(1, sizeof *mf);
    if (!mf) {
        free(text);
        return diag_error(d, path, 0, 0, "out of memory");
    }
    mf->path = strdup(path);
    mf->fps = MODEL_FPS;
    mf->max_samples = 500;
    mf->min_samples = 5;
    mf->spatial_tolerance_cm = 0.3;
    mf->recon_tolerance_cm = 1.5;
    mf->recon_tolerance_time = 0.05;
    mf->temporal_tolerance = 0.03;
    mf->variance = 0.95;
    mf->gmm_kmax = 8;
    mf->seed = 1;
    if (mocap_root) {
        mf->data_root = strdup(mocap_root);
        mf->data_root_fixed = 1;
    }
    parser p = {mf, path, 0, d};
    int rc = mf->path ? 0 : perr(&p, "out of memory", NULL);
    train_source *cur = NULL;
    char *line = text;
    while (!rc && line && *line) {
        char *next = strchr(line, '\n');
        if (next) *next++ = 0;
        p.line++;
        char *hash = strchr(line, '#');
        if (hash) *hash = 0;
        char *w[64];
        int n = split_words(line, w, 64);
        line = next;
        if (n < 0) {
            rc = perr(&p, "too many words on the line", NULL);
            break;
        }
        if (n == 0) continue;
        if (strcmp(w[0], "source") == 0) {
            if (n != 2) {
                rc = perr(&p, "expected 'source NAME'", NULL);
                break;
            }
            if ((rc = check_source(&p, cur))) break;
            train_source *ns = grow(mf->sources, mf->nsources, sizeof *mf->sources);
            if (!ns) {
                rc = perr(&p, "out of memory", NULL);
                break;
            }
            mf->sources = ns;
            cur = &mf->sources[mf->nsources++];
            memset(cur, 0, sizeof *cur);
            snprintf(cur->name, sizeof cur->name, "%s", w[1]);
            cur->action = -1;
            cur->line = p.line;
            continue;
        }
        if (cur) {
            if (strcmp(w[0], "action") == 0 && n > 2) {
                rc = perr(&p, "'action NAME RULE' must come before the sources", NULL);
                break;
            }
            rc = parse_source_line(&p, cur, w, n);
            continue;
        }
        int handled;
        rc = parse_global(&p, w, n, &handled);
        if (!rc && !handled) rc = perr(&p, "unknown directive", w[0]);
    }
    if (!rc) rc = check_source(&p, cur);
    if (!rc && !mf->data_root) rc = diag_error(d, path, 0, 0, "no data_root (and no --mocap)");
    if (!rc && !mf->target) rc = diag_error(d, path, 0, 0, "no target skeleton");
    if (!rc && mf->nsources == 0) rc = diag_error(d, path, 0, 0, "no sources");
    free(text);
    if (rc) {
        train_manifest_free(mf);
        return -1;
    }
    *out = mf;
    return 0;
}
