/* kb_private.h — shared by the kb/ sources only. */
#ifndef MC_KB_PRIVATE_H
#define MC_KB_PRIVATE_H

#include <sqlite3.h>

#include "runtime/core/diag.h"

/* The application_id and user_version the embedded schema sets (read from an
 * in-memory database built from it, so schema.sql stays the one definition). */
int kb_schema_identity(int *application_id, int *user_version, diag_sink *d, const char *path);

/* Reads a database's application_id and user_version pragmas: 0, or -1
 * (sqlite3_errmsg says why). */
int kb_read_identity(sqlite3 *db, int *application_id, int *user_version);

/* Runs the embedded schema on an empty database. */
int kb_schema_create(sqlite3 *db, diag_sink *d, const char *path);

#endif
