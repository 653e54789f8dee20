/* kb_load.c — scene SQL text -> scene database (kb_load_sql).
 *
 * The scene runs statement by statement so each error names its line: syntax
 * errors at the offending token, constraint failures at the statement.  Temp
 * triggers record, for every row written, the line of the statement that wrote
 * it, so the checks after the load can name lines too.  An authorizer keeps
 * scene files to row changes (no schema changes, pragmas, attachments or
 * transactions of their own). */
#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include "kb/kb.h"
#include "kb/kb_private.h"
#include "runtime/core/fileio.h"

typedef struct {
    const char *path;            /* scene.sql, for diagnostics */
    const char *text, *end;
    const char *cursor;          /* locate()'s memo: position, its line and line start */
    int cursor_line;
    const char *cursor_line_start;
    int stmt_line;               /* line of the statement being run (for mc_line()) */
    const char *denied;          /* what the authorizer refused, or NULL */
    diag_sink *d;
    char *buf;                   /* NUL-terminated copy for sqlite3_complete */
    size_t buf_cap;
} loader;

/* Line, column and line start of p (1-based), scanning on from the last call. */
static void locate(loader *L, const char *p, int *line, int *col, const char **line_start)
{
    if (!L->cursor || p < L->cursor) {
        L->cursor = L->text;
        L->cursor_line = 1;
        L->cursor_line_start = L->text;
    }
    for (; L->cursor < p; L->cursor++)
        if (*L->cursor == '\n') {
            L->cursor_line++;
            L->cursor_line_start = L->cursor + 1;
        }
    *line = L->cursor_line;
    *col = (int)(p - L->cursor_line_start) + 1;
    *line_start = L->cursor_line_start;
}

/* Reports msg at p with the source line and a caret. */
static void error_at(loader *L, const char *p, int span, const char *msg)
{
    int line, col;
    const char *ls;
    locate(L, p, &line, &col, &ls);
    const char *le = ls;
    while (le < L->end && *le != '\n') le++;
    if (le > ls && le[-1] == '\r') le--;
    diag_error(L->d, L->path, line, col, "%s", msg);
    diag_attach_source(L->d, ls, (size_t)(le - ls), span);
}

static const char *skip_space_and_comments(const char *p, const char *end)
{
    for (;;) {
        while (p < end && isspace((unsigned char)*p)) p++;
        if (end - p >= 2 && p[0] == '-' && p[1] == '-') {
            while (p < end && *p != '\n') p++;
        } else if (end - p >= 2 && p[0] == '/' && p[1] == '*') {
            const char *q = p + 2;
            while (end - q >= 2 && !(q[0] == '*' && q[1] == '/')) q++;
            p = end - q >= 2 ? q + 2 : end;
        } else {
            return p;
        }
    }
}

/* End of the statement starting at p: just past the first ';' that completes
 * it (semicolons inside strings, comments and trigger bodies do not count),
 * or the end of the text.  NULL on allocation failure. */
static const char *statement_end(loader *L, const char *p)
{
    for (const char *q = p; q < L->end; q++) {
        if (*q != ';') continue;
        size_t n = (size_t)(q + 1 - p);
        if (n + 1 > L->buf_cap) {
            size_t cap = 2 * (n + 1);
            char *b = realloc(L->buf, cap);
            if (!b) return NULL;
            L->buf = b;
            L->buf_cap = cap;
        }
        memcpy(L->buf, p, n);
        L->buf[n] = 0;
        if (sqlite3_complete(L->buf)) return q + 1;
    }
    return L->end;
}

/* Why a statement is refused, for "scene files may only ... (%s)". */
static const char *denied_what(int action, const char *table, const char *db)
{
    switch (action) {
    case SQLITE_PRAGMA: return "found a PRAGMA";
    case SQLITE_ATTACH:
    case SQLITE_DETACH: return "found ATTACH or DETACH";
    case SQLITE_TRANSACTION:
    case SQLITE_SAVEPOINT: return "found a transaction statement: the loader runs the whole scene as one";
    case SQLITE_INSERT:
    case SQLITE_UPDATE:
    case SQLITE_DELETE:
        if (db && strcmp(db, "temp") == 0 && !(table && strncmp(table, "sqlite_", 7) == 0))
            return "found a change to the loader's own table";
        return "found a schema change: the schema comes from motionc";
    default: return "found a schema change: the schema comes from motionc";
    }
}

