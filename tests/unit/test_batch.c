/* batch_run: jobs in worker processes, outputs published only for jobs that
 * succeeded (failed, crashed or half-done jobs leave nothing and keep older
 * files), nothing of the staging directory left behind. */
#include "tests/support/testutil.h"

#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "compiler/cli/batch.h"
#include "runtime/core/fileio.h"

typedef struct {
    int fail, crash, partial; /* job index misbehaving that way, -1 = none */
} misbehaviour;

/* Writes "job I output K pid P" to each staged output. */
static int work(void *ctx, size_t i, char *const staged[BATCH_MAX_OUTPUTS], diag_sink *d)
{
    const misbehaviour *m = ctx;
    if ((int)i == m->crash) raise(SIGKILL);
    for (int k = 0; k < BATCH_MAX_OUTPUTS; k++) {
        if (!staged[k]) continue;
        if ((int)i == m->partial && k == 1) return diag_error(d, "plan.wi", 2, 1, "the second output failed");
        FILE *f = fopen(staged[k], "w");
        if (!f) return diag_error(d, staged[k], 0, 0, "cannot write");
        fprintf(f, "job %zu output %d pid %ld\n", i, k, (long)getpid());
        if (fclose(f)) return diag_error(d, staged[k], 0, 0, "cannot write");
    }
    if ((int)i == m->fail) return diag_error(d, "plan.wi", 1, 1, "this plan fails after writing");
    return 0;
}

static char *slurp(const char *path)
{
    diag_sink d;
    diag_sink_init(&d);
    char *text = NULL;
    size_t len;
    if (file_read_all(path, 1 << 20, &text, &len, &d)) text = NULL;
    diag_sink_free(&d);
    return text;
}

static int count_entries(const char *dir)
{
    DIR *dp = opendir(dir);
    assert_non_null(dp);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    closedir(dp);
    return n;
}

/* jobs[i] with outputs DIR/jI.a and DIR/jI.b */
static void make_jobs(const char *dir, batch_job *jobs, size_t n)
{
    memset(jobs, 0, n * sizeof *jobs);
    for (size_t i = 0; i < n; i++) {
        jobs[i].input = "plan.wi";
        for (int k = 0; k < 2; k++) {
            jobs[i].outputs[k] = malloc(strlen(dir) + 32);
            assert_non_null(jobs[i].outputs[k]);
            sprintf(jobs[i].outputs[k], "%s/j%zu.%c", dir, i, 'a' + k);
        }
    }
}

static void free_jobs(batch_job *jobs, size_t n)
{
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 2; k++) free(jobs[i].outputs[k]);
}

static void test_failures_do_not_stop_others(void **state)
{
    (void)state;
    const char *dir = test_tmp_path("fail");
    assert_int_equal(mkdir(dir, 0777), 0);
    batch_job jobs[5];
    make_jobs(dir, jobs, 5);
    test_write_file(jobs[1].outputs[0], "old\n"); /* a failed job keeps what was there */
    misbehaviour m = {.fail = 1, .crash = 2, .partial = 3};
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(batch_run(dir, jobs, 5, 2, work, &m, &d), 0);
    assert_int_equal(d.errors, 0);
    int want_ok[5] = {1, 0, 0, 0, 1};
    for (size_t i = 0; i < 5; i++) {
        assert_int_equal(jobs[i].ok, want_ok[i]);
        assert_true(jobs[i].seconds >= 0);
        for (int k = 0; k < 2; k++) {
            char *text = slurp(jobs[i].outputs[k]);
            if (want_ok[i]) {
                char prefix[64];
                snprintf(prefix, sizeof prefix, "job %zu output %d pid ", i, k);
                assert_non_null(text);
                assert_memory_equal(text, prefix, strlen(prefix));
                /* written by a worker, not by this process */
                assert_int_not_equal(atol(text + strlen(prefix)), (long)getpid());
            } else if (i == 1 && k == 0) {
                assert_string_equal(text, "old\n");
            } else {
                assert_null(text);
            }
            free(text);
        }
    }
    /* the two successful jobs' pairs and the old file: no staging directory */
    assert_int_equal(count_entries(dir), 5);
    diag_sink_free(&d);
    free_jobs(jobs, 5);
}

static void test_more_jobs_than_workers(void **state)
{
    (void)state;
    const char *dir = test_tmp_path("many");
    assert_int_equal(mkdir(dir, 0777), 0);
    batch_job jobs[7];
    make_jobs(dir, jobs, 7);
    free(jobs[3].outputs[1]); /* a job with one output */
    jobs[3].outputs[1] = NULL;
    misbehaviour m = {.fail = -1, .crash = -1, .partial = -1};
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(batch_run(dir, jobs, 7, 3, work, &m, &d), 0);
    for (size_t i = 0; i < 7; i++) assert_true(jobs[i].ok);
    assert_int_equal(count_entries(dir), 13);
    char *text = slurp(jobs[6].outputs[1]);
    assert_non_null(text);
    assert_memory_equal(text, "job 6 output 1 pid ", 19);
    free(text);
    diag_sink_free(&d);
    free_jobs(jobs, 7);
}

static void test_output_dir_missing(void **state)
{
    (void)state;
    batch_job jobs[1];
    make_jobs(test_tmp_path("nowhere"), jobs, 1);
    misbehaviour m = {.fail = -1, .crash = -1, .partial = -1};
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(batch_run(test_tmp_path("nowhere"), jobs, 1, 1, work, &m, &d), -1);
    char msg[300];
    assert_non_null(strstr(diag_first_error(&d, msg, sizeof msg), "cannot create a staging directory"));
    assert_int_equal(jobs[0].ok, 0);
    diag_sink_free(&d);
    free_jobs(jobs, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_failures_do_not_stop_others),
        cmocka_unit_test(test_more_jobs_than_workers),
        cmocka_unit_test(test_output_dir_missing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
