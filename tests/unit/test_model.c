/* Motion model: decoding of a hand-built primitive (warp, labels, quaternion
 * handling), the SQLite store's round trip, byte-identical saves, and clear
 * errors for absent, truncated and corrupt files. */
#include "tests/support/testutil.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/offline/cluster_tree_build.h"
#include "runtime/synth/model.h"
#include "runtime/synth/model_store.h"

enum { NJ = 3, NF = 10, NC = 5, NT = 4 };

/* Greville abscissa of coefficient i of the clamped uniform cubic basis on [0, 1]:
 * coefficients equal to them reproduce the identity (linear precision). */
static double greville(int i)
{
    double sum = 0;
    for (int k = i + 1; k <= i + 3; k++) {
        double t = (double)(k - 3) / (NC - 3);
        sum += t < 0 ? 0 : t > 1 ? 1 : t;
    }
    return sum / 3;
}

/* A 3-joint chain; one primitive whose mean walks the root 1 m along +z over
 * 10 canonical frames with identity rotations, one spatial component moving the
 * root sideways, one temporal component changing the pace. */
static void build_model(motion_model *m)
{
    model_init(m);
    assert_int_equal(skel_init(&m->skel, NJ), 0);
    m->skel.unit_cm = 1;
    const char *names[NJ] = {"root", "spine", "head"};
    for (int j = 0; j < NJ; j++) {
        snprintf(m->skel.joints[j].name, SKEL_NAME_MAX, "%s", names[j]);
        m->skel.joints[j].parent = j - 1;
        m->skel.joints[j].offset = vec3_make(0, j ? 20 : 0, 0);
        m->skel.joints[j].nchannels = j ? 3 : 6;
        const unsigned char ch[6] = {CHAN_XPOS, CHAN_YPOS, CHAN_ZPOS, CHAN_ZROT, CHAN_XROT, CHAN_YROT};
        memcpy(m->skel.joints[j].channels, j ? ch + 3 : ch, (size_t)m->skel.joints[j].nchannels);
    }
    m->skel.joints[2].has_end_site = 1;
    m->skel.joints[2].end_site = vec3_make(0, 10, 0);
    m->root_joint = 0;
    m->nprims = 1;
    m->prims = calloc(1, sizeof *m->prims);
    assert_non_null(m->prims);
    model_primitive *p = &m->prims[0];
    snprintf(p->name, sizeof p->name, "walk_leftStance");
    snprintf(p->action, sizeof p->action, "walk");
    snprintf(p->primitive, sizeof p->primitive, "leftStance");
    p->type = MODEL_PRIM_STANDARD;
    p->nframes = NF;
    p->ndims = 3 + 4 * NJ;
    p->ncoefs = NC;
    p->nspatial = 1;
    p->ntcoefs = NT;
    p->ntemporal = 1;
    p->temporal_scale = 2.0;
    assert_int_equal(model_prim_alloc(p, NULL), 0);
    /* the mean root z runs 0 → 1 m linearly over the canonical frames */
    for (int c = 0; c < NC; c++) {
        double *row = p->spatial_mean + (size_t)c * p->ndims;
        row[1] = 0.9;
        row[2] = greville(c);
        for (int j = 0; j < NJ; j++) row[3 + 4 * j] = 1.0;
        p->spatial_comp[(size_t)c * p->ndims] = 1.0 / sqrt(NC); /* root x */
    }
    for (int c = 0; c < NT; c++) p->temporal_comp[c] = 1.0 / sqrt(NT); /* log rate up: slower */
    p->nlabels = 1;
    snprintf(p->labels[0].name, sizeof p->labels[0].name, "left_contact");
    p->labels[0].time = NF - 1;
    assert_int_equal(gmm_alloc(&p->density, 1, 2, NULL), 0);
    p->density.weights[0] = 1;
    p->density.chol[0] = p->density.chol[3] = 1;
    assert_int_equal(gmm_prepare(&p->density, NULL), 0);
    cluster_tree_options o;
    cluster_tree_default_options(&o);
    o.nsamples = 64;
    rng r;
    rng_seed(&r, 7);
    assert_int_equal(cluster_tree_build_from_gmm(&p->tree, &p->density, &o, &r, NULL), 0);
    p->stats.nsamples = 12;
    p->stats.gmm_k = 1;
    p->stats.aic = -3.5;
    p->stats.bic = -1.25;
    p->stats.mean_loglik = 2.5;
    p->stats.loglik_p5 = -1.5;
    p->stats.median_step_cm = 100;
    p->stats.median_heading_deg = -4;
    p->stats.median_frames = 10;
    m->nedges = 1;
    m->edges = calloc(1, sizeof *m->edges);
    assert_non_null(m->edges);
}