static int authorize(void *ctx, int action, const char *a1, const char *a2, const char *db, const char *trigger)
{
    (void)a2;
    loader *L = ctx;
    switch (action) {
    case SQLITE_SELECT:
    case SQLITE_READ:
    case SQLITE_FUNCTION:
    case SQLITE_RECURSIVE:
        return SQLITE_OK;
    case SQLITE_INSERT:
    case SQLITE_UPDATE:
    case SQLITE_DELETE:
        /* scene rows in main; the line bookkeeping only from its own triggers */
        if (db && strcmp(db, "main") == 0 && a1 && strncmp(a1, "sqlite_", 7) != 0) return SQLITE_OK;
        if (db && strcmp(db, "temp") == 0 && trigger && strncmp(trigger, "mc_line_", 8) == 0) return SQLITE_OK;
        break;
    default:
        break;
    }
    if (!L->denied) L->denied = denied_what(action, a1, db);
    return SQLITE_DENY;
}

static void fn_line(sqlite3_context *c, int argc, sqlite3_value **argv)
{
    (void)argc;
    (void)argv;
    const loader *L = sqlite3_user_data(c);
    sqlite3_result_int(c, L->stmt_line);
}

/* mc_word_error(text): NULL when text is a name a plan can write, else why not. */
static void fn_word_error(sqlite3_context *c, int argc, sqlite3_value **argv)
{
    (void)argc;
    const unsigned char *s = sqlite3_value_text(argv[0]);
    if (!s) {
        sqlite3_result_null(c);
        return;
    }
    const char *why = NULL;
    int at_word_start = 1;
    for (const unsigned char *p = s; *p && !why; p++) {
        if (*p == ' ') {
            if (at_word_start) why = "has an empty word (leading or doubled space)";
            at_word_start = 1;
        } else if (isalnum(*p) || *p == '-' || *p == '_') {
            at_word_start = 0;
        } else {
            why = "may only hold letters, digits, '-' and '_' in words separated by single spaces";
        }
    }
    if (!why && (!*s || at_word_start)) why = "is empty or ends in a space";
    if (!why && (sqlite3_stricmp((const char *)s, "it") == 0 || sqlite3_stricmp((const char *)s, "them") == 0))
        why = "is a pronoun plans use for what the worker holds";
    if (!why && sqlite3_strnicmp((const char *)s, "the ", 4) == 0) why = "starts with 'the', which plans may omit";
    if (why)
        sqlite3_result_text(c, why, -1, SQLITE_STATIC);
    else
        sqlite3_result_null(c);
}

/* Records the statement line of every row the scene writes. */
static int install_line_triggers(sqlite3 *db, loader *L)
{
    if (sqlite3_create_function(db, "mc_line", 0, SQLITE_UTF8, L, fn_line, NULL, NULL) != SQLITE_OK ||
        sqlite3_create_function(db, "mc_word_error", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC, NULL, fn_word_error,
                                NULL, NULL) != SQLITE_OK ||
        sqlite3_exec(db, "CREATE TEMP TABLE mc_row_line (tbl TEXT NOT NULL, row INTEGER NOT NULL, line INTEGER, "
                         "PRIMARY KEY (tbl, row)) STRICT",
                     NULL, NULL, NULL) != SQLITE_OK)
        return -1;
    sqlite3_stmt *tables = NULL;
    if (sqlite3_prepare_v2(db,
                           "SELECT name FROM main.sqlite_schema WHERE type = 'table' AND name NOT LIKE 'sqlite%' "
                           "ORDER BY name",
                           -1, &tables, NULL) != SQLITE_OK)
        return -1;
    int rc = 0;
    while (rc == 0 && sqlite3_step(tables) == SQLITE_ROW) {
        const char *t = (const char *)sqlite3_column_text(tables, 0);
        static const char *const events[] = {"INSERT", "UPDATE"};
        for (int e = 0; e < 2 && rc == 0; e++) {
            /* table names come from our own schema, not from the scene */
            char *sql = sqlite3_mprintf("CREATE TEMP TRIGGER \"mc_line_%w_%s\" AFTER %s ON main.\"%w\" BEGIN "
                                        "INSERT OR REPLACE INTO mc_row_line VALUES (%Q, NEW.rowid, mc_line()); END",
                                        t, events[e], events[e], t, t);
            if (!sql || sqlite3_exec(db, sql, NULL, NULL, NULL) != SQLITE_OK) rc = -1;
            sqlite3_free(sql);
        }
    }
    sqlite3_finalize(tables);
    return rc;
}

