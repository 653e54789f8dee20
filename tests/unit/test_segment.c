/* Segmentation: synthetic gaits and reaches with known key frames, then real
 * capture checked against the per-file tables of the data's SOURCE.md. */
#include "tests/support/testutil.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/asf.h"
#include "runtime/core/bvh.h"
#include "runtime/core/fileio.h"
#include "runtime/offline/segment.h"

/* ------------------------------------------------------------ synthetic */

/* A skeleton whose body joints hang directly off a fixed root, so each joint's
 * per-frame translation is its world position: the generator below writes
 * trajectories straight into the motion. Names are the Bandai-Namco ones. */
static const char *const synth_names[] = {"joint_Root", "Hips",       "Head",       "UpperLeg_L", "UpperLeg_R",
                                          "Foot_L",     "Foot_R",     "Toes_L",     "Toes_R",     "UpperArm_L",
                                          "UpperArm_R", "Hand_L",     "Hand_R"};
enum { J_ROOT, J_HIPS, J_HEAD, J_ULEG_L, J_ULEG_R, J_FOOT_L, J_FOOT_R, J_TOE_L, J_TOE_R, J_ARM_L, J_ARM_R, J_HAND_L,
       J_HAND_R, NJ };

static void synth_skeleton(skeleton *s, double unit_cm)
{
    assert_int_equal(skel_init(s, NJ), 0);
    s->unit_cm = unit_cm;
    for (int j = 0; j < NJ; j++) {
        snprintf(s->joints[j].name, SKEL_NAME_MAX, "%s", synth_names[j]);
        s->joints[j].parent = j == 0 ? -1 : 0;
        s->joints[j].nchannels = 3;
        s->joints[j].channels[0] = CHAN_XPOS;
        s->joints[j].channels[1] = CHAN_YPOS;
        s->joints[j].channels[2] = CHAN_ZPOS;
    }
    /* toe tips 3 cm below and 5 cm ahead of the ball: they touch the floor (y = 0) */
    for (int j = J_TOE_L; j <= J_TOE_R; j++) {
        s->joints[j].has_end_site = 1;
        s->joints[j].end_site = vec3_make(0, -3.0 / unit_cm, 5.0 / unit_cm);
    }
}

/* A walk: nswings alternating swings (first_foot first), each swing_s long with
 * double_support_s between them, standing stand_s before and after.  The feet
 * progress along travel_deg relative to the facing (0 forward, 90 to the left,
 * 180 back): leapfrogging (each foot passes the other) or, with sidestep set,
 * the lead foot stepping out and the other closing.  A turn of turn_deg is
 * spread along the path over turn_len_cm starting at turn_at_cm. */
typedef struct {
    double fps, unit_cm;
    double stand_s, swing_s, double_support_s;
    int nswings, first_foot, sidestep;
    double step_cm, travel_deg;
    double turn_deg, turn_at_cm, turn_len_cm;
    double sway_deg; /* pelvis/shoulder counter-rotation amplitude */
} gait;

static gait gait_default(void)
{
    gait g = {30, 1, 1.0, 0.45, 0.15, 8, 0, 0, 65, 0, 0, 0, 0, 8};
    return g;
}

/* Path frame: progress u along the path, lateral w (to the left of travel).
 * The path runs along +z, bending by turn_deg between turn_at and turn_at+len. */
static double path_heading(const gait *g, double u)
{
    if (g->turn_len_cm <= 0 || u <= g->turn_at_cm) return 0;
    double k = fmin((u - g->turn_at_cm) / g->turn_len_cm, 1.0);
    return k * g->turn_deg * GEOM_DEG;
}

/* World xz of path point (u, w), integrating the centre line numerically. */
static vec3 path_point(const gait *g, double u, double w)
{
    double x = 0, z = 0;
    const double du = 0.5;
    double s = 0;
    for (; s + du <= u; s += du) {
        double th = path_heading(g, s + 0.5 * du);
        x += sin(th) * du;
        z += cos(th) * du;
    }
    double th = path_heading(g, 0.5 * (s + u));
    x += sin(th) * (u - s);
    z += cos(th) * (u - s);
    double h = path_heading(g, u);
    /* left of heading h (facing (sin h, cos h)) is (cos h, -sin h) */
    return vec3_make(x + w * cos(h), 0, z - w * sin(h));
}

static double smoothstep(double s) { return s * s * (3 - 2 * s); }

/* Designed swing k: liftoff and touchdown times, foot, start and target progress. */
static double swing_liftoff_s(const gait *g, int k) { return g->stand_s + k * (g->swing_s + g->double_support_s); }

static double target_progress(const gait *g, int k)
{
    if (g->sidestep) return (k % 2 == 0 ? k / 2 + 1 : (k + 1) / 2) * g->step_cm;
    return (k == g->nswings - 1 ? k : k + 1) * g->step_cm; /* the last step closes */
}

typedef struct {
    skeleton skel;
    motion mot;
    unsigned char *planted[2]; /* designed contacts */
} synth_clip;

static void synth_free(synth_clip *c)
{
    skel_free(&c->skel);
    motion_free(&c->mot);
    free(c->planted[0]);
    free(c->planted[1]);
}

static void set_joint(synth_clip *c, int f, int j, vec3 cm)
{
    motion_trans(&c->mot, f)[j] = vec3_scale(cm, 1.0 / c->skel.unit_cm);
}

/* Rotation of body-frame vector (x left, y up, z forward) to a world heading. */
static vec3 body_to_world(double heading, vec3 v)
{
    double c = cos(heading), s = sin(heading);
    return vec3_make(v.x * c + v.z * s, v.y, -v.x * s + v.z * c);
}

