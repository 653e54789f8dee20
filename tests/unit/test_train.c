/* Training on a few real clips (Bandai-Namco walks, HDM05 grabs retargeted):
 * identical bytes from two runs, sampled walk steps whose planted feet slide no
 * more than the capture's (all the forward walks), and clear errors with no model file for absent,
 * corrupt or mis-specified data; FPCA reconstruction under 2 cm for every
 * primitive of a default-style manifest (the default model's reach, place, back
 * step and raise data, a few forward walks). */
#include "tests/support/testmodel.h"
#include "tests/support/testutil.h"

#include <glob.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "runtime/core/bvh.h"
#include "runtime/offline/segment.h"
#include "runtime/offline/train.h"
#include "runtime/synth/model_store.h"

#define BANDAI "bandai-namco-research-motiondataset/dataset-2/"

/* The small manifest (GMMs of up to 3 components, seed 5), extra_sources appended;
 * returns the line the extra part starts on. */
static int write_manifest(const char *path, const char *extra_sources)
{
    return test_write_small_manifest(path, 3, 5, NULL, extra_sources);
}

static const char *model_path(void) { return test_tmp_path("small.model"); }

/* Trains the small model once for the tests that read it. */
static int setup(void **state)
{
    (void)state;
    const char *mf = test_tmp_path("small.train");
    write_manifest(mf, NULL);
    train_report rep;
    if (test_train_model(mf, model_path(), 2, &rep)) return -1;
    /* the contents check reads the report: keep it for the test */
    train_report *keep = malloc(sizeof *keep);
    if (!keep) return -1;
    *keep = rep;
    *state = keep;
    return 0;
}

static int teardown(void **state)
{
    train_report *rep = *state;
    if (rep) train_report_free(rep);
    free(rep);
    return 0;
}

static void test_training_twice_gives_identical_bytes(void **state)
{
    (void)state;
    const char *mf = test_tmp_path("small.train");
    const char *again = test_tmp_path("again.model");
    assert_int_equal(test_train_model(mf, again, 1, NULL), 0); /* other thread count, same bytes */
    size_t l1, l2;
    char *a = test_read_bytes(model_path(), &l1), *b = test_read_bytes(again, &l2);
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(l1, l2);
    assert_memory_equal(a, b, l1);
    free(a);
    free(b);
}

static void test_model_contents(void **state)
{
    const train_report *rep = *state;
    motion_model m;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(model_load(model_path(), &m, &d), 0);
    const char *expected[] = {"walk_leftStance", "walk_rightStance", "pickRight_reach", "pickRight_retrieve"};
    for (size_t i = 0; i < sizeof expected / sizeof expected[0]; i++)
        if (model_find(&m, expected[i]) < 0) fail_msg("model lacks %s", expected[i]);
    const model_primitive *reach = &m.prims[model_find(&m, "pickRight_reach")];
    assert_int_equal(reach->type, MODEL_PRIM_START);
    int has_contact = 0;
    for (int l = 0; l < reach->nlabels; l++) has_contact |= strcmp(reach->labels[l].name, "contact") == 0;
    assert_true(has_contact);
    /* grabs reach high: the contact envelope lies above the head's height range */
    assert_true(reach->stats.ncontacts == 4 && reach->stats.contact_min_cm.y > 120);
    const model_primitive *ls = &m.prims[model_find(&m, "walk_leftStance")];
    assert_true(ls->stats.median_step_cm > 40 && ls->stats.median_step_cm < 100);
    /* an edge leftStance → rightStance exists */
    int l = model_find(&m, "walk_leftStance"), r = model_find(&m, "walk_rightStance"), found = 0;
    for (int e = 0; e < m.nedges; e++) found |= m.edges[e].from == l && m.edges[e].to == r;
    assert_true(found);
    assert_true(rep->nprims >= 4);
    model_free(&m);
    diag_sink_free(&d);
}

