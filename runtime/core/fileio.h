/* fileio.h — whole-file reads with limits, and atomic writes.
 *
 * Outputs are never half-written: atomic_file writes to a temporary file in the
 * target's directory and renames it over the target only on commit. */
#ifndef MC_FILEIO_H
#define MC_FILEIO_H

#include <stddef.h>
#include <stdio.h>

#include "runtime/core/diag.h"

/* Reads a whole file, NUL-terminated (len excludes the NUL).  Files larger than
 * max_bytes are refused with a diagnostic.  Returns 0 or -1. */
int file_read_all(const char *path, size_t max_bytes, char **data, size_t *len, diag_sink *d);

typedef struct {
    FILE *fp;
    char *path;     /* final name */
    char *tmp_path; /* temporary name in the same directory */
} atomic_file;

/* Opens a temporary file beside path; "-" writes to stdout directly. */
int atomic_open(atomic_file *af, const char *path, diag_sink *d);
/* Flushes, fsyncs and renames; on any failure the target is left untouched. */
int atomic_commit(atomic_file *af, diag_sink *d);
/* Removes the temporary file. Safe to call after commit (does nothing). */
void atomic_abort(atomic_file *af);

#endif