static void synth_walk(synth_clip *c, const gait *g)
{
    double last_td = swing_liftoff_s(g, g->nswings - 1) + g->swing_s;
    double dur = last_td + g->stand_s;
    int n = (int)floor(dur * g->fps) + 1;
    synth_skeleton(&c->skel, g->unit_cm);
    assert_int_equal(motion_init(&c->mot, n, NJ, g->fps), 0);
    c->planted[0] = malloc((size_t)n);
    c->planted[1] = malloc((size_t)n);
    /* Progress is measured along the travel direction; the body faces
     * travel_deg to the right of it. Feet sit 10 cm either side of the hips. */
    double trav = g->travel_deg * GEOM_DEG;
    double final_u = target_progress(g, g->nswings - 1);
    for (int f = 0; f < n; f++) {
        double t = f / g->fps;
        double foot_u[2], foot_lift[2] = {0, 0};
        for (int foot = 0; foot < 2; foot++) {
            foot_u[foot] = 0;
            c->planted[foot][f] = 1;
        }
        for (int k = 0; k < g->nswings; k++) {
            int foot = (g->first_foot + k) % 2;
            double l = swing_liftoff_s(g, k), td = l + g->swing_s;
            double from = k >= 2 ? target_progress(g, k - 2) : 0, to = target_progress(g, k);
            if (t >= td) foot_u[foot] = to;
            else if (t >= l) {
                double s = (t - l) / g->swing_s;
                foot_u[foot] = from + (to - from) * smoothstep(s);
                foot_lift[foot] = sin(GEOM_PI * s);
                c->planted[foot][f] = 0;
            }
        }
        double t0 = swing_liftoff_s(g, 0), t1 = last_td;
        double hips_u = t <= t0 ? 0 : t >= t1 ? final_u : final_u * (t - t0) / (t1 - t0);
        /* the body's facing: the path heading, minus the travel angle */
        double walk_phase = t <= t0 || t >= t1 ? 0 : sin(GEOM_PI * (t - t0) / (g->swing_s + g->double_support_s));
        double path_h = path_heading(g, hips_u);
        double face = path_h - trav;
        /* travel direction in the body frame and the lateral axis of the feet */
        vec3 hips_xz = path_point(g, hips_u, 0);
        vec3 hips = vec3_make(hips_xz.x, 93, hips_xz.z);
        set_joint(c, f, J_ROOT, vec3_zero());
        set_joint(c, f, J_HIPS, hips);
        set_joint(c, f, J_HEAD, vec3_add(hips, vec3_make(0, 50, 0)));
        double pelvis = face + g->sway_deg * GEOM_DEG * walk_phase;
        double chest = face - g->sway_deg * GEOM_DEG * walk_phase;
        set_joint(c, f, J_ULEG_L, vec3_add(hips, body_to_world(pelvis, vec3_make(9, -5, 0))));
        set_joint(c, f, J_ULEG_R, vec3_add(hips, body_to_world(pelvis, vec3_make(-9, -5, 0))));
        set_joint(c, f, J_ARM_L, vec3_add(hips, body_to_world(chest, vec3_make(18, 45, 0))));
        set_joint(c, f, J_ARM_R, vec3_add(hips, body_to_world(chest, vec3_make(-18, 45, 0))));
        set_joint(c, f, J_HAND_L, vec3_add(hips, body_to_world(chest, vec3_make(22, -5, 8 * walk_phase))));
        set_joint(c, f, J_HAND_R, vec3_add(hips, body_to_world(chest, vec3_make(-22, -5, -8 * walk_phase))));
        for (int foot = 0; foot < 2; foot++) {
            /* the foot's base lateral offset in the path frame: +-10 cm across the
             * facing, expressed along (u) and across (w) the travel direction */
            double side = foot == 0 ? 10 : -10;
            double base_u = side * sin(trav), base_w = side * cos(trav);
            vec3 p = path_point(g, foot_u[foot] + base_u, base_w);
            double h = path_heading(g, foot_u[foot] + base_u) - trav;
            vec3 ankle = vec3_make(p.x, 8 + 12 * foot_lift[foot], p.z);
            vec3 toe = vec3_add(ankle, body_to_world(h, vec3_make(0, -5, 14)));
            set_joint(c, f, foot == 0 ? J_FOOT_L : J_FOOT_R, ankle);
            set_joint(c, f, foot == 0 ? J_TOE_L : J_TOE_R, toe);
        }
    }
}

static void segment_ok(const synth_clip *c, int what, seg_result *r)
{
    diag_sink d;
    diag_sink_init(&d);
    seg_body b;
    seg_params p;
    seg_params_default(&p);
    assert_int_equal(seg_body_guess(&b, &c->skel, "synthetic", &d), 0);
    int rc = seg_clip(&c->skel, &c->mot, &b, &p, what, r, "synthetic", &d);
    if (rc) {
        char buf[256];
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    }
    diag_sink_free(&d);
}

/* Detected contacts equal the designed ones except within tol frames of a
 * designed transition. */
static void assert_contacts(const synth_clip *c, const seg_result *r, double tol_s)
{
    int n = c->mot.nframes, tol = (int)ceil(tol_s * c->mot.fps);
    for (int foot = 0; foot < 2; foot++)
        for (int f = 0; f < n; f++) {
            if (r->foot_contact[foot][f] == c->planted[foot][f]) continue;
            int near = 0;
            for (int g = f - tol; g <= f + tol; g++)
                if (g > 0 && g < n && c->planted[foot][g] != c->planted[foot][g - 1]) near = 1;
            if (!near) fail_msg("foot %d frame %d: detected %d, designed %d", foot, f, r->foot_contact[foot][f],
                                c->planted[foot][f]);
        }
}

static int count_primitive(const seg_result *r, seg_primitive p)
{
    int n = 0;
    for (int i = 0; i < r->nsegments; i++) n += r->segments[i].primitive == p;
    return n;
}

/* Walk segments not starting where the previous one ended. */
static int chain_breaks(const seg_result *r)
{
    int breaks = 0, prev = -1;
    for (int i = 0; i < r->nsegments; i++) {
        if (!seg_primitive_is_walk(r->segments[i].primitive)) continue;
        if (prev >= 0 && r->segments[i].first != r->segments[prev].last) breaks++;
        prev = i;
    }
    return breaks;
}

static void assert_chained(const seg_result *r) { assert_int_equal(chain_breaks(r), 0); }

static void print_segments(const seg_result *r)
{
    for (int i = 0; i < r->nsegments; i++) {
        const seg_segment *s = &r->segments[i];
        fprintf(stderr, "  %-20s %-5s [%4d %4d] len %6.1f dh %7.1f\n", seg_primitive_name(s->primitive),
                seg_hand_name(s->hand), s->first, s->last, s->step_length_cm, s->heading_change_deg);
    }
}

