/* model_store.c — the SQLite model file (schema in model_store.h). */
#include "runtime/synth/model_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char schema_sql[] =
    "CREATE TABLE schema_version(version INTEGER NOT NULL);\n"
    "CREATE TABLE model(fps REAL NOT NULL, root_joint INTEGER NOT NULL, unit_cm REAL NOT NULL,"
    " njoints INTEGER NOT NULL);\n"
    "CREATE TABLE skeleton(joint INTEGER PRIMARY KEY, name TEXT NOT NULL, parent INTEGER NOT NULL,"
    " offset BLOB NOT NULL, channels BLOB, end_site BLOB);\n"
    "CREATE TABLE primitive(prim INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, action TEXT NOT NULL,"
    " primitive TEXT NOT NULL, type TEXT NOT NULL, nframes INTEGER NOT NULL, ndims INTEGER NOT NULL,"
    " ncoefs INTEGER NOT NULL, nspatial INTEGER NOT NULL, ntcoefs INTEGER NOT NULL, ntemporal INTEGER NOT NULL,"
    " temporal_scale REAL NOT NULL);\n"
    "CREATE TABLE mean(prim INTEGER NOT NULL, part TEXT NOT NULL, data BLOB NOT NULL, PRIMARY KEY(prim, part));\n"
    "CREATE TABLE basis(prim INTEGER NOT NULL, part TEXT NOT NULL, ncomp INTEGER NOT NULL, data BLOB,"
    " PRIMARY KEY(prim, part));\n"
    "CREATE TABLE label(prim INTEGER NOT NULL, idx INTEGER NOT NULL, name TEXT NOT NULL, time REAL NOT NULL,"
    " PRIMARY KEY(prim, idx));\n"
    "CREATE TABLE gmm(prim INTEGER NOT NULL, component INTEGER NOT NULL, weight REAL NOT NULL,"
    " mean BLOB NOT NULL, chol BLOB NOT NULL, PRIMARY KEY(prim, component));\n"
    "CREATE TABLE tree(prim INTEGER NOT NULL, node INTEGER NOT NULL, first_child INTEGER NOT NULL,"
    " nchildren INTEGER NOT NULL, first_sample INTEGER NOT NULL, nsamples INTEGER NOT NULL, mean BLOB NOT NULL,"
    " PRIMARY KEY(prim, node));\n"
    "CREATE TABLE tree_samples(prim INTEGER PRIMARY KEY, nsamples INTEGER NOT NULL, data BLOB NOT NULL);\n"
    "CREATE TABLE graph(from_prim INTEGER NOT NULL, to_prim INTEGER NOT NULL, PRIMARY KEY(from_prim, to_prim));\n"
    "CREATE TABLE statistics(prim INTEGER PRIMARY KEY, nsamples INTEGER NOT NULL, gmm_k INTEGER NOT NULL,"
    " aic REAL NOT NULL, bic REAL NOT NULL, mean_loglik REAL NOT NULL, loglik_p5 REAL NOT NULL, median_step_cm REAL NOT NULL,"
    " median_heading_deg REAL NOT NULL, median_frames REAL NOT NULL, ncontacts INTEGER NOT NULL,"
    " contact_min BLOB NOT NULL, contact_max BLOB NOT NULL);\n";

/* ------------------------------------------------------------ blobs */

static void put_le(unsigned char *out, double v)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    for (int i = 0; i < 8; i++) out[i] = (unsigned char)(u >> (8 * i));
}

