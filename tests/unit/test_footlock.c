/* Foot locking: a synthetic sliding stance built from a real Bandai-Namco pose
 * (pinned, no pop, bone lengths kept, pelvis lowered when out of reach), and
 * plant detection plus locking on a real walk. */
#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bvh.h"
#include "runtime/synth/footlock.h"

#define STAND "bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh"
#define WALK "bandai-namco-research-motiondataset/dataset-2/dataset-2_walk_normal_001.bvh"

typedef struct {
    skeleton s;
    motion m;
    footlock_leg legs[2];
    diag_sink d;
} fixture;

static void load(fixture *fx, const char *rel)
{
    diag_sink_init(&fx->d);
    assert_int_equal(bvh_read_file(test_mocap_path(rel), &fx->s, &fx->m, &fx->d), 0);
    assert_int_equal(footlock_leg_find(&fx->s, FOOTLOCK_LEFT, &fx->legs[0], &fx->d), 0);
    assert_int_equal(footlock_leg_find(&fx->s, FOOTLOCK_RIGHT, &fx->legs[1], &fx->d), 0);
}

static void unload(fixture *fx)
{
    motion_free(&fx->m);
    skel_free(&fx->s);
    diag_sink_free(&fx->d);
}

/* Frame 0 repeated nframes times with the Hips' local translation moving by
 * step per frame: both feet slide with the body. */
static void sliding_stance(const fixture *fx, motion *out, int nframes, vec3 step)
{
    assert_int_equal(motion_init(out, nframes, fx->s.njoints, fx->m.fps), 0);
    int hips = skel_find(&fx->s, "Hips");
    assert_true(hips >= 0);
    for (int f = 0; f < nframes; f++) {
        memcpy(motion_trans(out, f), motion_trans(&fx->m, 0), sizeof(vec3) * fx->s.njoints);
        memcpy(motion_rot(out, f), motion_rot(&fx->m, 0), sizeof(quat) * fx->s.njoints);
        motion_trans(out, f)[hips] = vec3_add(motion_trans(out, f)[hips], vec3_scale(step, f));
    }
}

static vec3 joint_pos(const fixture *fx, const motion *m, int f, int j)
{
    vec3 g[SKEL_MAX_JOINTS];
    fk_frame(&fx->s, m, f, g, NULL);
    return g[j];
}

static double horizontal_speed(const fixture *fx, const motion *m, int f, int j)
{
    vec3 a = joint_pos(fx, m, f, j), b = joint_pos(fx, m, f + 1, j);
    return hypot(b.x - a.x, b.z - a.z);
}

static double max_ankle_accel(const fixture *fx, const motion *m, int j)
{
    double worst = 0;
    for (int f = 1; f + 1 < m->nframes; f++) {
        vec3 a = joint_pos(fx, m, f - 1, j), b = joint_pos(fx, m, f, j), c = joint_pos(fx, m, f + 1, j);
        worst = fmax(worst, vec3_len(vec3_add(vec3_sub(c, vec3_scale(b, 2)), a)));
    }
    return worst;
}

static void assert_leg_lengths(const fixture *fx, const motion *m)
{
    for (int f = 0; f < m->nframes; f++) {
        vec3 g[SKEL_MAX_JOINTS];
        fk_frame(&fx->s, m, f, g, NULL);
        for (int i = 0; i < 2; i++) {
            const footlock_leg *l = &fx->legs[i];
            assert_true(fabs(vec3_dist(g[l->knee], g[l->hip]) - vec3_len(fx->s.joints[l->knee].offset)) < 1e-6);
            assert_true(fabs(vec3_dist(g[l->ankle], g[l->knee]) - vec3_len(fx->s.joints[l->ankle].offset)) < 1e-6);
        }
    }
}

#define NF 90
#define PLANT_FIRST 20
#define PLANT_LAST 70

/* Contact labels with both feet planted from PLANT_FIRST to PLANT_LAST and free elsewhere. */
static void plant_both_feet(unsigned char contact[2][NF])
{
    for (int i = 0; i < 2; i++) {
        memset(contact[i], 0, NF);
        memset(contact[i] + PLANT_FIRST, 1, PLANT_LAST - PLANT_FIRST + 1);
    }
}