static void test_decode_mean_and_warp(void **state)
{
    (void)state;
    motion_model m;
    build_model(&m);
    assert_int_equal(model_validate(&m, "synthetic", NULL), 0);
    model_decoder *dec = model_decoder_create(&m, NULL);
    assert_non_null(dec);
    double x[2] = {0, 0};
    /* zero temporal mean: one clip frame per canonical frame */
    assert_int_equal(model_decode_nframes(dec, 0, x), NF);
    motion mo;
    assert_int_equal(motion_init(&mo, NF + 3, NJ, 30), 0);
    int labels[1];
    assert_int_equal(model_decode(dec, 0, x, &mo, 3, labels), NF);
    assert_int_equal(labels[0], NF - 1);
    for (int f = 0; f < NF; f++) {
        vec3 root = motion_trans(&mo, 3 + f)[0];
        assert_true(fabs(root.z - 100.0 * f / (NF - 1)) < 1e-9);
        assert_true(fabs(root.y - 90.0) < 1e-9);
        assert_true(fabs(motion_trans(&mo, 3 + f)[1].y - 20.0) < 1e-12); /* rest offset */
        assert_true(fabs(motion_rot(&mo, 3 + f)[2].w - 1.0) < 1e-12);
    }
    /* the spatial component moves the root sideways by x * 1/sqrt(NC) m */
    x[0] = 0.5;
    assert_int_equal(model_decode(dec, 0, x, &mo, 0, NULL), NF);
    assert_true(fabs(motion_trans(&mo, 4)[0].x - 50.0 / sqrt(NC)) < 1e-9);
    /* temporal latent 2 = PCA coordinate 1 (scale 2): log rate + 1/2, about 1.65 frames per step */
    x[0] = 0;
    x[1] = 2.0;
    int n = model_decode_nframes(dec, 0, x);
    assert_int_equal(n, (int)lround((NF - 1) * exp(0.5)) + 1);
    assert_int_equal(model_decode(dec, 0, x, &mo, 0, labels), -1); /* too small a buffer */
    motion big;
    assert_int_equal(motion_init(&big, n, NJ, 30), 0);
    assert_int_equal(model_decode(dec, 0, x, &big, 0, labels), n);
    assert_int_equal(labels[0], n - 1);
    assert_true(fabs(motion_trans(&big, n - 1)[0].z - 100.0) < 1e-9); /* same path, more frames */
    motion_free(&big);
    motion_free(&mo);
    model_decoder_destroy(dec);
    model_free(&m);
}

static void test_decode_normalises_quaternions(void **state)
{
    (void)state;
    motion_model m;
    build_model(&m);
    model_primitive *p = &m.prims[0];
    /* a non-unit mean quaternion (2, 0, 0, 2) decodes to a unit one about x */
    for (int c = 0; c < NC; c++) {
        double *q = p->spatial_mean + (size_t)c * p->ndims + 3 + 4;
        q[0] = 2;
        q[1] = 2;
    }
    model_decoder *dec = model_decoder_create(&m, NULL);
    assert_non_null(dec);
    double x[2] = {0, 0};
    motion mo;
    assert_int_equal(motion_init(&mo, NF, NJ, 30), 0);
    assert_int_equal(model_decode(dec, 0, x, &mo, 0, NULL), NF);
    quat q = motion_rot(&mo, 5)[1];
    assert_true(fabs(quat_dot(q, q) - 1) < 1e-12);
    assert_true(fabs(q.w - sqrt(0.5)) < 1e-12 && fabs(q.x - sqrt(0.5)) < 1e-12);
    motion_free(&mo);
    model_decoder_destroy(dec);
    model_free(&m);
}

static void assert_same_model(const motion_model *a, const motion_model *b)
{
    assert_int_equal(a->skel.njoints, b->skel.njoints);
    for (int j = 0; j < a->skel.njoints; j++) {
        assert_string_equal(a->skel.joints[j].name, b->skel.joints[j].name);
        assert_int_equal(a->skel.joints[j].parent, b->skel.joints[j].parent);
        assert_int_equal(a->skel.joints[j].nchannels, b->skel.joints[j].nchannels);
        assert_memory_equal(a->skel.joints[j].channels, b->skel.joints[j].channels,
                            (size_t)a->skel.joints[j].nchannels);
        assert_memory_equal(&a->skel.joints[j].offset, &b->skel.joints[j].offset, sizeof(vec3));
        assert_int_equal(a->skel.joints[j].has_end_site, b->skel.joints[j].has_end_site);
    }
    assert_int_equal(a->nprims, b->nprims);
    assert_int_equal(a->root_joint, b->root_joint);
    const model_primitive *p = &a->prims[0], *q = &b->prims[0];
    assert_string_equal(p->name, q->name);
    assert_int_equal(p->type, q->type);
    assert_memory_equal(p->spatial_mean, q->spatial_mean, (size_t)p->ncoefs * p->ndims * sizeof(double));
    assert_memory_equal(p->spatial_comp, q->spatial_comp, (size_t)p->ncoefs * p->ndims * sizeof(double));
    assert_memory_equal(p->temporal_comp, q->temporal_comp, (size_t)p->ntcoefs * sizeof(double));
    assert_true(p->temporal_scale == q->temporal_scale);
    assert_int_equal(p->nlabels, q->nlabels);
    assert_string_equal(p->labels[0].name, q->labels[0].name);
    assert_memory_equal(p->density.chol, q->density.chol, 4 * sizeof(double));
    assert_int_equal(p->tree.nnodes, q->tree.nnodes);
    /* derived on load as the builder sets it: searches size their scratch by it */
    assert_true(q->tree.max_children > 0);
    assert_int_equal(p->tree.max_children, q->tree.max_children);
    assert_memory_equal(p->tree.samples, q->tree.samples, (size_t)p->tree.nsamples * 2 * sizeof(double));
    assert_memory_equal(p->tree.nodes, q->tree.nodes, (size_t)p->tree.nnodes * sizeof(cluster_node));
    assert_true(p->stats.aic == q->stats.aic && p->stats.median_heading_deg == q->stats.median_heading_deg);
    assert_int_equal(a->nedges, b->nedges);
}