/* The default manifest's settings on its reach, place and back-step data (all
 * of it: their spread is what 95 % of the variance missed), a few forward walks
 * and raises: every primitive's training clips reconstruct from their FPCA
 * coordinates with a mean joint-position error under 2 cm. */
static void test_fpca_reconstruction_under_2cm_on_default_data(void **state)
{
    (void)state;
    char root[PATH_MAX + 64], map[PATH_MAX + 64];
    test_manifest_paths(root, sizeof root, map, sizeof map);
    char text[16384];
    snprintf(text, sizeof text,
             "data_root %s\n"
             "target " BANDAI "dataset-2_walk_normal_001.bvh\n"
             "max_samples 1000\nmin_samples 3\ngmm_kmax 8\nseed 1\n"
             "spatial_tolerance_cm 0.3\ntemporal_tolerance 0.03\nvariance 0.95\n"
             "recon_tolerance_cm 1.5\nrecon_tolerance_time 0.05\n"
             "action walk walk\naction pick reach\naction place reach\naction raise reach\n"
             "source walks\n  format bvh\n"
             "  files " BANDAI "dataset-2_walk_normal_00[1-3].bvh\n"
             "  files bandai-namco-research-motiondataset/dataset-1/dataset-1_walk-back_*.bvh\n"
             "  action walk\n"
             "source grabs\n  format amc\n  files hdm05/grabHighR/*.amc\n  asf hdm05/asf/HDM_{2}.asf\n"
             "  fps 120\n  map %s\n  action pick\n"
             "source deposits\n  format amc\n  files hdm05/depositFloorR/*.amc\n  asf hdm05/asf/HDM_{2}.asf\n"
             "  fps 120\n  map %s\n  action place\n"
             "source raise\n  format bvh\n  files " BANDAI "dataset-2_raise-up-right-hand_normal_00[1-9].bvh\n"
             "  action raise\n",
             root, map, map);
    const char *mf = test_tmp_path("default_style.train");
    test_write_file(mf, text);
    train_report rep;
    assert_int_equal(test_train_model(mf, test_tmp_path("default_style.model"), 2, &rep), 0);
    const char *needed[] = {"walk_leftStance",    "walk_backLeftStance", "walk_backRightStance", "pickRight_reach",
                            "pickRight_retrieve", "placeRight_reach",    "placeRight_retrieve",  "raiseRight_reach"};
    for (size_t k = 0; k < sizeof needed / sizeof needed[0]; k++) {
        int found = 0;
        for (int i = 0; i < rep.nprims; i++) found |= rep.prims[i].trained && strcmp(rep.prims[i].name, needed[k]) == 0;
        if (!found) fail_msg("default-style model lacks %s", needed[k]);
    }
    for (int i = 0; i < rep.nprims; i++) {
        const train_prim_report *p = &rep.prims[i];
        if (!p->trained) continue;
        print_message("%-24s %4d clips  %3d spatial components  recon %.3f cm\n", p->name, p->nsamples, p->nspatial,
                      p->recon_error_cm);
        if (!(p->recon_error_cm < 2.0)) fail_msg("%s: FPCA reconstruction error %.2f cm", p->name, p->recon_error_cm);
    }
    train_report_free(&rep);
}

/* Accumulates the horizontal speed (cm/s) of the stance foot's joints (ankle and
 * ball; the foot that stays planted during the step: the right one in a
 * leftStance) over the frames where each is within 1 cm of its lowest height in
 * the clip. */
