/* batch.c — parallel jobs in worker processes with staged, atomic outputs (batch.h). */
#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "compiler/cli/batch.h"
#include "runtime/core/fileio.h"

#define LOG_MAX_BYTES (16u << 20)

static const int stop_signals[] = {SIGINT, SIGTERM};
#define NSTOP (sizeof stop_signals / sizeof stop_signals[0])

static volatile sig_atomic_t interrupted; /* the stop signal received, 0 = none */

static void on_stop(int sig) { interrupted = sig; }
static void on_child(int sig) { (void)sig; } /* only wakes sigsuspend */

typedef struct {
    pid_t pid; /* > 0 while running */
    int done;
    double t0;
    char *staged[BATCH_MAX_OUTPUTS];
    char *log_path;
    char *log_text; /* the worker's diagnostics, printed in input order */
    char note[256]; /* what the parent has to say about the job */
} slot;

typedef struct {
    batch_job *jobs;
    slot *slots;
    size_t n;
    int running;
    sigset_t run_mask;             /* the caller's mask, for sigsuspend and the workers */
    struct sigaction saved[NSTOP]; /* the caller's stop-signal actions */
    struct sigaction saved_chld;
} run_state;

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static char *path_join(const char *dir, const char *prefix, const char *name)
{
    size_t n = strlen(dir) + strlen(prefix) + strlen(name) + 2;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s%s", dir, prefix, name);
    return p;
}

