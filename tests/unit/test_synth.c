/* test_synth.c — the synthesis runtime on a small model trained here from real capture
 * (Bandai-Namco walks, HDM05 high grabs): constraints reached, determinism, seams,
 * sidecar round trip, and malformed or unsupported plans refused. */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/bvh.h"
#include "runtime/offline/train.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/motion_eval.h"
#include "runtime/synth/sidecar.h"
#include "runtime/synth/synth.h"
#include "tests/support/testmodel.h"
#include "tests/support/testutil.h"

#define BANDAI "bandai-namco-research-motiondataset/dataset-2/"

static motion_model model;
static const char *model_file;

static int setup(void **state)
{
    (void)state;
    return test_small_model("synth", 3, NULL, NULL, &model, &model_file);
}

static int teardown(void **state)
{
    (void)state;
    model_free(&model);
    return 0;
}

/* A plan from motionc-ir JSON text. */
static void parse_plan(const char *json, ir_plan *p)
{
    diag_sink d;
    diag_sink_init(&d);
    int rc = ir_parse("plan.json", json, strlen(json), p, &d);
    diag_print(&d, stderr);
    diag_sink_free(&d);
    assert_int_equal(rc, 0);
}

static void run_plan_opts(ir_plan *p, const synth_options *opts, motion *mo, sidecar *sc)
{
    synth_options o = *opts;
    diag_sink d;
    diag_sink_init(&d);
    int rc = synth_plan(&model, model_file, p, &o, mo, sc, NULL, &d);
    diag_print(&d, stderr);
    diag_sink_free(&d);
    assert_int_equal(rc, 0);
    assert_true(mo->nframes > 10);
}

static void run_plan(ir_plan *p, uint64_t seed, motion *mo, sidecar *sc)
{
    synth_options o;
    synth_options_default(&o);
    o.seed = seed;
    run_plan_opts(p, &o, mo, sc);
}

/* Planted-foot slide (motion_eval.h) of a walk's steady part: the small model has no start or
 * end steps, so the walk starts and ends mid-stride with a foot in motion; judge it from the
 * end of the first step to the start of the last. */
static double steady_slide(const motion *mo, const sidecar *sc)
{
    const sidecar_action *a = &sc->actions[0];
    assert_true(a->nprims >= 4);
    int first = a->prims[0].last, last = a->prims[a->nprims - 1].first;
    int nj = model.skel.njoints;
    motion steady = {last - first + 1, nj, mo->fps, mo->trans + (size_t)first * nj, mo->rot + (size_t)first * nj};
    meval_report r;
    assert_int_equal(meval_run("synth", &model.skel, &steady, NULL, &r, NULL), 0);
    double v = r.slide_cm_s;
    meval_free(&r);
    return v;
}

static const char walk_json[] =
    "{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\",\n"
    " \"start\": {\"position\": [10, 0, -20], \"facing_deg\": 0},\n"
    " \"actions\": [{\"action\": \"walk\", \"source\": {\"file\": \"t.wi\", \"line\": 1, \"text\": \"walk.\"},\n"
    "   \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\",\n"
    "     \"points\": [[10, null, -20], [10, null, 100], [14, null, 200], [20, null, 300]]}]}]}\n";

static vec3 joint_at(const motion *mo, int frame, int joint)
{
    vec3 *g = malloc((size_t)model.skel.njoints * sizeof *g);
    assert_non_null(g);
    fk_frame(&model.skel, mo, frame, g, NULL);
    vec3 p = g[joint];
    free(g);
    return p;
}

