/* batch.h — runs one job per input in forked worker processes, at most
 * `parallel` at a time, and publishes a job's output files only when it
 * succeeded.
 *
 * Processes, not threads: each job gets its own address space (solver and
 * BLAS state, allocator, a crash), and what the parent loaded before the run
 * (the model) is shared copy-on-write.
 *
 * Workers write into a private staging directory inside the output directory
 * (".motionc-batch-XXXXXX"); when a worker exits successfully the parent
 * renames its files into place (same file system: each appears whole or not
 * at all; a failed job leaves earlier outputs of the same name untouched).  The
 * parent prints every job's diagnostics to stderr in input order, whatever
 * order the jobs finish in, so the output does not depend on scheduling.
 *
 * SIGINT / SIGTERM during the run: the workers are terminated, the staging
 * directory is removed, and the signal is raised again with its default action
 * (the shell sees the interruption).  Only a SIGKILL of the parent can leave
 * the staging directory behind; it never holds a published name. */
#ifndef MC_BATCH_H
#define MC_BATCH_H

#include <stddef.h>

#include "runtime/core/diag.h"

#define BATCH_MAX_OUTPUTS 2
#define BATCH_MAX_PARALLEL 256

typedef struct {
    const char *input;                /* the job's input, for messages */
    char *outputs[BATCH_MAX_OUTPUTS]; /* final paths inside the output directory; NULL = unused (caller-owned) */
    /* results, set by batch_run */
    int ok;
    double seconds; /* wall time from start to the parent noticing its end */
} batch_job;

/* Runs in the worker: job `index`, writing output k to staged[k] (for every
 * outputs[k] != NULL) and reporting problems through d.  0 or -1. */
typedef int (*batch_work_fn)(void *ctx, size_t index, char *const staged[BATCH_MAX_OUTPUTS], diag_sink *d);

/* Runs every job (failures do not stop the others).  out_dir must exist.  0
 * when every job ran (ok or not: see jobs[i].ok), -1 when the run could not
 * be set up (reported through d). */
int batch_run(const char *out_dir, batch_job *jobs, size_t njobs, int parallel, batch_work_fn work, void *ctx,
              diag_sink *d);

#endif