static void planted_slide(const skeleton *s, const motion *mo, int stance_right, double *sum, long *count)
{
    const char *feet[2][2] = {{"Foot_L", "Toes_L"}, {"Foot_R", "Toes_R"}};
    vec3 *g = malloc((size_t)mo->nframes * s->njoints * sizeof(vec3));
    assert_non_null(g);
    fk_range(s, mo, 0, mo->nframes, g);
    for (int k = 0; k < 2; k++) {
        int j = skel_find(s, feet[stance_right][k]);
        assert_true(j >= 0);
        double lo = INFINITY;
        for (int f = 0; f < mo->nframes; f++) lo = fmin(lo, g[(size_t)f * s->njoints + j].y);
        for (int f = 1; f + 1 < mo->nframes; f++) {
            vec3 p = g[(size_t)f * s->njoints + j];
            if (p.y > lo + 1.0) continue;
            vec3 a = g[(size_t)(f - 1) * s->njoints + j], b = g[(size_t)(f + 1) * s->njoints + j];
            *sum += hypot(b.x - a.x, b.z - a.z) * mo->fps / 2;
            (*count)++;
        }
    }
    free(g);
}

#define WALK_FILES BANDAI "dataset-2_walk_%s_*.bvh"
static const char *const walk_styles[] = {"normal", "masculine", "youthful"};

/* The capture's leftStance (0) and rightStance (1) steps, cut as training cuts them. */
static void capture_slide(double sum[2], long count[2])
{
    for (size_t st = 0; st < sizeof walk_styles / sizeof walk_styles[0]; st++) {
        char rel[128];
        snprintf(rel, sizeof rel, WALK_FILES, walk_styles[st]);
        glob_t gl;
        assert_int_equal(glob(test_mocap_path(rel), 0, NULL, &gl), 0);
        for (size_t i = 0; i < gl.gl_pathc; i++) {
            const char *file = gl.gl_pathv[i];
            skeleton s;
            motion mo;
            assert_int_equal(bvh_read_file(file, &s, &mo, NULL), 0);
            seg_body body;
            seg_params par;
            seg_params_default(&par);
            seg_result res;
            assert_int_equal(seg_body_guess(&body, &s, file, NULL), 0);
            assert_int_equal(seg_clip(&s, &mo, &body, &par, SEG_WALK, &res, file, NULL), 0);
            for (int k = 0; k < res.nsegments; k++) {
                const seg_segment *sg = &res.segments[k];
                if (sg->primitive != SEG_LEFT_STANCE && sg->primitive != SEG_RIGHT_STANCE) continue;
                int right = sg->primitive == SEG_RIGHT_STANCE;
                motion step = mo;
                step.nframes = sg->last - sg->first + 1;
                step.trans = motion_trans(&mo, sg->first);
                step.rot = motion_rot(&mo, sg->first);
                planted_slide(&s, &step, !right, &sum[right], &count[right]);
            }
            seg_result_free(&res);
            motion_free(&mo);
            skel_free(&s);
        }
        globfree(&gl);
    }
}

/* A model of every Bandai-Namco forward walk (76 clips, about 490 steps per
 * stance): steps sampled from each stance's GMM slide on their planted foot no
 * more than that stance's captured steps (the planted-contact projection in
 * train.c: without it sampled leftStance steps slid 4.94 cm/s here, the
 * capture 4.76; with it 4.60, rightStance 4.61 against 4.99). */