static double get_le(const unsigned char *in)
{
    uint64_t u = 0;
    for (int i = 0; i < 8; i++) u |= (uint64_t)in[i] << (8 * i);
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

typedef struct {
    sqlite3 *db;
    const char *file;
    diag_sink *d;
    unsigned char *buf; /* blob encoding scratch */
    size_t cap;
} store;

static int db_error(store *s, const char *what)
{
    return diag_error(s->d, s->file, 0, 0, "model store: %s: %s", what, sqlite3_errmsg(s->db));
}

static int bind_doubles(store *s, sqlite3_stmt *st, int col, const double *v, size_t n)
{
    if (n * 8 > s->cap) {
        unsigned char *nb = realloc(s->buf, n * 8);
        if (!nb) return diag_error(s->d, s->file, 0, 0, "out of memory writing the model");
        s->buf = nb;
        s->cap = n * 8;
    }
    for (size_t i = 0; i < n; i++) put_le(s->buf + 8 * i, v[i]);
    return sqlite3_bind_blob(st, col, s->buf, (int)(n * 8), SQLITE_TRANSIENT) == SQLITE_OK ? 0
                                                                                       : db_error(s, "bind");
}

static int bind_vec3(store *s, sqlite3_stmt *st, int col, vec3 v)
{
    double a[3] = {v.x, v.y, v.z};
    return bind_doubles(s, st, col, a, 3);
}

/* Reads a blob of exactly n doubles. */
static int column_doubles(store *s, sqlite3_stmt *st, int col, double *out, size_t n, const char *what)
{
    const unsigned char *b = sqlite3_column_blob(st, col);
    size_t len = (size_t)sqlite3_column_bytes(st, col);
    if (len != n * 8 || (n > 0 && !b))
        return diag_error(s->d, s->file, 0, 0, "model store: %s holds %zu bytes, expected %zu", what, len, n * 8);
    for (size_t i = 0; i < n; i++) out[i] = get_le(b + 8 * i);
    return 0;
}

static int column_vec3(store *s, sqlite3_stmt *st, int col, vec3 *v, const char *what)
{
    double a[3];
    if (column_doubles(s, st, col, a, 3, what)) return -1;
    *v = vec3_make(a[0], a[1], a[2]);
    return 0;
}

static int column_text(store *s, sqlite3_stmt *st, int col, char *out, size_t size, const char *what)
{
    const unsigned char *t = sqlite3_column_text(st, col);
    if (!t || strlen((const char *)t) >= size)
        return diag_error(s->d, s->file, 0, 0, "model store: %s is missing or too long", what);
    snprintf(out, size, "%s", (const char *)t);
    return 0;
}

/* Runs a prepared statement to completion and resets it. */
static int step_done(store *s, sqlite3_stmt *st, const char *what)
{
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    return rc == SQLITE_DONE ? 0 : db_error(s, what);
}

static int prepare(store *s, sqlite3_stmt **st, const char *sql)
{
    return sqlite3_prepare_v2(s->db, sql, -1, st, NULL) == SQLITE_OK ? 0 : db_error(s, "prepare");
}

/* A query about one primitive: its single parameter is the primitive index. */
static int prepare_prim(store *s, sqlite3_stmt **st, const char *sql, int prim)
{
    if (prepare(s, st, sql)) return -1;
    sqlite3_bind_int(*st, 1, prim);
    return 0;
}

/* ------------------------------------------------------------ save */

static int save_skeleton(store *s, const motion_model *m)
{
    sqlite3_stmt *st;
    if (prepare(s, &st, "INSERT INTO model VALUES(?,?,?,?)")) return -1;
    sqlite3_bind_double(st, 1, m->fps);
    sqlite3_bind_int(st, 2, m->root_joint);
    sqlite3_bind_double(st, 3, m->skel.unit_cm);
    sqlite3_bind_int(st, 4, m->skel.njoints);
    int rc = step_done(s, st, "model");
    sqlite3_finalize(st);
    if (rc || prepare(s, &st, "INSERT INTO skeleton VALUES(?,?,?,?,?,?)")) return -1;
    for (int j = 0; !rc && j < m->skel.njoints; j++) {
        const skel_joint *jt = &m->skel.joints[j];
        sqlite3_bind_int(st, 1, j);
        sqlite3_bind_text(st, 2, jt->name, -1, SQLITE_STATIC);
        sqlite3_bind_int(st, 3, jt->parent);
        rc = bind_vec3(s, st, 4, jt->offset);
        if (!rc && jt->nchannels > 0) sqlite3_bind_blob(st, 5, jt->channels, jt->nchannels, SQLITE_STATIC);
        if (!rc && jt->has_end_site) rc = bind_vec3(s, st, 6, jt->end_site);
        if (!rc) rc = step_done(s, st, "skeleton");
    }
    sqlite3_finalize(st);
    return rc;
}

static int save_array(store *s, sqlite3_stmt *mean_st, sqlite3_stmt *basis_st, int prim, const char *part,
                      const double *mean, size_t len, const double *comp, int ncomp)
{
    sqlite3_bind_int(mean_st, 1, prim);
    sqlite3_bind_text(mean_st, 2, part, -1, SQLITE_STATIC);
    if (bind_doubles(s, mean_st, 3, mean, len) || step_done(s, mean_st, "mean")) return -1;
    sqlite3_bind_int(basis_st, 1, prim);
    sqlite3_bind_text(basis_st, 2, part, -1, SQLITE_STATIC);
    sqlite3_bind_int(basis_st, 3, ncomp);
    if (ncomp > 0 && bind_doubles(s, basis_st, 4, comp, len * ncomp)) return -1;
    return step_done(s, basis_st, "basis");
}

enum { ST_PRIM, ST_MEAN, ST_BASIS, ST_LABEL, ST_GMM, ST_TREE, ST_TREE_SAMPLES, ST_STATS, ST_COUNT };

static int save_prim(store *s, sqlite3_stmt **st, const model_primitive *p, int i)
{
    sqlite3_stmt *q = st[ST_PRIM];
    sqlite3_bind_int(q, 1, i);
    sqlite3_bind_text(q, 2, p->name, -1, SQLITE_STATIC);
    sqlite3_bind_text(q, 3, p->action, -1, SQLITE_STATIC);
    sqlite3_bind_text(q, 4, p->primitive, -1, SQLITE_STATIC);
    sqlite3_bind_text(q, 5, model_prim_type_name(p->type), -1, SQLITE_STATIC);
    const int counts[] = {p->nframes, p->ndims, p->ncoefs, p->nspatial, p->ntcoefs, p->ntemporal};
    for (int k = 0; k < 6; k++) sqlite3_bind_int(q, 6 + k, counts[k]);
    sqlite3_bind_double(q, 12, p->temporal_scale);
    if (step_done(s, q, "primitive")) return -1;
    if (save_array(s, st[ST_MEAN], st[ST_BASIS], i, "spatial", p->spatial_mean, (size_t)p->ncoefs * p->ndims,
                   p->spatial_comp, p->nspatial) ||
        save_array(s, st[ST_MEAN], st[ST_BASIS], i, "temporal", p->temporal_mean, (size_t)p->ntcoefs,
                   p->temporal_comp, p->ntemporal))
        return -1;
    for (int l = 0; l < p->nlabels; l++) {
        q = st[ST_LABEL];
        sqlite3_bind_int(q, 1, i);
        sqlite3_bind_int(q, 2, l);
        sqlite3_bind_text(q, 3, p->labels[l].name, -1, SQLITE_STATIC);
        sqlite3_bind_double(q, 4, p->labels[l].time);
        if (step_done(s, q, "label")) return -1;
    }
    const gmm *g = &p->density;
    for (int c = 0; c < g->k; c++) {
        q = st[ST_GMM];
        sqlite3_bind_int(q, 1, i);
        sqlite3_bind_int(q, 2, c);
        sqlite3_bind_double(q, 3, g->weights[c]);
        if (bind_doubles(s, q, 4, g->means + (size_t)c * g->d, (size_t)g->d) ||
            bind_doubles(s, q, 5, g->chol + (size_t)c * g->d * g->d, (size_t)g->d * g->d) || step_done(s, q, "gmm"))
            return -1;
    }
    const cluster_tree *t = &p->tree;
    for (int n = 0; n < t->nnodes; n++) {
        const cluster_node *nd = &t->nodes[n];
        q = st[ST_TREE];
        sqlite3_bind_int(q, 1, i);
        sqlite3_bind_int(q, 2, n);
        sqlite3_bind_int(q, 3, nd->first_child);
        sqlite3_bind_int(q, 4, nd->nchildren);
        sqlite3_bind_int(q, 5, nd->first_sample);
        sqlite3_bind_int(q, 6, nd->nsamples);
        if (bind_doubles(s, q, 7, t->means + (size_t)n * t->dim, (size_t)t->dim) || step_done(s, q, "tree"))
            return -1;
    }
    q = st[ST_TREE_SAMPLES];
    sqlite3_bind_int(q, 1, i);
    sqlite3_bind_int(q, 2, t->nsamples);
    if (bind_doubles(s, q, 3, t->samples, (size_t)t->nsamples * t->dim) || step_done(s, q, "tree samples"))
        return -1;
    const model_stats *ps = &p->stats;
    q = st[ST_STATS];
    sqlite3_bind_int(q, 1, i);
    sqlite3_bind_int(q, 2, ps->nsamples);
    sqlite3_bind_int(q, 3, ps->gmm_k);
    const double reals[] = {ps->aic, ps->bic, ps->mean_loglik, ps->loglik_p5, ps->median_step_cm,
                            ps->median_heading_deg, ps->median_frames};
    for (int k = 0; k < 7; k++) sqlite3_bind_double(q, 4 + k, reals[k]);
    sqlite3_bind_int(q, 11, ps->ncontacts);
    if (bind_vec3(s, q, 12, ps->contact_min_cm) || bind_vec3(s, q, 13, ps->contact_max_cm) ||
        step_done(s, q, "statistics"))
        return -1;
    return 0;
}

static const char *const insert_sql[ST_COUNT] = {
    "INSERT INTO primitive VALUES(?,?,?,?,?,?,?,?,?,?,?,?)",
    "INSERT INTO mean VALUES(?,?,?)",
    "INSERT INTO basis VALUES(?,?,?,?)",
    "INSERT INTO label VALUES(?,?,?,?)",
    "INSERT INTO gmm VALUES(?,?,?,?,?)",
    "INSERT INTO tree VALUES(?,?,?,?,?,?,?)",
    "INSERT INTO tree_samples VALUES(?,?,?)",
    "INSERT INTO statistics VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?)",
};

static int save_contents(store *s, const motion_model *m)
{
    char *err = NULL;
    char sql[128];
    snprintf(sql, sizeof sql, "INSERT INTO schema_version VALUES(%d);", MODEL_STORE_VERSION);
    if (sqlite3_exec(s->db,
                     "PRAGMA page_size=4096; PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;"
                     " BEGIN;",
                     NULL, NULL, &err) != SQLITE_OK ||
        sqlite3_exec(s->db, schema_sql, NULL, NULL, &err) != SQLITE_OK ||
        sqlite3_exec(s->db, sql, NULL, NULL, &err) != SQLITE_OK) {
        diag_error(s->d, s->file, 0, 0, "model store: %s", err ? err : "schema");
        sqlite3_free(err);
        return -1;
    }
    if (save_skeleton(s, m)) return -1;
    sqlite3_stmt *st[ST_COUNT] = {0};
    int rc = 0;
    for (int k = 0; !rc && k < ST_COUNT; k++) rc = prepare(s, &st[k], insert_sql[k]);
    for (int i = 0; !rc && i < m->nprims; i++) rc = save_prim(s, st, &m->prims[i], i);
    for (int k = 0; k < ST_COUNT; k++) sqlite3_finalize(st[k]);
    sqlite3_stmt *g;
    if (rc || prepare(s, &g, "INSERT INTO graph VALUES(?,?)")) return -1;
    for (int e = 0; !rc && e < m->nedges; e++) {
        sqlite3_bind_int(g, 1, m->edges[e].from);
        sqlite3_bind_int(g, 2, m->edges[e].to);
        rc = step_done(s, g, "graph");
    }
    sqlite3_finalize(g);
    if (rc) return -1;
    if (sqlite3_exec(s->db, "COMMIT;", NULL, NULL, &err) != SQLITE_OK) {
        diag_error(s->d, s->file, 0, 0, "model store: commit: %s", err ? err : "?");
        sqlite3_free(err);
        return -1;
    }
    return 0;
}

static int fsync_path(const char *path)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0) return -1;
    int rc = fsync(fd);
    close(fd);
    return rc;
}

