/* bench_bvh — BVH parsing throughput on the Bandai-Namco set (683 files).
 *
 * Reads every .bvh file of $MOCAP_DIR/bandai-namco-research-motiondataset/dataset-{1,2}
 * into memory (timed on its own), then parses all of them several times and
 * prints the median MB/s and the peak resident memory.  Figures only. */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "runtime/core/bvh.h"
#include "runtime/core/fileio.h"
#include "tests/bench/benchutil.h"

#define PASSES 5

typedef struct {
    char *path, *text;
    size_t len;
} clip;

static int by_path(const void *a, const void *b) { return strcmp(((const clip *)a)->path, ((const clip *)b)->path); }

/* Appends the .bvh paths of dir to *clips. */
static int list_dir(const char *dir, clip **clips, size_t *n, size_t *cap)
{
    DIR *dp = opendir(dir);
    if (!dp) return -1;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) {
        size_t l = strlen(e->d_name);
        if (l < 5 || strcmp(e->d_name + l - 4, ".bvh") != 0) continue;
        if (*n == *cap) {
            *cap = *cap ? 2 * *cap : 1024;
            *clips = realloc(*clips, *cap * sizeof **clips);
            if (!*clips) return -1;
        }
        clip *c = &(*clips)[(*n)++];
        c->path = malloc(strlen(dir) + l + 2);
        if (!c->path) return -1;
        sprintf(c->path, "%s/%s", dir, e->d_name);
        c->text = NULL;
        c->len = 0;
    }
    closedir(dp);
    return 0;
}

int main(void)
{
    const char *mocap = getenv("MOCAP_DIR");
    if (!mocap || !*mocap) mocap = "../shared/mocap";
    clip *clips = NULL;
    size_t n = 0, cap = 0;
    for (int set = 1; set <= 2; set++) {
        char dir[4096];
        snprintf(dir, sizeof dir, "%s/bandai-namco-research-motiondataset/dataset-%d", mocap, set);
        if (list_dir(dir, &clips, &n, &cap)) {
            fprintf(stderr, "bench_bvh: cannot list %s\n", dir);
            return 1;
        }
    }
    if (!n) {
        fprintf(stderr, "bench_bvh: no BVH files under %s\n", mocap);
        return 1;
    }
    qsort(clips, n, sizeof *clips, by_path);

    diag_sink d;
    diag_sink_init(&d);
    size_t bytes = 0;
    double t0 = bench_wall_s();
    for (size_t i = 0; i < n; i++) {
        if (file_read_all(clips[i].path, BVH_MAX_FILE_BYTES, &clips[i].text, &clips[i].len, &d)) {
            diag_print(&d, stderr);
            return 1;
        }
        bytes += clips[i].len;
    }
    double read_s = bench_wall_s() - t0;

    double rate[PASSES], cpu_rate[PASSES];
    long frames = 0;
    for (int pass = 0; pass < PASSES; pass++) {
        frames = 0;
        t0 = bench_wall_s();
        double c0 = bench_thread_cpu_s();
        for (size_t i = 0; i < n; i++) {
            skeleton s;
            motion m;
            if (bvh_parse(clips[i].path, clips[i].text, clips[i].len, &s, &m, &d)) {
                diag_print(&d, stderr);
                return 1;
            }
            frames += m.nframes;
            skel_free(&s);
            motion_free(&m);
        }
        rate[pass] = (double)bytes / 1e6 / (bench_wall_s() - t0);
        cpu_rate[pass] = (double)bytes / 1e6 / (bench_thread_cpu_s() - c0);
    }
    qsort(rate, PASSES, sizeof rate[0], bench_by_value);
    qsort(cpu_rate, PASSES, sizeof cpu_rate[0], bench_by_value);

    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double peak_parse = (double)ru.ru_maxrss * 1024.0 / 1e6;

    /* Writing: every clip once to /dev/null, timing bvh_write only. */
    FILE *sink = fopen("/dev/null", "wb");
    if (!sink) return 1;
    double write_s = 0, values = 0;
    for (size_t i = 0; i < n; i++) {
        skeleton s;
        motion m;
        if (bvh_parse(clips[i].path, clips[i].text, clips[i].len, &s, &m, &d)) return 1;
        t0 = bench_wall_s();
        if (bvh_write(sink, &s, &m)) return 1;
        write_s += bench_wall_s() - t0;
        values += (double)m.nframes * skel_channel_count(&s);
        skel_free(&s);
        motion_free(&m);
    }
    fclose(sink);

    printf("bvh: %zu files, %.1f MB, %ld frames\n", n, (double)bytes / 1e6, frames);
    printf("bvh: file reading %.1f MB/s (%.3f s)\n", (double)bytes / 1e6 / read_s, read_s);
    printf("bvh: parsing %.1f MB/s of CPU time, median of %d passes (min %.1f, max %.1f), one core\n",
           cpu_rate[PASSES / 2], PASSES, cpu_rate[0], cpu_rate[PASSES - 1]);
    printf("bvh: parsing %.1f MB/s of wall time, median of %d passes (min %.1f, max %.1f)\n", rate[PASSES / 2], PASSES,
           rate[0], rate[PASSES - 1]);
    printf("bvh: peak RSS %.1f MB while parsing (of which %.1f MB are the files held in memory)\n", peak_parse,
           (double)bytes / 1e6);
    printf("bvh: writing %.0f frames/s (%.0f values/s)\n", (double)frames / write_s, values / write_s);

    for (size_t i = 0; i < n; i++) {
        free(clips[i].path);
        free(clips[i].text);
    }
    free(clips);
    diag_sink_free(&d);
    return 0;
}