/* Straight walk from standing to standing: begin, alternating stances, end. */
static void check_straight_walk(double fps, double unit_cm, int first_foot, seg_result *out)
{
    gait g = gait_default();
    g.fps = fps;
    g.unit_cm = unit_cm;
    g.first_foot = first_foot;
    synth_clip c;
    synth_walk(&c, &g);
    segment_ok(&c, SEG_WALK, out);
    assert_contacts(&c, out, 0.1);
    assert_int_equal(out->nswings, g.nswings);
    /* begin + 6 stances + end */
    if (out->nsegments != g.nswings) print_segments(out);
    assert_int_equal(out->nsegments, g.nswings);
    assert_int_equal(out->segments[0].primitive, first_foot ? SEG_BEGIN_RIGHT_STANCE : SEG_BEGIN_LEFT_STANCE);
    for (int i = 1; i < g.nswings - 1; i++) {
        int foot = (first_foot + i) % 2;
        assert_int_equal(out->segments[i].primitive, foot ? SEG_RIGHT_STANCE : SEG_LEFT_STANCE);
        /* hips travel one step (hips speed is constant: final / walking time) */
        double v = target_progress(&g, g.nswings - 1) / (g.nswings * g.swing_s + (g.nswings - 1) * g.double_support_s);
        assert_true(fabs(out->segments[i].step_length_cm - v * (g.swing_s + g.double_support_s)) < 6);
        assert_true(fabs(out->segments[i].heading_change_deg) < 5);
        /* the stance foot's touchdown opens the step, the swing foot's closes it */
        const seg_segment *s = &out->segments[i];
        assert_true(s->nlabels >= 3);
        assert_int_equal(s->labels[0].frame, s->first);
        assert_int_equal(s->labels[s->nlabels - 1].frame, s->last);
        assert_int_equal(s->labels[s->nlabels - 1].kind, foot ? SEG_LABEL_RIGHT_CONTACT : SEG_LABEL_LEFT_CONTACT);
    }
    int last_foot = (first_foot + g.nswings - 1) % 2;
    assert_int_equal(out->segments[g.nswings - 1].primitive, last_foot ? SEG_END_RIGHT_STANCE : SEG_END_LEFT_STANCE);
    assert_chained(out);
    synth_free(&c);
}

static void test_straight_walk(void **state)
{
    (void)state;
    seg_result a, b, m;
    check_straight_walk(30, 1, 0, &a);
    check_straight_walk(120, 1, 0, &b);
    check_straight_walk(30, 100, 1, &m); /* skeleton in metres, right foot first */
    /* the same key times at 30 and 120 fps (within a 30 fps frame) */
    assert_int_equal(a.nsegments, b.nsegments);
    for (int i = 0; i < a.nsegments; i++) {
        assert_int_equal(a.segments[i].primitive, b.segments[i].primitive);
        assert_true(fabs(a.segments[i].first / 30.0 - b.segments[i].first / 120.0) <= 1 / 30.0 + 1e-9);
        assert_true(fabs(a.segments[i].last / 30.0 - b.segments[i].last / 120.0) <= 1 / 30.0 + 1e-9);
        assert_true(fabs(a.segments[i].step_length_cm - m.segments[i].step_length_cm) < 1e-6);
    }
    seg_result_free(&a);
    seg_result_free(&b);
    seg_result_free(&m);
}

/* A 90 degree turn spread over about two steps of a longer walk. */
static void check_turn(double turn_deg)
{
    gait g = gait_default();
    g.nswings = 12;
    g.turn_deg = turn_deg;
    g.turn_at_cm = 5 * g.step_cm;
    g.turn_len_cm = 2 * g.step_cm;
    synth_clip c;
    synth_walk(&c, &g);
    seg_result r;
    segment_ok(&c, SEG_WALK, &r);
    int turns = 0;
    double total = 0;
    for (int i = 0; i < r.nsegments; i++) {
        const seg_segment *s = &r.segments[i];
        total += s->heading_change_deg;
        if (s->primitive == SEG_TURN_LEFT_RIGHT_STANCE || s->primitive == SEG_TURN_RIGHT_LEFT_STANCE) {
            turns++;
            assert_true(s->heading_change_deg * turn_deg > 0);
        }
    }
    if (turns < 1 || turns > 2) print_segments(&r);
    assert_true(turns >= 1 && turns <= 2);
    assert_true(fabs(total - turn_deg) < 5);
    assert_int_equal(count_primitive(&r, SEG_LEFT_STANCE) + count_primitive(&r, SEG_RIGHT_STANCE) + turns + 2,
                     r.nsegments);
    assert_chained(&r);
    seg_result_free(&r);
    synth_free(&c);
}

static void test_turns(void **state)
{
    (void)state;
    check_turn(90);
    check_turn(-90);
}

static void test_sidestep_and_backward(void **state)
{
    (void)state;
    const struct {
        double travel_deg;
        int sidestep, first_foot;
        seg_primitive expect;
    } cases[] = {
        {90, 1, 0, SEG_SIDESTEP_LEFT},
        {-90, 1, 1, SEG_SIDESTEP_RIGHT},
        {180, 0, 0, SEG_BACK_LEFT_STANCE},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        gait g = gait_default();
        g.nswings = 10;
        g.step_cm = cases[i].sidestep ? 40 : 50;
        g.travel_deg = cases[i].travel_deg;
        g.sidestep = cases[i].sidestep;
        g.first_foot = cases[i].first_foot;
        synth_clip c;
        synth_walk(&c, &g);
        seg_result r;
        segment_ok(&c, SEG_WALK, &r);
        assert_contacts(&c, &r, 0.1);
        int hits = count_primitive(&r, cases[i].expect);
        if (cases[i].sidestep) {
            /* 10 swings: begin, 4 cycles of lead + close (one chained swing
             * left over), end */
            if (hits != 3 && hits != 4) print_segments(&r);
            assert_true(hits >= 3 && hits <= 4);
            for (int k = 0; k < r.nsegments; k++)
                if (r.segments[k].primitive == cases[i].expect)
                    assert_true(fabs(r.segments[k].step_length_cm - g.step_cm) < 10); /* the body moves one step per cycle */
        } else {
            assert_true(hits + count_primitive(&r, SEG_BACK_RIGHT_STANCE) >= 6);
        }
        assert_int_equal(count_primitive(&r, SEG_LEFT_STANCE) + count_primitive(&r, SEG_RIGHT_STANCE), 0);
        seg_result_free(&r);
        synth_free(&c);
    }
}