int model_save(const char *path, const motion_model *m, diag_sink *d)
{
    if (model_validate(m, path, d)) return -1;
    size_t n = strlen(path);
    char *tmp = malloc(n + 16);
    if (!tmp) return diag_error(d, path, 0, 0, "out of memory");
    snprintf(tmp, n + 16, "%s.tmpXXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        free(tmp);
        return diag_error(d, path, 0, 0, "cannot create a temporary file beside the model");
    }
    close(fd);
    store s = {NULL, path, d, NULL, 0};
    int rc = sqlite3_open_v2(tmp, &s.db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK ? 0 : db_error(&s, "open");
    if (!rc) rc = save_contents(&s, m);
    if (s.db && sqlite3_close(s.db) != SQLITE_OK && !rc) rc = diag_error(d, path, 0, 0, "model store: close failed");
    free(s.buf);
    if (!rc && (chmod(tmp, 0644) != 0 || fsync_path(tmp) != 0 || rename(tmp, path) != 0))
        rc = diag_error(d, path, 0, 0, "cannot write the model file");
    if (rc) unlink(tmp);
    free(tmp);
    return rc;
}

/* ------------------------------------------------------------ load */

static int query_int(store *s, const char *sql, int *out)
{
    sqlite3_stmt *st;
    if (prepare(s, &st, sql)) return -1;
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) *out = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    return rc == SQLITE_ROW ? 0 : diag_error(s->d, s->file, 0, 0, "model store: no result for '%s'", sql);
}

