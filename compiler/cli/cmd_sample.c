/* motionc sample — draws motions of one primitive from its GMM and decodes them to BVH. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/core/bvh.h"
#include "runtime/core/rng.h"
#include "runtime/synth/model_store.h"

static const char usage[] =
    "usage: motionc sample MODEL PRIMITIVE -n N --seed S -o OUT.bvh\n"
    "Draws N latent vectors of PRIMITIVE (e.g. walk_leftStance) from its GMM with seed S and writes\n"
    "their decoded clips one after another (each from the origin) to one BVH at the model's frame rate.\n";

static int sample_to_file(const motion_model *m, int prim, long n, unsigned long long seed, const char *out,
                          diag_sink *d)
{
    const model_primitive *p = &m->prims[prim];
    int dim = model_latent_dim(p);
    double *x = malloc((size_t)n * dim * sizeof(double));
    model_decoder *dec = x ? model_decoder_create(m, d) : NULL;
    if (!x || !dec) {
        free(x);
        return x ? -1 : diag_error(d, NULL, 0, 0, "out of memory");
    }
    rng r;
    rng_seed(&r, seed);
    long total = 0;
    for (long i = 0; i < n; i++) {
        gmm_sample_typical(&p->density, &r, x + (size_t)i * dim, NULL);
        total += model_decode_nframes(dec, prim, x + (size_t)i * dim);
    }
    motion mo;
    int rc = motion_init(&mo, (int)total, m->skel.njoints, m->fps) ? diag_error(d, out, 0, 0, "out of memory") : 0;
    int at = 0;
    for (long i = 0; !rc && i < n; i++) {
        int k = model_decode(dec, prim, x + (size_t)i * dim, &mo, at, NULL);
        if (k < 0) rc = diag_error(d, out, 0, 0, "decoding failed");
        at += k;
    }
    if (!rc) rc = bvh_write_file(out, &m->skel, &mo, d);
    motion_free(&mo);
    model_decoder_destroy(dec);
    free(x);
    return rc;
}

int cmd_sample(int argc, char **argv)
{
    const char *args[2], *out = NULL;
    long n = 1, seed = 1;
    int nargs, status;
    const cli_option options[] = {
        {"-n", CLI_INT, &n, 1, 100000},
        {"--seed", CLI_INT, &seed, 0, 0x7fffffffL},
        {"-o", CLI_STRING, &out, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, 3, args, 2, &nargs, &status)) return status;
    if (nargs != 2 || !out) return cli_usage_error(usage, "MODEL, PRIMITIVE and -o OUT.bvh are required");
    const char *path = args[0], *prim = args[1];
    diag_sink d;
    diag_sink_init(&d);
    motion_model m;
    if (model_load(path, &m, &d) == 0) {
        int k = model_find(&m, prim);
        if (k < 0) {
            diag_error(&d, path, 0, 0, "the model has no primitive '%s' (motionc model-info lists them)", prim);
        } else {
            sample_to_file(&m, k, n, (unsigned long long)seed, out, &d);
        }
        model_free(&m);
    }
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}
