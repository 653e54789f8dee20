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

static int parse_count(const char *s, long lo, long hi, long *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (end == s || *end || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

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
        gmm_sample(&p->density, &r, x + (size_t)i * dim, NULL);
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
    if (cli_wants_help(argc, argv)) {
        fputs(usage, stdout);
        return CLI_OK;
    }
    const char *path = NULL, *prim = NULL, *out = NULL;
    long n = 1, seed = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (strcmp(a, "-n") == 0 && has_value) {
            if (parse_count(argv[++i], 1, 100000, &n)) return cli_usage_error(usage, "-n takes 1 .. 100000");
        } else if (strcmp(a, "--seed") == 0 && has_value) {
            if (parse_count(argv[++i], 0, 0x7fffffffL, &seed)) return cli_usage_error(usage, "--seed takes 0 .. 2^31-1");
        } else if (strcmp(a, "-o") == 0 && has_value) out = argv[++i];
        else if (a[0] == '-' && a[1]) return cli_usage_error(usage, "unknown or incomplete option '%s'", a);
        else if (!path) path = a;
        else if (!prim) prim = a;
        else return cli_usage_error(usage, "unexpected argument '%s'", a);
    }
    if (!path || !prim || !out) return cli_usage_error(usage, "MODEL, PRIMITIVE and -o OUT.bvh are required");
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