static int load_skeleton(store *s, motion_model *m)
{
    sqlite3_stmt *st;
    int nj = 0;
    if (prepare(s, &st, "SELECT fps, root_joint, unit_cm, njoints FROM model")) return -1;
    if (sqlite3_step(st) != SQLITE_ROW) {
        sqlite3_finalize(st);
        return diag_error(s->d, s->file, 0, 0, "model store: the model table is empty");
    }
    m->fps = sqlite3_column_double(st, 0);
    m->root_joint = sqlite3_column_int(st, 1);
    double unit = sqlite3_column_double(st, 2);
    nj = sqlite3_column_int(st, 3);
    sqlite3_finalize(st);
    if (nj < 1 || nj > SKEL_MAX_JOINTS) return diag_error(s->d, s->file, 0, 0, "model store: %d joints", nj);
    if (skel_init(&m->skel, nj)) return diag_error(s->d, s->file, 0, 0, "out of memory");
    m->skel.unit_cm = unit;
    if (prepare(s, &st, "SELECT joint, name, parent, offset, channels, end_site FROM skeleton ORDER BY joint"))
        return -1;
    int j = 0, rc = 0;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        if (j >= nj || sqlite3_column_int(st, 0) != j) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: skeleton rows do not match %d joints", nj);
            break;
        }
        skel_joint *jt = &m->skel.joints[j];
        jt->parent = sqlite3_column_int(st, 2);
        int nch = sqlite3_column_bytes(st, 4);
        const unsigned char *ch = sqlite3_column_blob(st, 4);
        rc = column_text(s, st, 1, jt->name, sizeof jt->name, "joint name") ||
             column_vec3(s, st, 3, &jt->offset, "joint offset");
        if (!rc && (nch > 6 || (nch > 0 && !ch)))
            rc = diag_error(s->d, s->file, 0, 0, "model store: joint %d has %d channels", j, nch);
        for (int k = 0; !rc && k < nch; k++) {
            if (ch[k] > CHAN_ZROT) rc = diag_error(s->d, s->file, 0, 0, "model store: bad channel of joint %d", j);
            jt->channels[k] = ch[k];
        }
        jt->nchannels = nch;
        if (!rc && sqlite3_column_type(st, 5) != SQLITE_NULL) {
            jt->has_end_site = 1;
            rc = column_vec3(s, st, 5, &jt->end_site, "end site");
        }
        j++;
    }
    sqlite3_finalize(st);
    if (!rc && j != nj) rc = diag_error(s->d, s->file, 0, 0, "model store: %d of %d skeleton joints", j, nj);
    return rc;
}