/* Clip cut mid-walk: no begin/end, partial swings counted, no segment for them. */
static void test_cut_walk(void **state)
{
    (void)state;
    gait g = gait_default();
    synth_clip full;
    synth_walk(&full, &g);
    /* keep the frames from mid first swing to mid last swing */
    int a = (int)((swing_liftoff_s(&g, 1) + 0.5 * g.swing_s) * g.fps);
    int b = (int)((swing_liftoff_s(&g, g.nswings - 2) + 0.5 * g.swing_s) * g.fps);
    synth_clip c = {0};
    assert_int_equal(skel_copy(&c.skel, &full.skel), 0);
    assert_int_equal(motion_init(&c.mot, b - a + 1, NJ, g.fps), 0);
    memcpy(c.mot.trans, motion_trans(&full.mot, a), (size_t)(b - a + 1) * NJ * sizeof(vec3));
    seg_result r;
    segment_ok(&c, SEG_WALK, &r);
    /* swings 1 .. nswings-2, the first and last ones partial */
    assert_int_equal(r.nswings, g.nswings - 2);
    assert_int_equal(count_primitive(&r, SEG_BEGIN_LEFT_STANCE) + count_primitive(&r, SEG_BEGIN_RIGHT_STANCE), 0);
    assert_int_equal(count_primitive(&r, SEG_END_LEFT_STANCE) + count_primitive(&r, SEG_END_RIGHT_STANCE), 0);
    /* complete swings 2 .. nswings-3 each give a step */
    assert_int_equal(r.nsegments, g.nswings - 4);
    seg_result_free(&r);
    synth_free(&c);
    synth_free(&full);
}

/* Standing; one or both hands move to a target, hold, come back. */
static void synth_reach(synth_clip *c, double fps, int hands, vec3 target_local, double hold_s)
{
    const double still = 0.8, move = 0.6;
    double dur = 2 * still + 2 * move + hold_s;
    int n = (int)floor(dur * fps) + 1;
    synth_skeleton(&c->skel, 1);
    assert_int_equal(motion_init(&c->mot, n, NJ, fps), 0);
    c->planted[0] = calloc((size_t)n, 1);
    c->planted[1] = calloc((size_t)n, 1);
    const double face = 30 * GEOM_DEG; /* facing 30 degrees left of +z, away from the origin */
    vec3 hips = vec3_make(100, 93, -40);
    for (int f = 0; f < n; f++) {
        double t = f / fps, k;
        if (t < still) k = 0;
        else if (t < still + move) k = smoothstep((t - still) / move);
        else if (t < still + move + hold_s) k = 1;
        else if (t < still + 2 * move + hold_s) k = 1 - smoothstep((t - still - move - hold_s) / move);
        else k = 0;
        set_joint(c, f, J_ROOT, vec3_zero());
        set_joint(c, f, J_HIPS, hips);
        set_joint(c, f, J_HEAD, vec3_add(hips, vec3_make(0, 50, 0)));
        set_joint(c, f, J_ULEG_L, vec3_add(hips, body_to_world(face, vec3_make(9, -5, 0))));
        set_joint(c, f, J_ULEG_R, vec3_add(hips, body_to_world(face, vec3_make(-9, -5, 0))));
        set_joint(c, f, J_ARM_L, vec3_add(hips, body_to_world(face, vec3_make(18, 45, 0))));
        set_joint(c, f, J_ARM_R, vec3_add(hips, body_to_world(face, vec3_make(-18, 45, 0))));
        for (int side = 0; side < 2; side++) {
            double sx = side == 0 ? 1 : -1;
            vec3 rest = vec3_make(22 * sx, 85, 0); /* relative to the hips' floor point */
            vec3 goal = vec3_make(target_local.x * (side == 1 ? 1 : -1), target_local.y, target_local.z);
            int moving = hands == 2 || hands == side;
            vec3 local = moving ? vec3_lerp(rest, goal, k) : rest;
            vec3 floor_pt = vec3_make(hips.x, 0, hips.z);
            set_joint(c, f, side == 0 ? J_HAND_L : J_HAND_R, vec3_add(floor_pt, body_to_world(face, local)));
            vec3 ankle = vec3_add(vec3_make(hips.x, 8, hips.z), body_to_world(face, vec3_make(10 * sx, 0, 0)));
            set_joint(c, f, side == 0 ? J_FOOT_L : J_FOOT_R, ankle);
            set_joint(c, f, side == 0 ? J_TOE_L : J_TOE_R, vec3_add(ankle, body_to_world(face, vec3_make(0, -5, 14))));
            c->planted[side][f] = 1;
        }
    }
}

static const seg_label *find_label(const seg_segment *s, seg_label_kind k)
{
    for (int i = 0; i < s->nlabels; i++)
        if (s->labels[i].kind == k) return &s->labels[i];
    return NULL;
}

static void test_reach_right_hand(void **state)
{
    (void)state;
    const double fps[] = {30, 120};
    for (int i = 0; i < 2; i++) {
        synth_clip c;
        vec3 target = vec3_make(-15, 160, 40); /* right hand: 15 cm right, up, forward */
        synth_reach(&c, fps[i], 1, target, 0.5);
        seg_result r;
        segment_ok(&c, SEG_WALK | SEG_REACHES, &r);
        if (r.nsegments != 2) print_segments(&r);
        assert_int_equal(r.nsegments, 2);
        const seg_segment *reach = &r.segments[0], *ret = &r.segments[1];
        assert_int_equal(reach->primitive, SEG_REACH);
        assert_int_equal(ret->primitive, SEG_RETRIEVE);
        assert_int_equal(reach->hand, SEG_HAND_RIGHT);
        assert_int_equal(ret->hand, SEG_HAND_RIGHT);
        assert_int_equal(reach->last, ret->first);
        /* contact inside the hold [1.4 s, 1.9 s]; hold labels at its ends */
        double tc = reach->last / fps[i];
        assert_true(tc >= 1.4 - 1e-9 && tc <= 1.9 + 1e-9);
        const seg_label *s0 = find_label(reach, SEG_LABEL_START_CONTACT), *s1 = find_label(ret, SEG_LABEL_END_CONTACT);
        assert_non_null(s0);
        assert_non_null(s1);
        assert_true(fabs(s0->frame / fps[i] - 1.4) < 0.1);
        assert_true(fabs(s1->frame / fps[i] - 1.9) < 0.1);
        assert_non_null(find_label(reach, SEG_LABEL_CONTACT));
        if (fabs(reach->first / fps[i] - 0.8) >= 0.15 || fabs(ret->last / fps[i] - 2.5) >= 0.15) print_segments(&r);
        /* motion starts at 0.8 s and is back at rest at 2.5 s */
        assert_true(fabs(reach->first / fps[i] - 0.8) < 0.15);
        assert_true(fabs(ret->last / fps[i] - 2.5) < 0.15);
        assert_true(vec3_dist(reach->contact_local_cm, target) < 1.0);
        seg_result_free(&r);
        synth_free(&c);
    }
}