static void test_sampled_steps_do_not_slide_more_than_capture(void **state)
{
    (void)state;
    char root[PATH_MAX + 64], map[PATH_MAX + 64], text[PATH_MAX + 1024], files[512] = "";
    test_manifest_paths(root, sizeof root, map, sizeof map);
    for (size_t st = 0; st < sizeof walk_styles / sizeof walk_styles[0]; st++) {
        char line[128];
        snprintf(line, sizeof line, "  files " WALK_FILES "\n", walk_styles[st]);
        strncat(files, line, sizeof files - strlen(files) - 1);
    }
    snprintf(text, sizeof text,
             "data_root %s\n"
             "target " BANDAI "dataset-2_walk_normal_001.bvh\n"
             "max_samples 1000\nmin_samples 3\ngmm_kmax 8\nseed 1\n"
             "action walk walk\n"
             "source walks\n  format bvh\n%s  action walk\n",
             root, files);
    const char *mf = test_tmp_path("walks.train"), *path = test_tmp_path("walks.model");
    test_write_file(mf, text);
    assert_int_equal(test_train_model(mf, path, 2, NULL), 0);
    double csum[2] = {0, 0};
    long ccount[2] = {0, 0};
    capture_slide(csum, ccount);
    motion_model m;
    assert_int_equal(model_load(path, &m, NULL), 0);
    model_decoder *dec = model_decoder_create(&m, NULL);
    assert_non_null(dec);
    rng r;
    rng_seed(&r, 11);
    const char *prims[] = {"walk_leftStance", "walk_rightStance"};
    for (int k = 0; k < 2; k++) {
        int pi = model_find(&m, prims[k]);
        assert_true(pi >= 0);
        const model_primitive *p = &m.prims[pi];
        double x[256], ssum = 0;
        long scount = 0;
        assert_true(model_latent_dim(p) <= 256);
        for (int i = 0; i < 400; i++) {
            gmm_sample_typical(&p->density, &r, x, NULL);
            int n = model_decode_nframes(dec, pi, x);
            assert_true(n >= 5 && n < 200);
            motion mo;
            assert_int_equal(motion_init(&mo, n, m.skel.njoints, m.fps), 0);
            assert_int_equal(model_decode(dec, pi, x, &mo, 0, NULL), n);
            planted_slide(&m.skel, &mo, k == 0, &ssum, &scount);
            motion_free(&mo);
        }
        double capture = csum[k] / ccount[k], sampled = ssum / scount;
        print_message("%s planted-foot slide: capture %.2f cm/s (%ld frames), sampled steps %.2f cm/s (%ld frames)\n",
                      prims[k], capture, ccount[k], sampled, scount);
        if (!(sampled <= capture)) fail_msg("%s: sampled steps slide %.2f cm/s, the capture %.2f", prims[k], sampled, capture);
    }
    model_decoder_destroy(dec);
    model_free(&m);
}

static void expect_train_error(const char *manifest, const char *fragment)
{
    const char *out = test_tmp_path("never.model");
    diag_sink d;
    diag_sink_init(&d);
    train_options o = {NULL, NULL, 2};
    assert_int_equal(train_model_file(manifest, NULL, out, &o, NULL, &d), -1);
    char buf[1024];
    diag_first_error(&d, buf, sizeof buf);
    if (!strstr(buf, fragment)) fail_msg("expected '%s' in: %s", fragment, buf);
    FILE *f = fopen(out, "rb");
    assert_null(f);
    diag_sink_free(&d);
}

static void test_bad_data_gives_clear_error_and_no_model(void **state)
{
    (void)state;
    expect_train_error(test_tmp_path("absent.train"), "absent.train");
    /* a truncated BVH among the sources: the error names it */
    const char *bad = test_tmp_path("broken_walk.bvh");
    test_write_file(bad, "HIERARCHY\nROOT joint_Root\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition");
    char extra[1024];
    snprintf(extra, sizeof extra, "source broken\n  format bvh\n  files %s\n  action walk\n", bad);
    const char *mf = test_tmp_path("broken.train");
    write_manifest(mf, extra);
    expect_train_error(mf, "broken_walk.bvh");
    /* a glob matching nothing */
    write_manifest(mf, "source none\n  format bvh\n  files nowhere/*.bvh\n  action walk\n");
    expect_train_error(mf, "no file matches");
    /* a manifest mistake names its line */
    char where[64];
    snprintf(where, sizeof where, "broken.train:%d", write_manifest(mf, "source odd\n  format fbx\n") + 1);
    expect_train_error(mf, where);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_training_twice_gives_identical_bytes),
        cmocka_unit_test(test_model_contents),
        cmocka_unit_test(test_fpca_reconstruction_under_2cm_on_default_data),
        cmocka_unit_test(test_sampled_steps_do_not_slide_more_than_capture),
        cmocka_unit_test(test_bad_data_gives_clear_error_and_no_model),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