static int parse_type(const char *t, model_prim_type *out)
{
    for (int k = MODEL_PRIM_START; k <= MODEL_PRIM_END; k++)
        if (strcmp(t, model_prim_type_name((model_prim_type)k)) == 0) {
            *out = (model_prim_type)k;
            return 0;
        }
    return -1;
}

static int load_arrays(store *s, model_primitive *p, int i)
{
    sqlite3_stmt *st;
    if (prepare_prim(s, &st,
                     "SELECT m.part, m.data, b.ncomp, b.data FROM mean m JOIN basis b USING(prim, part)"
                     " WHERE prim = ? ORDER BY m.part",
                     i))
        return -1;
    int rc = 0, seen = 0;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        const char *part = (const char *)sqlite3_column_text(st, 0);
        int spatial = part && strcmp(part, "spatial") == 0;
        if (!part || (!spatial && strcmp(part, "temporal") != 0)) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s has an unknown basis part", p->name);
            break;
        }
        size_t len = spatial ? (size_t)p->ncoefs * p->ndims : (size_t)p->ntcoefs;
        int ncomp = spatial ? p->nspatial : p->ntemporal;
        if (sqlite3_column_int(st, 2) != ncomp)
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s: basis size mismatch", p->name);
        if (!rc) rc = column_doubles(s, st, 1, spatial ? p->spatial_mean : p->temporal_mean, len, "mean");
        if (!rc && ncomp > 0)
            rc = column_doubles(s, st, 3, spatial ? p->spatial_comp : p->temporal_comp, len * ncomp, "basis");
        seen |= spatial ? 1 : 2;
    }
    sqlite3_finalize(st);
    if (!rc && seen != 3) rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s lacks a basis", p->name);
    return rc;
}