static void test_reach_both_hands_no_hold(void **state)
{
    (void)state;
    synth_clip c;
    synth_reach(&c, 30, 2, vec3_make(-20, 20, 45), 0); /* both hands down to the floor, no hold */
    seg_result r;
    segment_ok(&c, SEG_REACHES, &r);
    assert_int_equal(r.nsegments, 2);
    assert_int_equal(r.segments[0].hand, SEG_HAND_BOTH);
    assert_null(find_label(&r.segments[0], SEG_LABEL_START_CONTACT));
    assert_true(fabs(r.segments[0].last / 30.0 - 1.4) < 0.1);
    assert_true(fabs(r.segments[0].contact_local_cm.y - 20) < 1.0);
    assert_true(fabs(r.segments[0].contact_local2_cm.x - 20) < 1.0); /* left hand mirrored */
    seg_result_free(&r);
    synth_free(&c);
}

static void test_errors_and_roles(void **state)
{
    (void)state;
    synth_clip c;
    gait g = gait_default();
    synth_walk(&c, &g);
    diag_sink d;
    diag_sink_init(&d);
    seg_body b;
    char buf[256];
    /* renamed foot: no preset fits; explicit names report the role */
    snprintf(c.skel.joints[J_FOOT_L].name, SKEL_NAME_MAX, "LeftAnkle");
    assert_int_equal(seg_body_guess(&b, &c.skel, "clip.bvh", &d), -1);
    assert_int_equal(seg_body_resolve(&b, &c.skel, &seg_roles_bandai, "clip.bvh", &d), -1);
    assert_non_null(strstr(diag_first_error(&d, buf, sizeof buf), "clip.bvh"));
    assert_non_null(strstr(d.items[1].message, "left_foot"));
    assert_non_null(strstr(d.items[1].message, "Foot_L"));
    seg_role_names names = seg_roles_bandai;
    names.joint[SEG_ROLE_LEFT_FOOT] = "LeftAnkle";
    assert_int_equal(seg_body_resolve(&b, &c.skel, &names, "clip.bvh", &d), 0);
    assert_int_equal(b.joint[SEG_ROLE_LEFT_FOOT], J_FOOT_L);
    assert_int_equal(seg_role_from_name("right_toe"), SEG_ROLE_RIGHT_TOE);
    assert_int_equal(seg_role_from_name("tail"), -1);

    seg_params p;
    seg_params_default(&p);
    seg_result r;
    size_t before = d.errors;
    motion short_clip;
    assert_int_equal(motion_init(&short_clip, 1, NJ, 30), 0);
    assert_int_equal(seg_clip(&c.skel, &short_clip, &b, &p, SEG_WALK, &r, "clip.bvh", &d), -1);
    assert_int_equal(r.nsegments, 0);
    assert_null(r.segments);
    motion_free(&short_clip);
    p.contact_height_off_cm = 1; /* below the "on" threshold */
    assert_int_equal(seg_clip(&c.skel, &c.mot, &b, &p, SEG_WALK, &r, "clip.bvh", &d), -1);
    seg_params_default(&p);
    motion_trans(&c.mot, 10)[J_HAND_R].x = NAN;
    assert_int_equal(seg_clip(&c.skel, &c.mot, &b, &p, SEG_WALK, &r, "clip.bvh", &d), -1);
    assert_non_null(strstr(d.items[d.count - 1].message, "frame 10"));
    assert_int_equal(d.errors, before + 3);
    diag_sink_free(&d);
    synth_free(&c);
}

static void test_report(void **state)
{
    (void)state;
    gait g = gait_default();
    synth_clip w, h;
    synth_walk(&w, &g);
    synth_reach(&h, 30, 1, vec3_make(-15, 160, 40), 0.5);
    seg_result rw, rh;
    segment_ok(&w, SEG_WALK, &rw);
    segment_ok(&h, SEG_WALK | SEG_REACHES, &rh);
    seg_report rep;
    seg_report_init(&rep);
    seg_report_add(&rep, &rw);
    seg_report_add(&rep, &rw);
    seg_report_add(&rep, &rh);
    assert_int_equal(rep.clips, 3);
    assert_int_equal(rep.swings, 2 * g.nswings);
    assert_int_equal(rep.segments[SEG_LEFT_STANCE][SEG_HAND_NONE], 2 * count_primitive(&rw, SEG_LEFT_STANCE));
    assert_int_equal(rep.sources[SEG_LEFT_STANCE][SEG_HAND_NONE], 2);
    assert_int_equal(rep.segments[SEG_REACH][SEG_HAND_RIGHT], 1);
    char *text = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&text, &len);
    seg_report_print(&rep, mem);
    fclose(mem);
    assert_non_null(strstr(text, "3 clips"));
    /* one line per walk primitive, three per hand primitive */
    int lines = 0;
    for (char *p = text; *p; p++) lines += *p == '\n';
    assert_int_equal(lines, 2 + (SEG_PRIMITIVE_COUNT - 2) + 2 * 3);
    /* "no data" exactly on the primitives without segments */
    for (char *line = text; *line; line = strchr(line, '\n') + 1) {
        char name[32] = "", hand[8] = "";
        int segs = -1;
        if (sscanf(line, "%31s %7s %d", name, hand, &segs) == 3 || sscanf(line, "%31s %d", name, &segs) == 2) {
            char *eol = strchr(line, '\n'), *mark = strstr(line, "no data");
            assert_true((mark && mark < eol) == (segs == 0));
            if (strcmp(name, "reach") == 0 && strcmp(hand, "right") == 0) assert_int_equal(segs, 1);
            if (strcmp(name, "sidestepLeft") == 0) assert_int_equal(segs, 0);
        }
    }
    free(text);
    seg_result_free(&rw);
    seg_result_free(&rh);
    synth_free(&w);
    synth_free(&h);
}