/* Runs every statement of the scene; reports each failing one.  0 or -1. */
static int run_scene(sqlite3 *db, loader *L)
{
    int failed = 0;
    const char *p = skip_space_and_comments(L->text, L->end);
    while (p < L->end) {
        const char *stmt_end = statement_end(L, p);
        if (!stmt_end) return diag_error(L->d, L->path, 0, 0, "out of memory");
        int col;
        const char *ls;
        locate(L, p, &L->stmt_line, &col, &ls);
        L->denied = NULL;
        sqlite3_stmt *st = NULL;
        int rc = sqlite3_prepare_v2(db, p, (int)(stmt_end - p), &st, NULL);
        if (rc != SQLITE_OK) {
            int off = sqlite3_error_offset(db);
            const char *at = off >= 0 && off < stmt_end - p ? p + off : p;
            if (L->denied) {
                char msg[200];
                snprintf(msg, sizeof msg, "scene files may only insert, update and delete rows (%s)", L->denied);
                error_at(L, p, 1, msg);
            } else {
                error_at(L, at, 1, sqlite3_errmsg(db));
            }
            failed = 1;
        } else if (st) {
            while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
            }
            if (rc != SQLITE_DONE) {
                error_at(L, p, 1, sqlite3_errmsg(db));
                failed = 1;
            }
        }
        sqlite3_finalize(st);
        p = skip_space_and_comments(stmt_end, L->end);
    }
    return failed ? -1 : 0;
}

/* The checks the schema cannot express.  Each query yields (table, row,
 * message); the message is reported at the line that wrote the row. */
static const char *const scene_checks[] = {
    "SELECT 'scene', 0, printf('the scene table needs exactly one row (it has %d)', count(*)) "
    "FROM scene HAVING count(*) <> 1",

    "SELECT 'object', o.id, printf('object %d ''%s'' has no pose', o.id, o.name) "
    "FROM object o WHERE NOT EXISTS (SELECT 1 FROM pose p WHERE p.object_id = o.id) ORDER BY o.id",

    "SELECT 'object', id, printf('object %d: name ''%s'' %s', id, name, mc_word_error(name)) "
    "FROM object WHERE mc_word_error(name) IS NOT NULL "
    "UNION ALL SELECT 'object', id, printf('object %d: type ''%s'' %s', id, type, mc_word_error(type)) "
    "FROM object WHERE mc_word_error(type) IS NOT NULL "
    "UNION ALL SELECT 'object', id, printf('object %d: colour ''%s'' %s', id, colour, mc_word_error(colour)) "
    "FROM object WHERE mc_word_error(colour) IS NOT NULL "
    "UNION ALL SELECT 'alias', rowid, printf('alias ''%s'' %s', alias, mc_word_error(alias)) "
    "FROM alias WHERE mc_word_error(alias) IS NOT NULL "
    "UNION ALL SELECT 'place', id, printf('place %d: name ''%s'' %s', id, name, mc_word_error(name)) "
    "FROM place WHERE mc_word_error(name) IS NOT NULL",

    "SELECT 'alias', a.rowid, printf('alias ''%s'' of object %d is the name of object %d ''%s''', "
    "a.alias, a.object_id, o.id, o.name) FROM alias a JOIN object o ON o.name = a.alias ORDER BY a.rowid",

    "SELECT 'place', p.id, printf('place %d ''%s'' has the name of object %d', p.id, p.name, o.id) "
    "FROM place p JOIN object o ON o.name = p.name "
    "UNION ALL SELECT 'place', p.id, printf('place %d ''%s'' has an alias of object %d', p.id, p.name, "
    "a.object_id) FROM place p JOIN alias a ON a.alias = p.name",

    "SELECT 'grasp', min(g.id), printf('object %d ''%s'': a two-hand grip needs exactly two points (it has %d)', "
    "o.id, o.name, count(*)) FROM grasp g JOIN object o ON o.id = g.object_id WHERE g.hand = 'both' "
    "GROUP BY o.id HAVING count(*) <> 2",

    "SELECT 'object', o.id, printf('object %d ''%s'' has grasp points but no mass_kg', o.id, o.name) "
    "FROM object o WHERE o.mass_kg IS NULL AND EXISTS (SELECT 1 FROM grasp g WHERE g.object_id = o.id)",

    "SELECT 'tool', t.object_id, printf('tool ''%s'' has no grasp point to hold it by', o.name) "
    "FROM tool t JOIN object o ON o.id = t.object_id "
    "WHERE NOT EXISTS (SELECT 1 FROM grasp g WHERE g.object_id = t.object_id)",

    /* the body's column (0 to 1.7 m) at a standing point must be free */
    "SELECT 'place', p.id, printf('place %d stands inside obstacle %d ''%s''', p.id, b.id, "
    "coalesce(b.name, (SELECT name FROM object WHERE id = b.object_id))) "
    "FROM place p JOIN obstacle b ON p.x > b.min_x AND p.x < b.max_x AND p.y > b.min_y AND p.y < b.max_y "
    "AND b.min_z < 1.7 AND b.max_z > 0 ORDER BY p.id, b.id",
};