static int load_labels_gmm(store *s, model_primitive *p, int i)
{
    sqlite3_stmt *st;
    int rc = 0;
    if (prepare_prim(s, &st, "SELECT name, time FROM label WHERE prim = ? ORDER BY idx", i)) return -1;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        if (p->nlabels >= MODEL_MAX_LABELS) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s has too many labels", p->name);
            break;
        }
        model_label *l = &p->labels[p->nlabels++];
        rc = column_text(s, st, 0, l->name, sizeof l->name, "label name");
        l->time = sqlite3_column_double(st, 1);
    }
    sqlite3_finalize(st);
    if (rc) return -1;
    gmm *g = &p->density;
    int c = 0;
    if (prepare_prim(s, &st, "SELECT component, weight, mean, chol FROM gmm WHERE prim = ? ORDER BY component", i))
        return -1;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        if (c >= g->k || sqlite3_column_int(st, 0) != c) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s: GMM rows do not match", p->name);
            break;
        }
        g->weights[c] = sqlite3_column_double(st, 1);
        rc = column_doubles(s, st, 2, g->means + (size_t)c * g->d, (size_t)g->d, "GMM mean") ||
             column_doubles(s, st, 3, g->chol + (size_t)c * g->d * g->d, (size_t)g->d * g->d, "GMM factor");
        c++;
    }
    sqlite3_finalize(st);
    if (!rc && c != g->k) rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s: GMM rows", p->name);
    return rc;
}

static int load_tree(store *s, model_primitive *p, int i, int nnodes)
{
    sqlite3_stmt *st;
    int dim = model_latent_dim(p), nsamples = 0, rc = 0, n = 0;
    if (prepare_prim(s, &st, "SELECT nsamples FROM tree_samples WHERE prim = ?", i)) return -1;
    if (sqlite3_step(st) == SQLITE_ROW) nsamples = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    if (nsamples < 1 || nsamples > 10000000)
        return diag_error(s->d, s->file, 0, 0, "model store: primitive %s: %d tree samples", p->name, nsamples);
    cluster_tree *t = &p->tree;
    if (cluster_tree_alloc(t, nnodes, nsamples, dim, s->d)) return -1;
    if (prepare_prim(s, &st, "SELECT data FROM tree_samples WHERE prim = ?", i)) return -1;
    rc = sqlite3_step(st) == SQLITE_ROW ? column_doubles(s, st, 0, t->samples, (size_t)nsamples * dim, "tree samples")
                                        : db_error(s, "tree samples");
    sqlite3_finalize(st);
    if (rc || prepare_prim(s, &st,
                           "SELECT node, first_child, nchildren, first_sample, nsamples, mean FROM tree WHERE prim = ?"
                           " ORDER BY node",
                           i))
        return -1;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        if (n >= t->nnodes || sqlite3_column_int(st, 0) != n) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s: tree rows do not match", p->name);
            break;
        }
        cluster_node *nd = &t->nodes[n];
        nd->first_child = sqlite3_column_int(st, 1);
        nd->nchildren = sqlite3_column_int(st, 2);
        nd->first_sample = sqlite3_column_int(st, 3);
        nd->nsamples = sqlite3_column_int(st, 4);
        if (nd->nchildren > t->max_children) t->max_children = nd->nchildren; /* as the builder sets it */
        rc = column_doubles(s, st, 5, t->means + (size_t)n * dim, (size_t)dim, "tree mean");
        n++;
    }
    sqlite3_finalize(st);
    if (!rc && n != t->nnodes) rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s: tree rows", p->name);
    return rc;
}