static void test_store_round_trip_and_identical_bytes(void **state)
{
    (void)state;
    motion_model m, back;
    build_model(&m);
    const char *p1 = test_tmp_path("a.model"), *p2 = test_tmp_path("b.model");
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(model_save(p1, &m, &d), 0);
    assert_int_equal(model_load(p1, &back, &d), 0);
    assert_same_model(&m, &back);
    /* saving what was loaded gives the same bytes (no timestamps, fixed order) */
    assert_int_equal(model_save(p2, &back, &d), 0);
    size_t l1, l2;
    char *b1 = test_read_bytes(p1, &l1), *b2 = test_read_bytes(p2, &l2);
    assert_non_null(b1);
    assert_non_null(b2);
    assert_int_equal(l1, l2);
    assert_memory_equal(b1, b2, l1);
    /* overwriting an existing model works and leaves no temporary files */
    assert_int_equal(model_save(p1, &m, &d), 0);
    DIR *dir = opendir(test_tmp_dir());
    assert_non_null(dir);
    for (struct dirent *e; (e = readdir(dir));) assert_null(strstr(e->d_name, ".tmp"));
    closedir(dir);
    assert_int_equal(d.errors, 0);
    free(b1);
    free(b2);
    model_free(&back);
    model_free(&m);
    diag_sink_free(&d);
}

static void expect_load_error(const char *path, const char *fragment)
{
    diag_sink d;
    diag_sink_init(&d);
    motion_model m;
    assert_int_equal(model_load(path, &m, &d), -1);
    char buf[512];
    diag_first_error(&d, buf, sizeof buf);
    assert_non_null(strstr(buf, path));
    if (fragment && !strstr(buf, fragment)) fail_msg("expected '%s' in: %s", fragment, buf);
    assert_int_equal(m.nprims, 0);
    model_free(&m);
    diag_sink_free(&d);
}

static void test_load_errors(void **state)
{
    (void)state;
    expect_load_error(test_tmp_path("absent.model"), "cannot read");
    motion_model m;
    build_model(&m);
    const char *good = test_tmp_path("good.model");
    assert_int_equal(model_save(good, &m, NULL), 0);
    model_free(&m);
    size_t len;
    char *bytes = test_read_bytes(good, &len);
    assert_non_null(bytes);
    /* truncated: the first half of the file */
    const char *trunc = test_tmp_path("trunc.model");
    FILE *f = fopen(trunc, "wb");
    fwrite(bytes, 1, len / 2, f);
    fclose(f);
    expect_load_error(trunc, NULL);
    /* corrupt: a page of the data overwritten */
    const char *bad = test_tmp_path("corrupt.model");
    for (size_t i = 4096; i < 8192 && i < len; i++) bytes[i] = (char)(i * 31);
    f = fopen(bad, "wb");
    fwrite(bytes, 1, len, f);
    fclose(f);
    expect_load_error(bad, NULL);
    /* not a database at all */
    const char *text = test_tmp_path("text.model");
    test_write_file(text, "HIERARCHY\nROOT Hips\n");
    expect_load_error(text, NULL);
    free(bytes);
}

static void test_failed_save_leaves_no_file(void **state)
{
    (void)state;
    motion_model m;
    build_model(&m);
    m.prims[0].labels[0].time = 99; /* off the timeline: the model is invalid */
    const char *path = test_tmp_path("invalid.model");
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(model_save(path, &m, &d), -1);
    FILE *f = fopen(path, "rb");
    assert_null(f);
    char buf[256];
    assert_non_null(strstr(diag_first_error(&d, buf, sizeof buf), "label"));
    diag_sink_free(&d);
    model_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_decode_mean_and_warp),
        cmocka_unit_test(test_decode_normalises_quaternions),
        cmocka_unit_test(test_store_round_trip_and_identical_bytes),
        cmocka_unit_test(test_load_errors),
        cmocka_unit_test(test_failed_save_leaves_no_file),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