static int check_scene(sqlite3 *db, loader *L)
{
    sqlite3_stmt *line_of = NULL;
    if (sqlite3_prepare_v2(db, "SELECT line FROM temp.mc_row_line WHERE tbl = ?1 AND row = ?2", -1, &line_of,
                           NULL) != SQLITE_OK)
        return diag_error(L->d, L->path, 0, 0, "cannot check the scene: %s", sqlite3_errmsg(db));
    int failed = 0;
    for (size_t i = 0; i < sizeof scene_checks / sizeof scene_checks[0]; i++) {
        sqlite3_stmt *st = NULL;
        if (sqlite3_prepare_v2(db, scene_checks[i], -1, &st, NULL) != SQLITE_OK) {
            failed = 1;
            diag_error(L->d, L->path, 0, 0, "cannot check the scene: %s", sqlite3_errmsg(db));
            continue;
        }
        int rc;
        while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
            int line = 0;
            sqlite3_bind_text(line_of, 1, (const char *)sqlite3_column_text(st, 0), -1, SQLITE_TRANSIENT);
            sqlite3_bind_int64(line_of, 2, sqlite3_column_int64(st, 1));
            if (sqlite3_step(line_of) == SQLITE_ROW) line = sqlite3_column_int(line_of, 0);
            sqlite3_reset(line_of);
            diag_error(L->d, L->path, line, 0, "%s", (const char *)sqlite3_column_text(st, 2));
            failed = 1;
        }
        if (rc != SQLITE_DONE) {
            diag_error(L->d, L->path, 0, 0, "cannot check the scene: %s", sqlite3_errmsg(db));
            failed = 1;
        }
        sqlite3_finalize(st);
    }
    sqlite3_finalize(line_of);
    return failed ? -1 : 0;
}

static int exec_or_report(sqlite3 *db, const char *sql, diag_sink *d, const char *path)
{
    if (sqlite3_exec(db, sql, NULL, NULL, NULL) == SQLITE_OK) return 0;
    return diag_error(d, path, 0, 0, "%s", sqlite3_errmsg(db));
}

int kb_load_sql(const char *sql_path, const char *db_path, diag_sink *d)
{
    if (strcmp(db_path, "-") == 0) return diag_error(d, db_path, 0, 0, "a scene database cannot go to standard output");
    char *text;
    size_t len;
    if (file_read_all(sql_path, KB_MAX_SQL_BYTES, &text, &len, d) != 0) return -1;
    if (strlen(text) != len) {
        free(text);
        return diag_error(d, sql_path, 0, 0, "contains a NUL byte: not SQL text");
    }
    loader L = {.path = sql_path, .text = text, .end = text + len, .d = d};
    atomic_file out;
    if (atomic_open(&out, db_path, d) != 0) {
        free(text);
        return -1;
    }
    sqlite3 *db = NULL;
    int rc = -1;
    if (sqlite3_open_v2(out.tmp_path, &db, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK) {
        diag_error(d, db_path, 0, 0, "cannot create the database: %s", sqlite3_errmsg(db));
    } else if (exec_or_report(db, "PRAGMA journal_mode = MEMORY; PRAGMA foreign_keys = ON", d, db_path) == 0 &&
               kb_schema_create(db, d, db_path) == 0) {
        if (install_line_triggers(db, &L) != 0) {
            diag_error(d, db_path, 0, 0, "cannot prepare the load: %s", sqlite3_errmsg(db));
        } else if (exec_or_report(db, "BEGIN", d, db_path) == 0) {
            sqlite3_set_authorizer(db, authorize, &L);
            int ok = run_scene(db, &L) == 0;
            sqlite3_set_authorizer(db, NULL, NULL);
            ok = ok && check_scene(db, &L) == 0;
            /* the line bookkeeping is temp: it goes with the connection */
            if (ok && exec_or_report(db, "COMMIT", d, db_path) == 0) rc = 0;
        }
    }
    if (sqlite3_close(db) != SQLITE_OK && rc == 0) rc = diag_error(d, db_path, 0, 0, "cannot close the database");
    if (rc == 0)
        rc = atomic_commit(&out, d);
    else
        atomic_abort(&out);
    free(L.buf);
    free(text);
    return rc;
}