static int load_stats(store *s, model_primitive *p, int i)
{
    sqlite3_stmt *st;
    if (prepare_prim(s, &st,
                     "SELECT nsamples, gmm_k, aic, bic, mean_loglik, loglik_p5, median_step_cm, median_heading_deg,"
                     " median_frames,"
                     " ncontacts, contact_min, contact_max FROM statistics WHERE prim = ?",
                     i))
        return -1;
    int rc;
    if (sqlite3_step(st) != SQLITE_ROW) {
        rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s has no statistics", p->name);
    } else {
        model_stats *ps = &p->stats;
        ps->nsamples = sqlite3_column_int(st, 0);
        ps->gmm_k = sqlite3_column_int(st, 1);
        ps->aic = sqlite3_column_double(st, 2);
        ps->bic = sqlite3_column_double(st, 3);
        ps->mean_loglik = sqlite3_column_double(st, 4);
        ps->loglik_p5 = sqlite3_column_double(st, 5);
        ps->median_step_cm = sqlite3_column_double(st, 6);
        ps->median_heading_deg = sqlite3_column_double(st, 7);
        ps->median_frames = sqlite3_column_double(st, 8);
        ps->ncontacts = sqlite3_column_int(st, 9);
        rc = column_vec3(s, st, 10, &ps->contact_min_cm, "contact_min") ||
             column_vec3(s, st, 11, &ps->contact_max_cm, "contact_max");
    }
    sqlite3_finalize(st);
    return rc;
}

static int load_prims(store *s, motion_model *m)
{
    int n;
    if (query_int(s, "SELECT count(*) FROM primitive", &n)) return -1;
    if (n < 1 || n > 100000) return diag_error(s->d, s->file, 0, 0, "model store: %d primitives", n);
    m->prims = calloc((size_t)n, sizeof *m->prims);
    if (!m->prims) return diag_error(s->d, s->file, 0, 0, "out of memory");
    sqlite3_stmt *st;
    if (prepare(s, &st,
                "SELECT prim, name, action, primitive, type, nframes, ndims, ncoefs, nspatial, ntcoefs, ntemporal,"
                " temporal_scale, (SELECT count(*) FROM gmm g WHERE g.prim = p.prim),"
                " (SELECT count(*) FROM tree t WHERE t.prim = p.prim) FROM primitive p ORDER BY prim"))
        return -1;
    int rc = 0;
    while (!rc && sqlite3_step(st) == SQLITE_ROW) {
        int i = m->nprims;
        model_primitive *p = &m->prims[i];
        char type[16];
        if (i >= n || sqlite3_column_int(st, 0) != i) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive rows are not numbered 0..%d", n - 1);
            break;
        }
        rc = column_text(s, st, 1, p->name, sizeof p->name, "primitive name") ||
             column_text(s, st, 2, p->action, sizeof p->action, "action") ||
             column_text(s, st, 3, p->primitive, sizeof p->primitive, "primitive") ||
             column_text(s, st, 4, type, sizeof type, "primitive type");
        if (!rc && parse_type(type, &p->type))
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s has type '%s'", p->name, type);
        if (rc) break;
        p->nframes = sqlite3_column_int(st, 5);
        p->ndims = sqlite3_column_int(st, 6);
        p->ncoefs = sqlite3_column_int(st, 7);
        p->nspatial = sqlite3_column_int(st, 8);
        p->ntcoefs = sqlite3_column_int(st, 9);
        p->ntemporal = sqlite3_column_int(st, 10);
        p->temporal_scale = sqlite3_column_double(st, 11);
        int k = sqlite3_column_int(st, 12), nodes = sqlite3_column_int(st, 13);
        /* bound the allocation before trusting the counts */
        if (p->nframes < 5 || p->nframes > 100000 || p->ndims != 3 + 4 * m->skel.njoints || p->ncoefs < 4 ||
            p->ncoefs > p->nframes || p->nspatial < 1 || p->nspatial > p->ncoefs * p->ndims || p->ntcoefs < 4 ||
            p->ntcoefs > p->nframes || p->ntemporal < 0 || p->ntemporal > p->ntcoefs || k < 1 || k > 1000 ||
            nodes < 1 || nodes > 1000000) {
            rc = diag_error(s->d, s->file, 0, 0, "model store: primitive %s has inconsistent sizes", p->name);
            break;
        }
        if (model_prim_alloc(p, s->d)) {
            rc = -1;
            break;
        }
        m->nprims++;
        rc = gmm_alloc(&p->density, k, model_latent_dim(p), s->d) || load_arrays(s, p, i) ||
             load_labels_gmm(s, p, i) || load_tree(s, p, i, nodes) || load_stats(s, p, i);
    }
    sqlite3_finalize(st);
    if (!rc && m->nprims != n) rc = diag_error(s->d, s->file, 0, 0, "model store: primitive rows");
    return rc;
}