/* ---------------------------------------------------------- real capture */

/* One row of the Bandai-Namco SOURCE.md per-file table. */
typedef struct {
    char file[128];    /* relative to the dataset folder */
    char content[32];
    char style[32];
    int steps;         /* "est. steps": foot swing phases */
    double heading;    /* "heading change", degrees, + = left */
} bandai_row;

/* Splits a markdown table row into trimmed cells (in place); returns the count. */
static int table_cells(char *line, char **cells, int max)
{
    int n = 0;
    char *p = strchr(line, '|');
    while (p && n < max) {
        char *q = strchr(p + 1, '|');
        if (!q) break;
        *q = 0;
        char *a = p + 1, *b = q;
        while (*a == ' ') a++;
        while (b > a && b[-1] == ' ') b--;
        *b = 0;
        cells[n++] = a;
        p = q;
    }
    return n;
}

static int column(char **cells, int n, const char *prefix)
{
    for (int i = 0; i < n; i++)
        if (strncmp(cells[i], prefix, strlen(prefix)) == 0) return i;
    fail_msg("SOURCE.md table has no column '%s'", prefix);
    return -1;
}

/* The per-file table of the Bandai-Namco SOURCE.md, found by its header. */
static bandai_row *bandai_rows(int *count)
{
    const char *path = test_mocap_path("bandai-namco-research-motiondataset/SOURCE.md");
    diag_sink d;
    diag_sink_init(&d);
    char *text;
    size_t len;
    if (file_read_all(path, (size_t)1 << 24, &text, &len, &d)) fail_msg("cannot read %s", path);
    diag_sink_free(&d);
    int cap = 1024, n = 0, c_file = -1, c_content = 0, c_style = 0, c_steps = 0, c_heading = 0;
    bandai_row *rows = calloc((size_t)cap, sizeof *rows);
    for (char *line = strtok(text, "\n"); line; line = strtok(NULL, "\n")) {
        char *cells[16];
        int nc = table_cells(line, cells, 16);
        if (nc > 0 && strcmp(cells[0], "file") == 0) {
            c_file = 0;
            c_content = column(cells, nc, "content");
            c_style = column(cells, nc, "style");
            c_steps = column(cells, nc, "est. steps");
            c_heading = column(cells, nc, "heading change");
            continue;
        }
        if (c_file < 0 || nc <= c_heading || !strstr(cells[0], ".bvh") || n == cap) continue;
        bandai_row *r = &rows[n++];
        snprintf(r->file, sizeof r->file, "%s", cells[0]);
        snprintf(r->content, sizeof r->content, "%s", cells[c_content]);
        snprintf(r->style, sizeof r->style, "%s", cells[c_style]);
        r->steps = atoi(cells[c_steps]);
        r->heading = atof(cells[c_heading]);
    }
    free(text);
    assert_true(n >= 600); /* 683 clips */
    *count = n;
    return rows;
}

typedef struct {
    skeleton skel;
    motion mot;
    seg_body body;
    seg_result res;
} real_clip;

static void real_free(real_clip *c)
{
    seg_result_free(&c->res);
    skel_free(&c->skel);
    motion_free(&c->mot);
}

static void real_segment(real_clip *c, const char *name, int what)
{
    diag_sink d;
    diag_sink_init(&d);
    seg_params p;
    seg_params_default(&p);
    if (seg_body_guess(&c->body, &c->skel, name, &d) || seg_clip(&c->skel, &c->mot, &c->body, &p, what, &c->res, name, &d)) {
        char buf[512];
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    }
    diag_sink_free(&d);
}

/* Reads a BVH below MOCAP_DIR; skip_first drops a leading T-pose frame. */
static void real_bvh(real_clip *c, const char *rel, double unit_cm, int skip_first, int what)
{
    diag_sink d;
    diag_sink_init(&d);
    char buf[512];
    if (bvh_read_file(test_mocap_path(rel), &c->skel, &c->mot, &d)) fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    diag_sink_free(&d);
    c->skel.unit_cm = unit_cm;
    if (skip_first) {
        motion t;
        assert_int_equal(motion_init(&t, c->mot.nframes - 1, c->mot.njoints, c->mot.fps), 0);
        size_t n = (size_t)(c->mot.nframes - 1) * c->mot.njoints;
        memcpy(t.trans, motion_trans(&c->mot, 1), n * sizeof *t.trans);
        memcpy(t.rot, motion_rot(&c->mot, 1), n * sizeof *t.rot);
        motion_free(&c->mot);
        c->mot = t;
    }
    real_segment(c, rel, what);
}

static void real_amc(real_clip *c, const char *asf_rel, const char *amc_rel, double cm_per_unit, int what)
{
    diag_sink d;
    diag_sink_init(&d);
    char buf[512];
    asf_skeleton a;
    if (asf_read_file(test_mocap_path(asf_rel), cm_per_unit, &a, &d) ||
        amc_read_file(test_mocap_path(amc_rel), &a, 120, &c->mot, &d))
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    assert_int_equal(skel_copy(&c->skel, &a.skel), 0);
    asf_free(&a);
    diag_sink_free(&d);
    real_segment(c, amc_rel, what);
}

/* Take number take of an HDM05 motion class (120 fps AMC on its actor's ASF, standard units), segmented into walk
 * steps and reaches; amc receives the AMC's path under the capture root. */
static void real_hdm05_take(real_clip *c, const char *motion_class, const char *actor, int take, char *amc,
                            size_t amclen)
{
    char asf[64];
    snprintf(asf, sizeof asf, "hdm05/asf/HDM_%s.asf", actor);
    snprintf(amc, amclen, "hdm05/%s/HDM_%s_%s_%03d_120.amc", motion_class, actor, motion_class, take);
    real_amc(c, asf, amc, -1, SEG_WALK | SEG_REACHES);
}

static int count_turns(const seg_result *r, double sign)
{
    int n = 0;
    for (int i = 0; i < r->nsegments; i++) {
        const seg_segment *s = &r->segments[i];
        if (s->primitive != SEG_TURN_LEFT_RIGHT_STANCE && s->primitive != SEG_TURN_RIGHT_LEFT_STANCE) continue;
        if (s->heading_change_deg * sign <= 0) fail_msg("turn step of %.0f deg against a turn of sign %+.0f", s->heading_change_deg, sign);
        n++;
    }
    return n;
}