static const char *base_name(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

/* Removes the staging directory and whatever workers left in it (flat). */
static void remove_staging(const char *dir)
{
    DIR *dp = opendir(dir);
    if (dp) {
        struct dirent *e;
        while ((e = readdir(dp)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0) continue;
            char *p = path_join(dir, "", e->d_name);
            if (p) unlink(p);
            free(p);
        }
        closedir(dp);
    }
    rmdir(dir);
}

static void restore_signals(run_state *r)
{
    for (size_t k = 0; k < NSTOP; k++) sigaction(stop_signals[k], &r->saved[k], NULL);
    sigaction(SIGCHLD, &r->saved_chld, NULL);
    sigprocmask(SIG_SETMASK, &r->run_mask, NULL);
}

/* The worker: never returns. */
static void run_worker(run_state *r, size_t i, batch_work_fn work, void *ctx)
{
    restore_signals(r);
    slot *s = &r->slots[i];
    diag_sink d;
    diag_sink_init(&d);
    int rc = work(ctx, i, s->staged, &d);
    FILE *log = fopen(s->log_path, "w");
    if (log) {
        diag_print(&d, log);
        if (fclose(log) != 0) rc = -1;
    } else {
        diag_print(&d, stderr); /* better out of order than lost */
        rc = -1;
    }
    rc = rc != 0 || d.errors != 0;
    diag_sink_free(&d);
    exit(rc);
}

static void start_job(run_state *r, size_t i, batch_work_fn work, void *ctx)
{
    slot *s = &r->slots[i];
    s->t0 = now_s();
    fflush(NULL); /* nothing buffered is written twice */
    pid_t pid = fork();
    if (pid == 0) run_worker(r, i, work, ctx);
    if (pid < 0) {
        snprintf(s->note, sizeof s->note, "motionc: %s: cannot start a worker: %s\n", r->jobs[i].input,
                 strerror(errno));
        s->done = 1;
        return;
    }
    s->pid = pid;
    r->running++;
}

static void finish_job(run_state *r, size_t i, int status)
{
    slot *s = &r->slots[i];
    batch_job *j = &r->jobs[i];
    j->seconds = now_s() - s->t0;
    s->pid = 0;
    s->done = 1;
    r->running--;
    diag_sink d; /* a log that cannot be read is reported as the job's note */
    diag_sink_init(&d);
    size_t len;
    j->ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (file_read_all(s->log_path, LOG_MAX_BYTES, &s->log_text, &len, &d)) {
        char msg[200];
        s->log_text = NULL;
        snprintf(s->note, sizeof s->note, "%s\n", diag_first_error(&d, msg, sizeof msg));
        j->ok = 0;
    }
    if (WIFSIGNALED(status))
        snprintf(s->note, sizeof s->note, "motionc: %s: worker killed by signal %d\n", j->input, WTERMSIG(status));
    for (int k = 0; j->ok && k < BATCH_MAX_OUTPUTS; k++)
        if (j->outputs[k] && rename(s->staged[k], j->outputs[k]) != 0) {
            snprintf(s->note, sizeof s->note, "%s: error: cannot write: %s\n", j->outputs[k], strerror(errno));
            j->ok = 0;
        }
    diag_sink_free(&d);
}

/* Prints the diagnostics of finished jobs in input order, from *next on; with
 * skip_unfinished, jobs that never finished are passed over. */
static void print_logs(run_state *r, size_t *next, int skip_unfinished)
{
    for (; *next < r->n && (r->slots[*next].done || skip_unfinished); (*next)++) {
        slot *s = &r->slots[*next];
        if (s->log_text) fputs(s->log_text, stderr);
        fputs(s->note, stderr);
    }
    fflush(stderr);
}

static int prepare_slots(run_state *r, const char *stage_dir, diag_sink *d)
{
    for (size_t i = 0; i < r->n; i++) {
        slot *s = &r->slots[i];
        char prefix[32];
        snprintf(prefix, sizeof prefix, "%zu-", i);
        for (int k = 0; k < BATCH_MAX_OUTPUTS; k++)
            if (r->jobs[i].outputs[k]) {
                s->staged[k] = path_join(stage_dir, prefix, base_name(r->jobs[i].outputs[k]));
                if (!s->staged[k]) return diag_error(d, NULL, 0, 0, "out of memory");
            }
        snprintf(prefix, sizeof prefix, "%zu", i);
        s->log_path = path_join(stage_dir, prefix, ".log");
        if (!s->log_path) return diag_error(d, NULL, 0, 0, "out of memory");
        r->jobs[i].ok = 0;
        r->jobs[i].seconds = 0;
    }
    return 0;
}

static void install_signals(run_state *r)
{
    /* Stop signals and SIGCHLD are blocked except inside sigsuspend, so none
     * is lost between looking at the children and waiting. */
    sigset_t block;
    sigemptyset(&block);
    sigaddset(&block, SIGCHLD);
    for (size_t k = 0; k < NSTOP; k++) sigaddset(&block, stop_signals[k]);
    sigprocmask(SIG_BLOCK, &block, &r->run_mask);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = on_child;
    sigaction(SIGCHLD, &sa, &r->saved_chld);
    interrupted = 0;
    for (size_t k = 0; k < NSTOP; k++) {
        sigaction(stop_signals[k], NULL, &r->saved[k]);
        /* a signal ignored on entry (nohup, background jobs) stays ignored */
        if (r->saved[k].sa_handler == SIG_IGN) continue;
        sa.sa_handler = on_stop;
        sigaction(stop_signals[k], &sa, NULL);
    }
}

/* Interrupted: terminate the workers, remove their files, re-raise the signal. */
static void stop_run(run_state *r, const char *stage_dir, size_t *printed)
{
    int sig = interrupted, left = 0;
    for (size_t i = 0; i < r->n; i++)
        if (r->slots[i].pid > 0) kill(r->slots[i].pid, SIGTERM);
    for (size_t i = 0; i < r->n; i++)
        if (r->slots[i].pid > 0) {
            waitpid(r->slots[i].pid, NULL, 0);
            r->slots[i].pid = 0;
        }
    for (size_t i = 0; i < r->n; i++) left += !r->slots[i].done;
    remove_staging(stage_dir);
    print_logs(r, printed, 1);
    fprintf(stderr, "motionc: interrupted; %d of %zu jobs unfinished, none of their outputs written\n", left, r->n);
    restore_signals(r);
    signal(sig, SIG_DFL);
    raise(sig);
}

int batch_run(const char *out_dir, batch_job *jobs, size_t njobs, int parallel, batch_work_fn work, void *ctx,
              diag_sink *d)
{
    char *stage_dir = path_join(out_dir, "", ".motionc-batch-XXXXXX");
    run_state r = {.jobs = jobs, .slots = calloc(njobs ? njobs : 1, sizeof(slot)), .n = njobs};
    if (!stage_dir || !r.slots) {
        free(stage_dir);
        free(r.slots);
        return diag_error(d, NULL, 0, 0, "out of memory");
    }
    if (!mkdtemp(stage_dir)) {
        int rc = diag_error(d, out_dir, 0, 0, "cannot create a staging directory: %s", strerror(errno));
        free(stage_dir);
        free(r.slots);
        return rc;
    }
    int rc = prepare_slots(&r, stage_dir, d), installed = rc == 0;
    if (installed) install_signals(&r);
    if (parallel < 1) parallel = 1;
    size_t next = 0, printed = 0;
    while (rc == 0 && (next < njobs || r.running > 0)) {
        if (interrupted) {
            stop_run(&r, stage_dir, &printed);
            rc = -1; /* only when the signal does not end the process */
            break;
        }
        if (r.running < parallel && next < njobs) {
            start_job(&r, next++, work, ctx);
            continue;
        }
        int status;
        pid_t pid = waitpid(-1, &status, WNOHANG);
        if (pid == 0) {
            sigsuspend(&r.run_mask);
            continue;
        }
        if (pid < 0) {
            rc = diag_error(d, NULL, 0, 0, "lost track of the workers: %s", strerror(errno));
            break;
        }
        for (size_t i = 0; i < njobs; i++)
            if (r.slots[i].pid == pid) finish_job(&r, i, status);
        print_logs(&r, &printed, 0);
    }
    print_logs(&r, &printed, 1); /* jobs that never started (fork failed) have only a note */
    remove_staging(stage_dir);
    if (installed) restore_signals(&r);
    for (size_t i = 0; i < njobs; i++) {
        for (int k = 0; k < BATCH_MAX_OUTPUTS; k++) free(r.slots[i].staged[k]);
        free(r.slots[i].log_path);
        free(r.slots[i].log_text);
    }
    free(r.slots);
    free(stage_dir);
    return rc;
}