static void test_sliding_stance_pinned(void **state)
{
    (void)state;
    fixture fx;
    load(&fx, STAND);
    motion m;
    double step = 0.3; /* cm per frame, 9 cm/s: a slow slide detection by speed would accept */
    sliding_stance(&fx, &m, NF, vec3_make(step, 0, 0.1));
    unsigned char contact[2][NF];
    plant_both_feet(contact);
    const unsigned char *labels[2] = {contact[0], contact[1]};
    footlock_options o;
    footlock_options_default(&o);
    o.blend_frames = 10;
    motion locked;
    assert_int_equal(motion_copy(&locked, &m), 0);
    footlock_report rep;
    assert_int_equal(footlock_apply(&fx.s, &locked, fx.legs, 2, labels, &o, &rep, &fx.d), 0);
    assert_int_equal(rep.plants, 2);
    assert_true(rep.max_error_cm < 0.01);
    for (int i = 0; i < 2; i++) {
        int ankle = fx.legs[i].ankle;
        double slide_before = 0, slide_after = 0;
        for (int f = PLANT_FIRST; f < PLANT_LAST; f++) {
            slide_before = fmax(slide_before, horizontal_speed(&fx, &m, f, ankle));
            slide_after = fmax(slide_after, horizontal_speed(&fx, &locked, f, ankle));
        }
        assert_true(slide_before > 0.3);
        if (slide_after > 1e-3) fail_msg("ankle still slides %.5f cm/frame", slide_after);
        /* frames outside the ramps (and the pelvis drop's smoothing after them) are untouched */
        for (int f = 0; f < NF; f++)
            if (f < PLANT_FIRST - 2 * o.blend_frames || f > PLANT_LAST + 2 * o.blend_frames)
                assert_true(vec3_dist(joint_pos(&fx, &m, f, ankle), joint_pos(&fx, &locked, f, ankle)) < 1e-9);
        /* no pop: the ankle goes onto its pin along lerp(slide, pin, w) with
         * smootherstep w, so |a| <= 2 |w'| |v| + |w''| |pin - slide| */
        double far = 0.5 * (PLANT_LAST - PLANT_FIRST) * step * 1.06 + o.blend_frames * step * 1.06;
        double bound = 2 * 1.875 * step * 1.06 / o.blend_frames + 5.77 * far / (o.blend_frames * o.blend_frames);
        double acc = max_ankle_accel(&fx, &locked, ankle);
        printf("footlock: ankle %d slide %.3f -> %.6f cm/frame, max accel %.3f (bound %.3f)\n", i, slide_before,
               slide_after, acc, bound);
        assert_true(acc <= bound);
    }
    assert_leg_lengths(&fx, &locked);

    /* without ramps the same lock pops */
    o.blend_frames = 0;
    motion hard;
    assert_int_equal(motion_copy(&hard, &m), 0);
    assert_int_equal(footlock_apply(&fx.s, &hard, fx.legs, 2, labels, &o, NULL, &fx.d), 0);
    assert_true(max_ankle_accel(&fx, &hard, fx.legs[0].ankle) > 2.0);
    motion_free(&hard);
    motion_free(&locked);
    motion_free(&m);
    unload(&fx);
}

/* The body slides fast while the feet are planted: the pins leave the legs'
 * reach and the pelvis is lowered just enough. */
static void test_out_of_reach_lowers_hips(void **state)
{
    (void)state;
    fixture fx;
    load(&fx, STAND);
    motion m;
    double step = 1.0;
    sliding_stance(&fx, &m, NF, vec3_make(step, 0, 0));
    unsigned char contact[2][NF];
    plant_both_feet(contact);
    const unsigned char *labels[2] = {contact[0], contact[1]};
    footlock_options o;
    footlock_options_default(&o);
    footlock_report rep;
    motion locked;
    assert_int_equal(motion_copy(&locked, &m), 0);
    assert_int_equal(footlock_apply(&fx.s, &locked, fx.legs, 2, labels, &o, &rep, &fx.d), 0);
    /* pins up to 25 cm behind or ahead of the hips: the leg of about 80 cm
     * needs the hips about 4 cm lower (80 - sqrt(80^2 - 25^2)) */
    printf("footlock: hips drop %.2f cm\n", rep.max_hips_drop_cm);
    assert_true(rep.max_hips_drop_cm > 1.5);
    assert_true(rep.max_hips_drop_cm < 80 - sqrt(80 * 80 - 25.0 * 25.0) + 2);
    if (rep.max_error_cm > 0.01) fail_msg("pinned ankle %.4f cm off", rep.max_error_cm);
    assert_leg_lengths(&fx, &locked);
    int hips = skel_find(&fx.s, "Hips");
    /* before the plant the body is untouched; at its end it is lowered */
    assert_true(fabs(joint_pos(&fx, &locked, 5, hips).y - joint_pos(&fx, &m, 5, hips).y) < 1e-9);
    assert_true(joint_pos(&fx, &locked, PLANT_LAST, hips).y < joint_pos(&fx, &m, PLANT_LAST, hips).y - 1.5);
    motion_free(&locked);
    motion_free(&m);
    unload(&fx);
}

