/* bench_model — training the default model from $MOCAP_DIR (wall time, peak
 * resident memory, model size; goals 30 s and 10 MB), then decoding throughput
 * of the runtime (frames per second over every primitive; goal 20 000).
 * Figures only. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "runtime/core/rng.h"
#include "runtime/offline/train.h"
#include "runtime/synth/model_store.h"
#include "tests/bench/benchutil.h"

#define DECODES_PER_PRIM 500

static int decode_throughput(const motion_model *m)
{
    model_decoder *dec = model_decoder_create(m, NULL);
    if (!dec) return -1;
    rng r;
    rng_seed(&r, 1);
    motion mo;
    if (motion_init(&mo, 2000, m->skel.njoints, m->fps)) return -1;
    double *x = malloc(4096 * sizeof(double));
    long frames = 0;
    double t0 = bench_wall_s();
    for (int p = 0; p < m->nprims; p++) {
        if (model_latent_dim(&m->prims[p]) > 4096) continue;
        for (int i = 0; i < DECODES_PER_PRIM; i++) {
            gmm_sample(&m->prims[p].density, &r, x, NULL);
            int n = model_decode(dec, p, x, &mo, 0, NULL);
            if (n > 0) frames += n;
        }
    }
    double dt = bench_wall_s() - t0;
    printf("decode: %ld frames of %d primitives in %.3f s = %.0f frames/s (goal >= 20000)\n", frames, m->nprims, dt,
           frames / dt);
    free(x);
    motion_free(&mo);
    model_decoder_destroy(dec);
    return 0;
}

int main(void)
{
    const char *mocap = getenv("MOCAP_DIR");
    char out[] = "/tmp/bench_model_XXXXXX";
    if (!mkdtemp(out)) return 1;
    char path[sizeof out + 32];
    snprintf(path, sizeof path, "%s/default.model", out);
    diag_sink d;
    diag_sink_init(&d);
    train_options o = {NULL, NULL, 2};
    double t0 = bench_wall_s();
    int rc = train_model_file("examples/models/default.train", mocap, path, &o, NULL, &d);
    double dt = bench_wall_s() - t0;
    diag_print(&d, stderr);
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    struct stat st;
    if (rc == 0 && stat(path, &st) == 0)
        printf("train: %.2f s wall (goal <= 30 s), peak RSS %.1f MB, model %.2f MB (goal <= 10 MB)\n", dt,
               ru.ru_maxrss / 1024.0, st.st_size / 1048576.0);
    motion_model m;
    if (rc == 0) rc = model_load(path, &m, &d);
    if (rc == 0) {
        rc = decode_throughput(&m);
        model_free(&m);
    }
    unlink(path);
    rmdir(out);
    diag_sink_free(&d);
    return rc ? 1 : 0;
}