static int load_graph(store *s, motion_model *m)
{
    int n;
    if (query_int(s, "SELECT count(*) FROM graph", &n)) return -1;
    if (n < 0 || n > 10000000) return diag_error(s->d, s->file, 0, 0, "model store: %d graph edges", n);
    m->edges = calloc((size_t)(n ? n : 1), sizeof *m->edges);
    if (!m->edges) return diag_error(s->d, s->file, 0, 0, "out of memory");
    sqlite3_stmt *st;
    if (prepare(s, &st, "SELECT from_prim, to_prim FROM graph ORDER BY from_prim, to_prim")) return -1;
    while (m->nedges < n && sqlite3_step(st) == SQLITE_ROW) {
        m->edges[m->nedges].from = sqlite3_column_int(st, 0);
        m->edges[m->nedges].to = sqlite3_column_int(st, 1);
        m->nedges++;
    }
    sqlite3_finalize(st);
    return m->nedges == n ? 0 : diag_error(s->d, s->file, 0, 0, "model store: graph rows");
}

static int load_contents(store *s, motion_model *m)
{
    sqlite3_stmt *st;
    if (prepare(s, &st, "PRAGMA quick_check")) return -1;
    int rc = sqlite3_step(st);
    const unsigned char *ok = rc == SQLITE_ROW ? sqlite3_column_text(st, 0) : NULL;
    int good = ok && strcmp((const char *)ok, "ok") == 0;
    sqlite3_finalize(st);
    if (!good) return diag_error(s->d, s->file, 0, 0, "model store: the database is corrupt");
    int version;
    if (query_int(s, "SELECT version FROM schema_version", &version)) return -1;
    if (version != MODEL_STORE_VERSION)
        return diag_error(s->d, s->file, 0, 0, "model store: schema version %d, this motionc reads version %d",
                          version, MODEL_STORE_VERSION);
    return load_skeleton(s, m) || load_prims(s, m) || load_graph(s, m) || model_validate(m, s->file, s->d);
}

int model_load(const char *path, motion_model *m, diag_sink *d)
{
    model_init(m);
    if (access(path, R_OK) != 0) return diag_error(d, path, 0, 0, "cannot read the model file");
    store s = {NULL, path, d, NULL, 0};
    int rc = sqlite3_open_v2(path, &s.db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK
                 ? 0
                 : diag_error(d, path, 0, 0, "cannot open the model file");
    if (!rc) rc = load_contents(&s, m);
    if (s.db) sqlite3_close(s.db);
    if (rc) model_free(m);
    return rc;
}