static void test_walk_reaches_path_end(void **state)
{
    (void)state;
    ir_plan p;
    parse_plan(walk_json, &p);
    motion mo;
    sidecar sc;
    run_plan(&p, 1, &mo, &sc);
    /* measured on the motion itself, not taken from the sidecar */
    vec3 h = joint_at(&mo, mo.nframes - 1, model.root_joint);
    double err = hypot(h.x - 20, h.z - 300);
    printf("hips at path end: %.2f cm from the target (%d frames)\n", err, mo.nframes);
    assert_true(err <= 5.0);
    /* the hips walked forward the whole way, never back */
    vec3 start = joint_at(&mo, 0, model.root_joint);
    assert_true(fabs(start.z + 20) < 10.0 && fabs(start.x - 10) < 10.0);
    assert_int_equal(sc.nactions, 1);
    assert_int_equal(sc.actions[0].nconstraints, 1);
    assert_true(fabs(sc.actions[0].constraints[0].error_cm - err) < 0.01);
    assert_int_equal(sc.actions[0].first, 0);
    assert_int_equal(sc.actions[0].last, mo.nframes - 1);
    assert_string_equal(sc.actions[0].source_text, "walk.");
    assert_true(sc.actions[0].nprims >= 4); /* 3.2 m in steps of ~60 cm */
    assert_int_equal(sc.nframes, mo.nframes);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

/* A path that leaves at a right angle to the facing is faced on the spot first
 * (the captured steps turn about 35 degrees each), then walked to its end. */
static void test_walk_faces_a_path_to_the_side(void **state)
{
    (void)state;
    ir_plan p;
    parse_plan("{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\",\n"
               " \"start\": {\"position\": [0, 0, 0], \"facing_deg\": 0},\n"
               " \"actions\": [{\"action\": \"walk\", \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\",\n"
               "   \"points\": [[0, null, 0], [-150, null, 0], [-300, null, 10]]}]}]}\n",
               &p);
    motion mo;
    sidecar sc;
    run_plan(&p, 1, &mo, &sc);
    vec3 h = joint_at(&mo, mo.nframes - 1, model.root_joint);
    double err = hypot(h.x + 300, h.z - 10);
    printf("path to the side: first %s (%s), hips end %.2f cm from the target\n", sc.actions[0].prims[0].name,
           sc.actions[0].prims[0].origin == SIDECAR_COMPOSED ? "composed" : "captured", err);
    assert_int_equal(sc.actions[0].prims[0].origin, SIDECAR_COMPOSED);
    assert_true(err <= 5.0);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

/* The right hand's contact target relative to the worker, inside the reach
 * envelope the model measured (its middle). */
static vec3 envelope_target(vec3 stand)
{
    int reach = model_find(&model, "pickRight_reach");
    assert_true(reach >= 0);
    const model_stats *st = &model.prims[reach].stats;
    assert_true(st->ncontacts > 0);
    vec3 mid = vec3_scale(vec3_add(st->contact_min_cm, st->contact_max_cm), 0.5);
    /* stance frame x left, y up, z forward; facing +Z: left is +X */
    return vec3_make(stand.x + mid.x, mid.y, stand.z + mid.z);
}

/* A plan whose first action picks with the right hand at `at` (the keyframe's
 * action continues with `rest`, then come the actions `more`). */
static void pick_json(char *buf, size_t size, vec3 at, const char *rest, const char *more)
{
    int n = snprintf(buf, size,
                     "{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\",\n"
                     " \"actions\": [{\"action\": \"pick\", \"hand\": \"right\",\n"
                     "   \"constraints\": [{\"type\": \"keyframe\", \"joint\": \"RightHand\", \"label\": \"contact\",\n"
                     "     \"position\": [%.3f, %.3f, %.3f]}]%s}%s]}\n",
                     at.x, at.y, at.z, rest, more);
    assert_true(n > 0 && (size_t)n < size);
}

static void test_pick_reaches_hand_target(void **state)
{
    (void)state;
    vec3 t = envelope_target(vec3_make(0, 0, 0));
    char json[1024];
    pick_json(json, sizeof json, vec3_make(t.x + 4, t.y - 3, t.z + 5),
              ",\n   \"events\": [{\"event\": \"attach\", \"label\": \"contact\", \"joint\": \"Hand_R\", \"object\": \"7\"}]", "");
    ir_plan p;
    parse_plan(json, &p);
    motion mo;
    sidecar sc;
    run_plan(&p, 1, &mo, &sc);
    const sidecar_action *a = &sc.actions[0];
    assert_int_equal(a->nconstraints, 1);
    int hand = skel_find(&model.skel, "Hand_R");
    vec3 h = joint_at(&mo, a->constraints[0].frame, hand);
    double err = vec3_dist(h, vec3_make(t.x + 4, t.y - 3, t.z + 5));
    printf("hand at contact: %.3f cm from the target (frame %d)\n", err, a->constraints[0].frame);
    assert_true(err <= 2.0);
    /* the attach event sits at the contact label's frame */
    assert_int_equal(a->nevents, 1);
    assert_int_equal(a->events[0].frame, a->constraints[0].frame);
    assert_string_equal(a->events[0].object, "7");
    int found = 0;
    for (size_t i = 0; i < a->nlabels; i++) found |= strcmp(a->labels[i].label, "contact") == 0;
    assert_true(found);
    /* captured reach, composed grasp, captured retrieve (and, the plan ending there, steps back to the stance
     * when the retrieve did not bring the worker back) */
    assert_true(a->nprims == 3 || (a->nprims == 4 && strcmp(a->prims[3].name, "stepBack") == 0 &&
                                   a->prims[3].origin == SIDECAR_COMPOSED));
    assert_string_equal(a->prims[0].name, "pickRight_reach");
    assert_int_equal(a->prims[0].origin, SIDECAR_CAPTURED);
    assert_string_equal(a->prims[1].name, "grasp");
    assert_int_equal(a->prims[1].origin, SIDECAR_COMPOSED);
    assert_int_equal(a->prims[2].origin, SIDECAR_CAPTURED);
    assert_non_null(a->composition);
    /* the same pick with the contact 5 frames later than the model's own timing */
    int natural = a->constraints[0].frame, want = natural + 5;
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
    char *cut = strstr(json, "]}],\n");
    assert_non_null(cut);
    char timed[1200];
    snprintf(timed, sizeof timed, "%.*s], \"time_s\": %.6f}]%s", (int)(cut - json), json, want / model.fps, cut + 3);
    parse_plan(timed, &p);
    run_plan(&p, 1, &mo, &sc);
    a = &sc.actions[0];
    printf("contact at frame %d for time_s %.3f (frame %d; untimed %d), %.3f cm off\n", a->constraints[0].frame,
           want / model.fps, want, natural, a->constraints[0].error_cm);
    assert_true(abs(a->constraints[0].frame - want) <= 1);
    assert_true(a->constraints[0].error_cm <= 2.0);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

/* Every optimised step stays above the 5th percentile of its primitive's
 * training latents' log-likelihood, even when its constraints pull it away (a hand target 25 cm off
 * the reach's natural contact, a path bent harder than the steps like). */
static void test_steps_stay_natural(void **state)
{
    (void)state;
    vec3 t = envelope_target(vec3_make(0, 0, 0));
    char json[2048];
    pick_json(json, sizeof json, vec3_make(t.x - 15, t.y - 20, t.z + 10), "",
              ",\n  {\"action\": \"walk\", \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\",\n"
              "     \"points\": [[0, null, 0], [60, null, 90], [0, null, 180], [60, null, 270]]}]}");
    ir_plan p;
    parse_plan(json, &p);
    motion mo;
    sidecar sc;
    run_plan(&p, 1, &mo, &sc);
    int checked = 0;
    for (size_t a = 0; a < sc.nactions; a++)
        for (size_t k = 0; k < sc.actions[a].nprims; k++) {
            const sidecar_prim *sp = &sc.actions[a].prims[k];
            int pi = model_find(&model, sp->name);
            if (sp->origin != SIDECAR_CAPTURED || pi < 0) continue;
            double p5 = model.prims[pi].stats.loglik_p5;
            if (!(sp->loglik >= p5))
                fail_msg("%s (action %zu step %zu): log-likelihood %.2f below its 5th percentile %.2f", sp->name, a, k,
                         sp->loglik, p5);
            checked++;
        }
    printf("%d optimised steps, all above their training latents' 5th percentile\n", checked);
    assert_true(checked >= 4);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

static void write_outputs(uint64_t seed, const char *bvh, const char *json)
{
    ir_plan p;
    parse_plan(walk_json, &p);
    motion mo;
    sidecar sc;
    run_plan(&p, seed, &mo, &sc);
    assert_int_equal(bvh_write_file(bvh, &model.skel, &mo, NULL), 0);
    assert_int_equal(sidecar_write_file(&sc, json, NULL), 0);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

static void test_same_seed_same_bytes(void **state)
{
    (void)state;
    write_outputs(7, test_tmp_path("a.bvh"), test_tmp_path("a.json"));
    write_outputs(7, test_tmp_path("b.bvh"), test_tmp_path("b.json"));
    size_t la, lb, ja, jb;
    char *a = test_read_bytes(test_tmp_path("a.bvh"), &la), *b = test_read_bytes(test_tmp_path("b.bvh"), &lb);
    char *x = test_read_bytes(test_tmp_path("a.json"), &ja), *y = test_read_bytes(test_tmp_path("b.json"), &jb);
    assert_true(la == lb && memcmp(a, b, la) == 0);
    assert_true(ja == jb && memcmp(x, y, ja) == 0);
    free(a);
    free(b);
    free(x);
    free(y);
}

static void test_sidecar_round_trip(void **state)
{
    (void)state;
    const char *path = test_tmp_path("a.json");
    write_outputs(7, test_tmp_path("a.bvh"), path);
    sidecar sc;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(sidecar_read_file(path, &sc, &d), 0);
    char *again = sidecar_dumps(&sc);
    size_t len;
    char *orig = test_read_bytes(path, &len);
    assert_non_null(again);
    assert_true(strlen(again) + 1 == len && memcmp(again, orig, len - 1) == 0);
    assert_int_equal(sc.seed, 7);
    assert_non_null(sidecar_action_at(&sc, 0));
    assert_null(sidecar_action_at(&sc, sc.nframes));
    free(again);
    free(orig);
    sidecar_free(&sc);
    /* a broken sidecar names the file and the JSON path */
    test_write_file(test_tmp_path("bad.json"),
                    "{\"format\": \"motionc-sidecar\", \"version\": 1, \"ir\": \"\", \"model\": {\"file\": \"m\", "
                    "\"fps\": 30, \"joints\": 2}, \"seed\": 1, \"frames\": 3, \"actions\": [{\"index\": 0, "
                    "\"action\": \"walk\", \"hand\": \"none\", \"frames\": [2, 1]}]}");
    assert_int_equal(sidecar_read_file(test_tmp_path("bad.json"), &sc, &d), -1);
    char buf[256];
    diag_first_error(&d, buf, sizeof buf);
    assert_non_null(strstr(buf, "bad.json"));
    assert_non_null(strstr(buf, "actions[0]"));
    assert_non_null(strstr(buf, "frames"));
    diag_sink_free(&d);
}

/* Largest joint acceleration (cm/frame^2) at frame f. */
static double frame_acc(const vec3 *g, int nj, int f)
{
    double m = 0;
    for (int j = 0; j < nj; j++) {
        vec3 a = vec3_add(vec3_sub(g[(size_t)(f + 1) * nj + j], vec3_scale(g[(size_t)f * nj + j], 2)),
                          g[(size_t)(f - 1) * nj + j]);
        if (vec3_len(a) > m) m = vec3_len(a);
    }
    return m;
}

static void test_seams_show_no_acceleration_spike(void **state)
{
    (void)state;
    /* a walk that ends mid-stride (the small model has no end steps) joined to a standing reach:
     * the hardest seam this model has */
    vec3 t = envelope_target(vec3_make(20, 0, 300));
    char json[2048];
    snprintf(json, sizeof json,
             "{\"format\": \"motionc-ir\", \"version\": 1, \"units\": \"cm\", \"up\": \"y\",\n"
             " \"start\": {\"position\": [10, 0, -20], \"facing_deg\": 0},\n"
             " \"actions\": [{\"action\": \"walk\", \"constraints\": [{\"type\": \"trajectory\", \"joint\": \"Hips\",\n"
             "     \"points\": [[10, null, -20], [10, null, 100], [14, null, 200], [20, null, 300]]}]},\n"
             "  {\"action\": \"pick\", \"hand\": \"right\", \"constraints\": [{\"type\": \"keyframe\",\n"
             "     \"joint\": \"Hand_R\", \"label\": \"contact\", \"position\": [%.3f, %.3f, %.3f]}]}]}\n",
             t.x, t.y, t.z);
    ir_plan p;
    parse_plan(json, &p);
    motion mo;
    sidecar sc;
    run_plan(&p, 1, &mo, &sc);
    int nj = model.skel.njoints;
    vec3 *g = malloc((size_t)mo.nframes * nj * sizeof *g);
    assert_non_null(g);
    fk_range(&model.skel, &mo, 0, mo.nframes, g);
    /* the data's own: interior frames of the primitives, away from every seam */
    double interior = 0, seam = 0;
    for (int f = 1; f + 1 < mo.nframes; f++) {
        int near = 0;
        for (size_t a = 0; a < sc.nactions; a++)
            for (size_t i = 0; i < sc.actions[a].nprims; i++)
                near |= (a > 0 || i > 0) && abs(f - sc.actions[a].prims[i].first) <= 2;
        double acc = frame_acc(g, nj, f);
        if (near && acc > seam) seam = acc;
        if (!near && acc > interior) interior = acc;
    }
    printf("max acceleration: seams %.2f, primitive interiors %.2f cm/frame^2\n", seam, interior);
    assert_true(seam > 0 && interior > 0);
    assert_true(seam <= 1.25 * interior);
    free(g);
    motion_free(&mo);
    sidecar_free(&sc);
    ir_free(&p);
}

/* Mean horizontal speed (cm/s) of the left ankle over its plants as the sidecar's
 * labels give them: from a left_contact to the next left_liftoff. */
static double planted_speed(const motion *mo, const sidecar *sc)
{
    const sidecar_action *a = &sc->actions[0];
    int ankle = skel_find(&model.skel, "Foot_L"), nj = model.skel.njoints, pairs = 0;
    vec3 *g = malloc((size_t)mo->nframes * nj * sizeof *g);
    assert_non_null(g);
    fk_range(&model.skel, mo, 0, mo->nframes, g);
    /* the heel is down while the ankle is within footlock's 3 cm of its lowest; after heel-off (before
     * the toe-off the liftoff label marks) the ankle rolls forward over the toes */
    double sum = 0, lowest = HUGE_VAL;
    for (int f = 0; f < mo->nframes; f++) lowest = fmin(lowest, g[(size_t)f * nj + ankle].y);
    for (size_t i = 0; i < a->nlabels; i++) {
        if (strcmp(a->labels[i].label, "left_contact")) continue;
        int from = a->labels[i].frame, to = INT_MAX;
        for (size_t k = 0; k < a->nlabels; k++)
            if (strcmp(a->labels[k].label, "left_liftoff") == 0 && a->labels[k].frame > from && a->labels[k].frame < to)
                to = a->labels[k].frame;
        for (int f = from; to < mo->nframes && f < to; f++) {
            vec3 p = g[(size_t)f * nj + ankle], q = g[(size_t)(f + 1) * nj + ankle];
            if (fmax(p.y, q.y) > lowest + 3.0) continue;
            sum += hypot(q.x - p.x, q.z - p.z) * mo->fps;
            pairs++;
        }
    }
    free(g);
    assert_true(pairs > 10);
    return sum / pairs;
}

/* Planted feet do not slide: on the labelled plants the ankle stays put (and moves without
 * foot locking); the measure (motion_eval.h, every frame near the floor, swing
 * included) is no worse than the capture's own, within 10 %. */
static void test_planted_feet_do_not_slide(void **state)
{
    (void)state;
    ir_plan p;
    parse_plan(walk_json, &p);
    motion mo, loose;
    sidecar sc, sl;
    synth_options o;
    synth_options_default(&o);
    run_plan_opts(&p, &o, &mo, &sc);
    o.footlock = 0;
    run_plan_opts(&p, &o, &loose, &sl);
    double locked = planted_speed(&mo, &sc), unlocked = planted_speed(&loose, &sl);
    meval_report cap_r;
    skeleton cs;
    motion cm;
    assert_int_equal(bvh_read_file(test_mocap_path(BANDAI "dataset-2_walk_normal_002.bvh"), &cs, &cm, NULL), 0);
    assert_int_equal(meval_run("capture", &cs, &cm, NULL, &cap_r, NULL), 0);
    double slide = steady_slide(&mo, &sc);
    printf("planted left ankle: %.2f cm/s locked, %.2f unlocked; slide measure %.2f cm/s, capture %.2f cm/s\n",
           locked, unlocked, slide, cap_r.slide_cm_s);
    assert_true(locked < 1.0);
    assert_true(unlocked > 2.0 * locked);
    assert_true(slide <= 1.1 * cap_r.slide_cm_s);
    meval_free(&cap_r);
    motion_free(&cm);
    skel_free(&cs);
    motion_free(&mo);
    motion_free(&loose);
    sidecar_free(&sc);
    sidecar_free(&sl);
    ir_free(&p);
}

/* synth_plan refuses the plan, leaves no output and says why (fragment of its first error). */
static void expect_refused(ir_plan *p, const char *fragment)
{
    diag_sink d;
    diag_sink_init(&d);
    motion mo;
    sidecar sc;
    synth_options o;
    synth_options_default(&o);
    assert_int_equal(synth_plan(&model, model_file, p, &o, &mo, &sc, NULL, &d), -1);
    assert_int_equal(mo.nframes, 0);
    assert_int_equal(sc.nactions, 0);
    char buf[512];
    diag_first_error(&d, buf, sizeof buf);
    printf("refused: %s\n", buf);
    assert_non_null(strstr(buf, fragment));
    diag_sink_free(&d);
}

/* A plan of one action with a single keyframe (joint, label, position) is refused naming fragment. */
static void expect_keyframe_refused(ir_action_kind kind, ir_hand hand, const char *joint, const char *label, vec3 at,
                                    const char *fragment)
{
    ir_plan p;
    ir_plan_init(&p, "code");
    ir_action *a = ir_add_action(&p, kind);
    a->hand = hand;
    ir_add_keyframe(a, joint, label, ir_point_xyz(at));
    expect_refused(&p, fragment);
    ir_free(&p);
}

static void test_bad_plans_are_refused(void **state)
{
    (void)state;
    ir_plan p;
    /* a joint the skeleton lacks */
    expect_keyframe_refused(IR_PICK, IR_HAND_RIGHT, "Tail", "contact", vec3_make(0, 140, 60),
                            "joint \"Tail\" is not in the skeleton");
    /* a NaN target */
    expect_keyframe_refused(IR_PICK, IR_HAND_RIGHT, "Hand_R", "contact", vec3_make(0, NAN, 60), "NaN");
    /* an empty trajectory */
    ir_plan_init(&p, "code");
    ir_action *a = ir_add_action(&p, IR_WALK);
    ir_add_trajectory(a, "Hips", NULL, 0);
    expect_refused(&p, "empty trajectory");
    ir_free(&p);
    /* a walk without a path */
    ir_plan_init(&p, "code");
    ir_add_action(&p, IR_WALK);
    expect_refused(&p, "trajectory");
    ir_free(&p);
    /* hand tasks: keyframes on the hands, with their labels */
    expect_keyframe_refused(IR_SCREW, IR_HAND_RIGHT, "Head", "contact", vec3_make(0, 100, 50),
                            "screw takes keyframes on the hands only, not on Head");
    /* look_at without the point, turn without the angle */
    ir_plan_init(&p, "code");
    ir_add_action(&p, IR_LOOK_AT);
    expect_refused(&p, "look_at needs params.look_at");
    ir_free(&p);
    ir_plan_init(&p, "code");
    ir_add_action(&p, IR_TURN);
    expect_refused(&p, "turn needs params.angle_deg");
    ir_free(&p);
    /* the test model has no sidesteps; a sidestep without a side is refused first */
    ir_plan_init(&p, "code");
    a = ir_add_action(&p, IR_SIDESTEP);
    a->params.present = IR_PARAM_DISTANCE | IR_PARAM_DIRECTION;
    a->params.distance_cm = 40;
    a->params.direction = IR_SIDE_LEFT;
    expect_refused(&p, "the model has no primitive for sidestep");
    ir_free(&p);
    /* a label no primitive of the action has */
    expect_keyframe_refused(IR_PICK, IR_HAND_RIGHT, "Hand_R", "grip", vec3_make(0, 140, 60),
                            "pick has the labels start_contact, contact and end_contact, not \"grip\"");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_walk_reaches_path_end),
        cmocka_unit_test(test_walk_faces_a_path_to_the_side),
        cmocka_unit_test(test_pick_reaches_hand_target),
        cmocka_unit_test(test_steps_stay_natural),
        cmocka_unit_test(test_same_seed_same_bytes),
        cmocka_unit_test(test_sidecar_round_trip),
        cmocka_unit_test(test_seams_show_no_acceleration_spike),
        cmocka_unit_test(test_planted_feet_do_not_slide),
        cmocka_unit_test(test_bad_plans_are_refused),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