/* Slide of the capture's measure: mean horizontal speed of the ankle over
 * frames where it is within 1 cm of its lowest height. */
static double plant_slide(const fixture *fx, const motion *m, int ankle)
{
    double lowest = HUGE_VAL, sum = 0;
    int n = 0;
    for (int f = 0; f < m->nframes; f++) lowest = fmin(lowest, joint_pos(fx, m, f, ankle).y);
    for (int f = 0; f + 1 < m->nframes; f++)
        if (joint_pos(fx, m, f, ankle).y < lowest + 1.0) sum += horizontal_speed(fx, m, f, ankle), n++;
    return n ? sum / n * m->fps : 0;
}

static void test_walk_detect_and_lock(void **state)
{
    (void)state;
    fixture fx;
    load(&fx, WALK);
    int nf = fx.m.nframes;
    footlock_options o;
    footlock_options_default(&o);
    unsigned char *contact[2] = {malloc(nf), malloc(nf)};
    int plants[2] = {0, 0};
    for (int i = 0; i < 2; i++) {
        assert_int_equal(footlock_detect(&fx.s, &fx.m, &fx.legs[i], &o, contact[i], &fx.d), 0);
        int on = 0;
        for (int f = 0; f < nf; f++) {
            on += contact[i][f];
            plants[i] += contact[i][f] && (f == 0 || !contact[i][f - 1]);
        }
        /* a walk of several steps: each foot planted a few times, about half the time */
        assert_true(plants[i] >= 2);
        assert_true(on > nf / 5 && on < nf * 4 / 5);
    }
    motion locked;
    assert_int_equal(motion_copy(&locked, &fx.m), 0);
    const unsigned char *labels[2] = {contact[0], contact[1]};
    footlock_report rep;
    assert_int_equal(footlock_apply(&fx.s, &locked, fx.legs, 2, labels, &o, &rep, &fx.d), 0);
    assert_int_equal(rep.plants, plants[0] + plants[1]);
    assert_leg_lengths(&fx, &locked);
    for (int i = 0; i < 2; i++) {
        double before = plant_slide(&fx, &fx.m, fx.legs[i].ankle), after = plant_slide(&fx, &locked, fx.legs[i].ankle);
        /* and during detected plants the ankle does not move at all */
        double inside = 0;
        for (int f = 0; f + 1 < nf; f++)
            if (contact[i][f] && contact[i][f + 1]) inside = fmax(inside, horizontal_speed(&fx, &locked, f, fx.legs[i].ankle));
        printf("footlock walk: leg %d, %d plants, slide %.2f -> %.2f cm/s, max in plant %.5f cm/frame, drop %.2f\n",
               i, plants[i], before, after, inside, rep.max_hips_drop_cm);
        assert_true(after < before);
        assert_true(inside < 1e-3);
    }
    free(contact[0]);
    free(contact[1]);
    motion_free(&locked);
    unload(&fx);
}

static void test_rejects_bad_legs(void **state)
{
    (void)state;
    fixture fx;
    load(&fx, STAND);
    footlock_leg bad = fx.legs[0];
    bad.knee = fx.legs[1].knee; /* not the hip's child */
    unsigned char *c = calloc((size_t)fx.m.nframes, 1);
    footlock_options o;
    footlock_options_default(&o);
    assert_int_equal(footlock_detect(&fx.s, &fx.m, &bad, &o, c, &fx.d), -1);
    const unsigned char *labels[1] = {c};
    assert_int_equal(footlock_apply(&fx.s, &fx.m, &bad, 1, labels, &o, NULL, &fx.d), -1);
    assert_int_equal(fx.d.errors, 2);
    free(c);
    unload(&fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sliding_stance_pinned),
        cmocka_unit_test(test_out_of_reach_lowers_hips),
        cmocka_unit_test(test_walk_detect_and_lock),
        cmocka_unit_test(test_rejects_bad_legs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