/* Dataset-2 walks in the normal style: swing counts agree with the table
 * within one; complete steps chain into step segments; arm swings are no
 * reaches; straight walks have
 * no turn steps, ~90 degree turn clips one or two of the right sign. */
static void test_bandai_walks(void **state)
{
    (void)state;
    int nrows, clips = 0, turn_clips = 0;
    bandai_row *rows = bandai_rows(&nrows);
    for (int i = 0; i < nrows; i++) {
        const bandai_row *row = &rows[i];
        if (strncmp(row->file, "dataset-2/", 10) || strcmp(row->style, "normal") || strncmp(row->content, "walk", 4))
            continue;
        char rel[256];
        snprintf(rel, sizeof rel, "bandai-namco-research-motiondataset/%s", row->file);
        real_clip c;
        real_bvh(&c, rel, 1, 0, SEG_WALK | SEG_REACHES);
        if (count_primitive(&c.res, SEG_REACH)) fail_msg("%s: an arm swing taken for a reach", row->file);
        if (abs(c.res.nswings - row->steps) > 1)
            fail_msg("%s: %d swings, SOURCE.md says %d", row->file, c.res.nswings, row->steps);
        int steps = 0;
        for (int k = 0; k < c.res.nsegments; k++) steps += seg_primitive_is_walk(c.res.segments[k].primitive);
        if (steps < c.res.nswings - 3) fail_msg("%s: %d step segments for %d swings", row->file, steps, c.res.nswings);
        assert_true(chain_breaks(&c.res) <= 1); /* a step in place may drop out */
        if (strcmp(row->content, "walk") == 0) {
            assert_int_equal(count_turns(&c.res, 1) + count_turns(&c.res, -1), 0);
        } else {
            /* the clip turns the way its name says, by about 90 degrees (a few turn more or back) */
            double sign = strstr(row->content, "left") ? 1 : -1;
            if (fabs(row->heading) >= 60 && fabs(row->heading) <= 120 && row->heading * sign > 0) {
                int turns = count_turns(&c.res, sign);
                if (turns < 1 || turns > 2) fail_msg("%s: %d turn steps", row->file, turns);
                turn_clips++;
            }
        }
        clips++;
        real_free(&c);
    }
    assert_true(clips >= 90 && turn_clips >= 60);
    free(rows);
}

/* Vertical position of a role's joint at a frame, cm above the clip's floor. */
static double role_height(const real_clip *c, int role, int frame)
{
    vec3 g[SKEL_MAX_JOINTS];
    fk_frame(&c->skel, &c->mot, frame, g, NULL);
    return g[c->body.joint[role]].y * c->skel.unit_cm - c->res.floor_cm;
}

static double max_height(const real_clip *c, int role)
{
    double h = -1e9;
    for (int f = 0; f < c->mot.nframes; f++) h = fmax(h, role_height(c, role, f));
    return h;
}

/* A single reach + retrieve pair of the given hand; returns the reach. */
static const seg_segment *single_reach(const real_clip *c, const char *name, seg_hand hand)
{
    const seg_segment *reach = NULL, *ret = NULL;
    for (int i = 0; i < c->res.nsegments; i++) {
        const seg_segment *s = &c->res.segments[i];
        if (s->primitive == SEG_REACH) {
            if (reach) fail_msg("%s: more than one reach", name);
            reach = s;
        } else if (s->primitive == SEG_RETRIEVE) {
            if (ret) fail_msg("%s: more than one retrieve", name);
            ret = s;
        }
    }
    if (!reach || !ret) fail_msg("%s: no reach/retrieve pair", name);
    if (reach->hand != hand || ret->hand != hand)
        fail_msg("%s: %s hand, expected %s", name, seg_hand_name(reach->hand), seg_hand_name(hand));
    assert_int_equal(reach->last, ret->first);
    assert_non_null(find_label(reach, SEG_LABEL_CONTACT));
    return reach;
}

/* Raise-up clips: one reach of the raised hand(s), contact at the top. */
static void test_bandai_raises(void **state)
{
    (void)state;
    int nrows, clips = 0;
    bandai_row *rows = bandai_rows(&nrows);
    for (int i = 0; i < nrows; i++) {
        const bandai_row *row = &rows[i];
        if (strncmp(row->content, "raise-up-", 9) || (i % 3 && strcmp(row->content, "raise-up-both-hands")))
            continue; /* every third one-hand clip, every two-hand clip */
        seg_hand hand = strstr(row->content, "both") ? SEG_HAND_BOTH
                        : strstr(row->content, "left") ? SEG_HAND_LEFT : SEG_HAND_RIGHT;
        char rel[256];
        snprintf(rel, sizeof rel, "bandai-namco-research-motiondataset/%s", row->file);
        real_clip c;
        real_bvh(&c, rel, 1, 0, SEG_WALK | SEG_REACHES);
        const seg_segment *reach = single_reach(&c, row->file, hand);
        int role = hand == SEG_HAND_LEFT ? SEG_ROLE_LEFT_HAND : SEG_ROLE_RIGHT_HAND;
        double top = max_height(&c, role), at_contact = role_height(&c, role, reach->last);
        if (at_contact < top - 5) fail_msg("%s: contact %.0f cm, hand top %.0f cm", row->file, at_contact, top);
        clips++;
        real_free(&c);
    }
    assert_true(clips >= 100);
    free(rows);
}

/* HDM05 grabHighR: one right-hand reach + retrieve, contact near the top (the
 * hand may lift the object a little after grasping it). */
static void test_hdm05_grab_high(void **state)
{
    (void)state;
    static const char *const actors[] = {"bd", "bd", "bd", "bd", "bk", "bk", "bk", "bk", "bk", "bk", "dg", "dg", "dg", "dg", "dg",
                                         "dg", "mm", "mm", "mm", "mm", "mm", "mm", "tr", "tr", "tr", "tr", "tr", "tr", "tr"};
    for (int take = 1; take <= 29; take++) {
        char amc[96];
        real_clip c;
        real_hdm05_take(&c, "grabHighR", actors[take - 1], take, amc, sizeof amc);
        const seg_segment *reach = single_reach(&c, amc, SEG_HAND_RIGHT);
        double top = max_height(&c, SEG_ROLE_RIGHT_HAND), at_contact = role_height(&c, SEG_ROLE_RIGHT_HAND, reach->last);
        if (at_contact < top - 15 || at_contact < 150)
            fail_msg("%s: contact %.0f cm, hand top %.0f cm", amc, at_contact, top);
        real_free(&c);
    }
}

/* HDM05 depositFloorR: a right-hand (or two-hand) reach whose contact is at
 * the floor; the steps around it are cut as walk steps where complete. */
static void test_hdm05_deposit_floor(void **state)
{
    (void)state;
    static const char *const actors[] = {"bd", "bd", "bd", "bd", "bd", "bd", "bk", "bk", "bk", "bk", "bk",
                                         "bk", "dg", "dg", "dg", "dg", "dg", "dg", "mm", "mm", "mm", "mm",
                                         "mm", "mm", "mm", "mm", "tr", "tr", "tr", "tr", "tr", "tr"};
    int walk_segments = 0;
    for (int take = 1; take <= 32; take++) {
        char amc[96];
        real_clip c;
        real_hdm05_take(&c, "depositFloorR", actors[take - 1], take, amc, sizeof amc);
        double best = 1e9;
        for (int i = 0; i < c.res.nsegments; i++) {
            const seg_segment *s = &c.res.segments[i];
            walk_segments += seg_primitive_is_walk(s->primitive);
            if (s->primitive == SEG_REACH && (s->hand == SEG_HAND_RIGHT || s->hand == SEG_HAND_BOTH))
                best = fmin(best, role_height(&c, SEG_ROLE_RIGHT_HAND, s->last));
        }
        if (best > 30) fail_msg("%s: no right-hand reach to the floor (lowest contact %.0f cm)", amc, best);
        real_free(&c);
    }
    assert_true(walk_segments >= 16); /* every clip steps, about half completely */
}

/* CMU subject 69 (1 unit = 5.644 cm, frame 0 a T-pose): side-steps left and
 * right with a turn; walk, pick from low, walk back backwards. */
static void test_cmu_subject69(void **state)
{
    (void)state;
    const struct {
        const char *file;
        seg_primitive side;
    } sidesteps[] = {{"69_56.bvh", SEG_SIDESTEP_RIGHT}, {"69_58.bvh", SEG_SIDESTEP_RIGHT}, {"69_59.bvh", SEG_SIDESTEP_LEFT}};
    for (size_t i = 0; i < sizeof sidesteps / sizeof sidesteps[0]; i++) {
        char rel[64];
        snprintf(rel, sizeof rel, "cmu-subject69/%s", sidesteps[i].file);
        real_clip c;
        real_bvh(&c, rel, 5.644, 1, SEG_WALK);
        seg_primitive other = sidesteps[i].side == SEG_SIDESTEP_LEFT ? SEG_SIDESTEP_RIGHT : SEG_SIDESTEP_LEFT;
        if (count_primitive(&c.res, sidesteps[i].side) < 3 || count_primitive(&c.res, other) != 0)
            fail_msg("%s: %d %s, %d %s", rel, count_primitive(&c.res, sidesteps[i].side),
                     seg_primitive_name(sidesteps[i].side), count_primitive(&c.res, other), seg_primitive_name(other));
        real_free(&c);
    }
    real_clip c;
    real_bvh(&c, "cmu-subject69/69_69.bvh", 5.644, 1, SEG_WALK | SEG_REACHES);
    const seg_segment *reach = single_reach(&c, "69_69", SEG_HAND_RIGHT);
    assert_true(role_height(&c, SEG_ROLE_RIGHT_HAND, reach->last) < 40); /* SOURCE.md: lowest ~30 cm */
    int forward = count_primitive(&c.res, SEG_LEFT_STANCE) + count_primitive(&c.res, SEG_RIGHT_STANCE);
    int back = count_primitive(&c.res, SEG_BACK_LEFT_STANCE) + count_primitive(&c.res, SEG_BACK_RIGHT_STANCE);
    assert_true(forward >= 1 && back >= 2);
    /* forward steps come before the pick, backward ones after */
    for (int i = 0; i < c.res.nsegments; i++) {
        const seg_segment *s = &c.res.segments[i];
        if (s->primitive == SEG_LEFT_STANCE || s->primitive == SEG_RIGHT_STANCE) assert_true(s->last <= reach->last);
        if (s->primitive == SEG_BACK_LEFT_STANCE || s->primitive == SEG_BACK_RIGHT_STANCE) assert_true(s->first >= reach->last);
    }
    real_free(&c);
}

/* HDM05 bk: stand, six steps on a half circle to the right (right foot
 * first, -183 degrees), stand (the closing step runs past the clip's end). */
static void test_hdm05_walk_circle(void **state)
{
    (void)state;
    real_clip c;
    real_amc(&c, "hdm05/bonn-course-walkRightCircle/HDM_bk.asf", "hdm05/bonn-course-walkRightCircle/HDM_bk_walk.amc",
             12.542, SEG_WALK);
    assert_true(c.res.nsegments >= 5);
    assert_int_equal(c.res.segments[0].primitive, SEG_BEGIN_RIGHT_STANCE);
    assert_chained(&c.res);
    double total = 0;
    for (int i = 0; i < c.res.nsegments; i++) total += c.res.segments[i].heading_change_deg;
    assert_true(count_turns(&c.res, -1) >= 1);
    if (fabs(total + 183) > 30) fail_msg("heading change %.0f, SOURCE.md says -183", total);
    real_free(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_straight_walk),
        cmocka_unit_test(test_turns),
        cmocka_unit_test(test_sidestep_and_backward),
        cmocka_unit_test(test_cut_walk),
        cmocka_unit_test(test_reach_right_hand),
        cmocka_unit_test(test_reach_both_hands_no_hold),
        cmocka_unit_test(test_errors_and_roles),
        cmocka_unit_test(test_report),
        cmocka_unit_test(test_bandai_walks),
        cmocka_unit_test(test_bandai_raises),
        cmocka_unit_test(test_hdm05_grab_high),
        cmocka_unit_test(test_hdm05_deposit_floor),
        cmocka_unit_test(test_cmu_subject69),
        cmocka_unit_test(test_hdm05_walk_circle),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
