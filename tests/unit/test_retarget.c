/* Resampling, joint-map parsing and retargeting: synthetic skeletons with
 * known answers, then real HDM05 and CMU clips onto the Bandai-Namco skeleton. */
#include "tests/support/testutil.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/asf.h"
#include "runtime/core/bvh.h"
#include "runtime/core/retarget.h"

static double quat_dist(quat a, quat b) { return quat_angle_between(a, b); }

/* ================================================================ resampling */

#define SINE_AXIS vec3_make(1, 2, 3)

/* Root moves along x by a sine, joint 1 rotates about a fixed axis by a sine. */
static void sine_motion(motion *m, int nframes, double fps)
{
    assert_int_equal(motion_init(m, nframes, 2, fps), 0);
    for (int f = 0; f < nframes; f++) {
        double t = f / fps;
        motion_trans(m, f)[0] = vec3_make(10 * sin(GEOM_PI * t), 90, 0);
        motion_trans(m, f)[1] = vec3_make(0, 10, 0);
        motion_rot(m, f)[0] = quat_from_axis_angle(vec3_make(0, 1, 0), 0.5 * t);
        motion_rot(m, f)[1] = quat_from_axis_angle(SINE_AXIS, sin(2 * GEOM_PI * t));
    }
}

static void assert_frames_identical(const motion *a, int fa, const motion *b, int fb)
{
    assert_int_equal(a->njoints, b->njoints);
    assert_memory_equal(motion_trans(a, fa), motion_trans(b, fb), (size_t)a->njoints * sizeof(vec3));
    assert_memory_equal(motion_rot(a, fa), motion_rot(b, fb), (size_t)a->njoints * sizeof(quat));
}

static void test_resample_up_down(void **state)
{
    (void)state;
    motion m30, m120, back;
    sine_motion(&m30, 61, 30); /* 2 s */
    assert_int_equal(motion_resample(&m30, 120, &m120), 0);
    assert_int_equal(m120.nframes, 241);
    assert_true(m120.fps == 120);
    double worst_angle = 0, worst_x = 0;
    for (int f = 0; f < m120.nframes; f++) {
        double t = f / 120.0;
        if (f % 4 == 0) assert_frames_identical(&m120, f, &m30, f / 4);
        /* slerp about a fixed axis interpolates the angle linearly: within h^2/8 * max|f''| of the sine */
        quat want = quat_from_axis_angle(SINE_AXIS, sin(2 * GEOM_PI * t));
        double e = quat_dist(motion_rot(&m120, f)[1], want);
        if (e > worst_angle) worst_angle = e;
        double ex = fabs(motion_trans(&m120, f)[0].x - 10 * sin(GEOM_PI * t));
        if (ex > worst_x) worst_x = ex;
    }
    double h = 1 / 30.0;
    assert_true(worst_angle > 1e-4); /* the sine really is sampled between frames */
    assert_true(worst_angle <= h * h / 8 * 4 * GEOM_PI * GEOM_PI + 1e-9);
    assert_true(worst_x <= h * h / 8 * 10 * GEOM_PI * GEOM_PI + 1e-9);
    assert_int_equal(motion_resample(&m120, 30, &back), 0);
    assert_int_equal(back.nframes, m30.nframes);
    for (int f = 0; f < back.nframes; f++) assert_frames_identical(&back, f, &m30, f);
    motion_free(&m30);
    motion_free(&m120);
    motion_free(&back);
}

static void test_resample_counts_and_common_times(void **state)
{
    (void)state;
    motion in, out, again;
    sine_motion(&in, 50, 30); /* 49/30 s */
    assert_int_equal(motion_resample(&in, 25, &out), 0);
    assert_int_equal(out.nframes, 41); /* floor(49/30*25)+1 */
    for (int f = 0; f < out.nframes; f += 5) assert_frames_identical(&out, f, &in, f * 6 / 5);
    /* deterministic: the same input gives the same bytes */
    assert_int_equal(motion_resample(&in, 25, &again), 0);
    for (int f = 0; f < out.nframes; f++) assert_frames_identical(&out, f, &again, f);
    motion_free(&out);
    motion_free(&again);
    /* a BVH frame time of 0.0333333 s is 30 fps: resampling to 30 keeps every frame */
    in.fps = 1 / 0.0333333;
    assert_int_equal(motion_resample(&in, 30, &out), 0);
    assert_int_equal(out.nframes, in.nframes);
    for (int f = 0; f < out.nframes; f++) assert_frames_identical(&out, f, &in, f);
    motion_free(&out);
    /* down to 7 fps: floor(49/30*7)+1 = 12 frames, frame i at input position i*30/7 */
    in.fps = 30;
    assert_int_equal(motion_resample(&in, 7, &out), 0);
    assert_int_equal(out.nframes, 12);
    assert_frames_identical(&out, 7, &in, 30);
    double u = 30.0 / 7;
    vec3 want = vec3_lerp(motion_trans(&in, 4)[0], motion_trans(&in, 5)[0], u - 4);
    assert_true(vec3_dist(motion_trans(&out, 1)[0], want) < 1e-12);
    motion_free(&out);
    assert_int_equal(motion_resample(&in, 0, &out), -1);
    assert_int_equal(motion_resample(&in, NAN, &out), -1);
    assert_int_equal(motion_resample(&in, 1e9, &out), -1); /* absurd frame count */
    motion_free(&in);
}

/* q and -q are one rotation: interpolating across a sign flip must not swing round. */
static void test_resample_hemisphere(void **state)
{
    (void)state;
    motion in, out;
    assert_int_equal(motion_init(&in, 2, 1, 10), 0);
    quat a = quat_from_axis_angle(vec3_make(0, 0, 1), 0.2), b = quat_from_axis_angle(vec3_make(0, 0, 1), 0.4);
    motion_rot(&in, 0)[0] = a;
    motion_rot(&in, 1)[0] = quat_neg(b);
    assert_int_equal(motion_resample(&in, 20, &out), 0);
    assert_int_equal(out.nframes, 3);
    assert_true(quat_dist(motion_rot(&out, 1)[0], quat_from_axis_angle(vec3_make(0, 0, 1), 0.3)) < 1e-9);
    motion_free(&in);
    motion_free(&out);
}

/* ================================================================ joint maps */

static void expect_map_error(const char *text, const char *message_after_path)
{
    const char *path = test_tmp_path("bad.map");
    test_write_file(path, text);
    joint_map map;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_read_file(path, &map, &d), -1);
    assert_int_equal(d.errors, 1);
    assert_int_equal(map.count, 0);
    char got[600], want[600];
    diag_first_error(&d, got, sizeof got);
    snprintf(want, sizeof want, "%s:%s", path, message_after_path);
    assert_string_equal(got, want);
    joint_map_free(&map);
    diag_sink_free(&d);
}

static void test_map_parse(void **state)
{
    (void)state;
    joint_map map;
    diag_sink d;
    diag_sink_init(&d);
    const char *text = "# HDM05 to Bandai\r\n\n  root\tHips   # pelvis\r\nlfemur UpperLeg_L\n#\nltibia LowerLeg_L";
    assert_int_equal(joint_map_parse("m.map", text, &map, &d), 0);
    assert_int_equal(d.errors, 0);
    assert_int_equal(map.count, 3);
    assert_string_equal(map.src[0], "root");
    assert_string_equal(map.dst[0], "Hips");
    assert_string_equal(map.src[2], "ltibia");
    assert_string_equal(map.dst[2], "LowerLeg_L");
    assert_int_equal(map.line[0], 3);
    assert_int_equal(map.line[1], 4);
    assert_int_equal(map.line[2], 6);
    assert_string_equal(map.name, "m.map");
    assert_int_equal(map.nhinges, 0);
    joint_map_free(&map);
    /* "hinge:" lines name target joints; "hinge" without the colon is a joint pair */
    assert_int_equal(joint_map_parse("h.map", "root Hips\n  hinge: Leg_L\tLeg_R # knees\nhinge X\nhinge: ForeArm_R\n",
                                     &map, &d), 0);
    assert_int_equal(map.count, 2);
    assert_string_equal(map.src[1], "hinge");
    assert_int_equal(map.nhinges, 3);
    assert_string_equal(map.hinge[0], "Leg_L");
    assert_string_equal(map.hinge[1], "Leg_R");
    assert_string_equal(map.hinge[2], "ForeArm_R");
    assert_int_equal(map.hinge_line[1], 2);
    assert_int_equal(map.hinge_line[2], 4);
    joint_map_free(&map);
    diag_sink_free(&d);
}

static void test_map_errors(void **state)
{
    (void)state;
    expect_map_error("root Hips\nlfemur\n", "2:7: error: expected a target joint name after 'lfemur'");
    expect_map_error("root Hips\n  lfemur UpperLeg_L # ok\nltibia LowerLeg_L Foot_L\n",
                     "3:19: error: unexpected 'Foot_L' after the joint pair (one 'SOURCE TARGET' pair per line)");
    expect_map_error("root Hips\nlfemur UpperLeg_L\nlfemur LowerLeg_L\n",
                     "3:1: error: source joint 'lfemur' is already mapped on line 2");
    expect_map_error("root Hips\nlfemur UpperLeg_L\nltibia  UpperLeg_L\n",
                     "3:9: error: target joint 'UpperLeg_L' is already mapped on line 2");
    expect_map_error("root Hips\nlfe\001mur X\n", "2:4: error: unexpected control character 0x01");
    expect_map_error("# nothing\n\n   \n", " error: no joint pairs (expected lines 'SOURCE_JOINT TARGET_JOINT')");
    expect_map_error("", " error: no joint pairs (expected lines 'SOURCE_JOINT TARGET_JOINT')");
    expect_map_error("root Hips\n hinge:  # none\n", "2:10: error: expected target joint names after 'hinge:'");
    expect_map_error("root Hips\nhinge: Leg_L\nhinge: Leg_R Leg_L\n",
                     "3:14: error: hinge 'Leg_L' is already declared on line 2");
    char longname[200];
    memset(longname, 'a', 64);
    snprintf(longname + 64, sizeof longname - 64, " Hips\n");
    expect_map_error(longname, "1:1: error: joint name longer than 63 characters");
    /* an embedded NUL would silently cut the map short */
    const char *path = test_tmp_path("nul.map");
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    fwrite("root Hips\nab\0c d\n", 1, 17, fp);
    fclose(fp);
    joint_map map;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_read_file(path, &map, &d), -1);
    char got[600], want[600];
    snprintf(want, sizeof want, "%s:2:3: error: unexpected NUL byte", path);
    assert_string_equal(diag_first_error(&d, got, sizeof got), want);
    diag_sink_free(&d);
    joint_map_free(&map);
}

/* ================================================================ synthetic skeletons
 *
 * "tpose" is CMU-like: rest pose = T-pose facing +Z (left at +X), zero-length
 * hip joints between pelvis and thighs.  "maya" is the same body (scaled by
 * MAYA_SCALE) built Maya-style: every bone lies along its joint's local +X
 * (left, centre) or -X (right), with a twist of its own about it, so its rest
 * pose is a meaningless line; an unmapped root above the pelvis and an
 * unmapped jaw below the head.  A "maya" motion is native when
 * G_maya = G_tpose * O_j for the joint-orient rotations O_j. */

typedef struct {
    const char *name;
    int parent;
    vec3 offset;
    vec3 end_site; /* zero: none */
} joint_def;

enum { T_ROOT, T_LHIP, T_LTHIGH, T_LSHIN, T_LFOOT, T_LTOE, T_RHIP, T_RTHIGH, T_RSHIN, T_RFOOT, T_RTOE, T_SPINE,
       T_CHEST, T_NECK, T_HEAD, T_LCLAV, T_LARM, T_LFORE, T_LHAND, T_RCLAV, T_RARM, T_RFORE, T_RHAND, T_COUNT };

static const joint_def tpose_def[T_COUNT] = {
    {"root", -1, {0, 0, 0}, {0, 0, 0}},
    {"lhip", T_ROOT, {0, 0, 0}, {0, 0, 0}},
    {"lthigh", T_LHIP, {9, -5, 1}, {0, 0, 0}},
    {"lshin", T_LTHIGH, {0, -42, 0}, {0, 0, 0}},
    {"lfoot", T_LSHIN, {0, -40, 0}, {0, 0, 0}},
    {"ltoe", T_LFOOT, {0, -6, 12}, {0, 0, 5}},
    {"rhip", T_ROOT, {0, 0, 0}, {0, 0, 0}},
    {"rthigh", T_RHIP, {-9, -5, 1}, {0, 0, 0}},
    {"rshin", T_RTHIGH, {0, -42, 0}, {0, 0, 0}},
    {"rfoot", T_RSHIN, {0, -40, 0}, {0, 0, 0}},
    {"rtoe", T_RFOOT, {0, -6, 12}, {0, 0, 5}},
    {"spine", T_ROOT, {0, 12, -1}, {0, 0, 0}},
    {"chest", T_SPINE, {0, 14, 0}, {0, 0, 0}},
    {"neck", T_CHEST, {0, 20, 0}, {0, 0, 0}},
    {"head", T_NECK, {0, 8, 1}, {0, 15, 0}},
    {"lclav", T_CHEST, {4, 17, 0}, {0, 0, 0}},
    {"larm", T_LCLAV, {15, 0, 0}, {0, 0, 0}},
    {"lfore", T_LARM, {28, 0, 0}, {0, 0, 0}},
    {"lhand", T_LFORE, {25, 0, 0}, {8, 0, 0}},
    {"rclav", T_CHEST, {-4, 17, 0}, {0, 0, 0}},
    {"rarm", T_RCLAV, {-15, 0, 0}, {0, 0, 0}},
    {"rfore", T_RARM, {-28, 0, 0}, {0, 0, 0}},
    {"rhand", T_RFORE, {-25, 0, 0}, {-8, 0, 0}},
};

#define MAYA_SCALE 1.1

enum { M_ROOT, M_HIPS, M_LTHIGH, M_LSHIN, M_LFOOT, M_LTOE, M_RTHIGH, M_RSHIN, M_RFOOT, M_RTOE, M_SPINE, M_CHEST,
       M_NECK, M_HEAD, M_JAW, M_LCLAV, M_LARM, M_LFORE, M_LHAND, M_RCLAV, M_RARM, M_RFORE, M_RHAND, M_COUNT };

/* maya joint -> the tpose joint it is (-1: none), its name and parent */
static const struct {
    const char *name;
    int parent, tpose;
} maya_def[M_COUNT] = {
    {"Root", -1, -1},           {"Hips", M_ROOT, T_ROOT},      {"UpLeg_L", M_HIPS, T_LTHIGH},
    {"Leg_L", M_LTHIGH, T_LSHIN}, {"Foot_L", M_LSHIN, T_LFOOT}, {"Toe_L", M_LFOOT, T_LTOE},
    {"UpLeg_R", M_HIPS, T_RTHIGH}, {"Leg_R", M_RTHIGH, T_RSHIN}, {"Foot_R", M_RSHIN, T_RFOOT},
    {"Toe_R", M_RFOOT, T_RTOE},   {"Spine", M_HIPS, T_SPINE},   {"Chest", M_SPINE, T_CHEST},
    {"Neck", M_CHEST, T_NECK},    {"Head", M_NECK, T_HEAD},     {"Jaw", M_HEAD, -1},
    {"Clav_L", M_CHEST, T_LCLAV}, {"Arm_L", M_LCLAV, T_LARM},   {"ForeArm_L", M_LARM, T_LFORE},
    {"Hand_L", M_LFORE, T_LHAND}, {"Clav_R", M_CHEST, T_RCLAV}, {"Arm_R", M_RCLAV, T_RARM},
    {"ForeArm_R", M_RARM, T_RFORE}, {"Hand_R", M_RFORE, T_RHAND},
};

static const char synthetic_map[] =
    "root Hips\nlthigh UpLeg_L\nlshin Leg_L\nlfoot Foot_L\nltoe Toe_L\n"
    "rthigh UpLeg_R\nrshin Leg_R\nrfoot Foot_R\nrtoe Toe_R\n"
    "spine Spine\nchest Chest\nneck Neck\nhead Head\n"
    "lclav Clav_L\nlarm Arm_L\nlfore ForeArm_L\nlhand Hand_L\n"
    "rclav Clav_R\nrarm Arm_R\nrfore ForeArm_R\nrhand Hand_R\n";

static void build_skeleton(skeleton *s, const joint_def *def, int n)
{
    assert_int_equal(skel_init(s, n), 0);
    for (int j = 0; j < n; j++) {
        skel_joint *jt = &s->joints[j];
        snprintf(jt->name, sizeof jt->name, "%s", def[j].name);
        jt->parent = def[j].parent;
        jt->offset = def[j].offset;
        jt->end_site = def[j].end_site;
        jt->has_end_site = vec3_len(def[j].end_site) > 0;
        const unsigned char six[6] = {CHAN_XPOS, CHAN_YPOS, CHAN_ZPOS, CHAN_ZROT, CHAN_XROT, CHAN_YROT};
        jt->nchannels = j == 0 ? 6 : 3;
        memcpy(jt->channels, j == 0 ? six : six + 3, (size_t)jt->nchannels);
    }
}

/* The tpose joint whose bone a maya joint's main child continues (its own
 * direction), or -1 for joints whose frame is free (root, jaw). */
static int main_child(int tj)
{
    for (int m = 0; m < M_COUNT; m++)
        if (maya_def[m].tpose >= 0 && maya_def[m].parent >= 0 && maya_def[maya_def[m].parent].tpose == tj &&
            m != M_LTHIGH && m != M_RTHIGH && m != M_LCLAV && m != M_RCLAV)
            return maya_def[m].tpose;
    return -1;
}

/* Global joint positions of the tpose skeleton t at rest (its offsets, no rotation). */
static void rest_positions(const skeleton *t, vec3 *pos)
{
    vec3 trans[T_COUNT];
    quat rot[T_COUNT];
    for (int j = 0; j < T_COUNT; j++) {
        trans[j] = t->joints[j].offset;
        rot[j] = quat_identity();
    }
    fk_pose(t, trans, rot, pos, NULL);
}

/* Joint orients: O_j takes +X (left/centre) or -X (right) onto the rest
 * direction of the bone, then twists about it by a joint-specific angle. */
static void maya_orients(const skeleton *t, quat *orient)
{
    vec3 pos[T_COUNT];
    rest_positions(t, pos);
    for (int m = 0; m < M_COUNT; m++) {
        int tj = maya_def[m].tpose;
        orient[m] = quat_identity();
        if (tj < 0) continue;
        int c = main_child(tj);
        vec3 dir = c >= 0 ? vec3_sub(pos[c], pos[tj]) : t->joints[tj].end_site;
        int right = maya_def[m].name[strlen(maya_def[m].name) - 1] == 'R';
        vec3 axis = right ? vec3_make(-1, 0, 0) : vec3_make(1, 0, 0);
        quat twist = quat_from_axis_angle(axis, 0.7 * m + (right ? GEOM_PI : 0));
        orient[m] = quat_mul(quat_between(axis, dir), twist);
    }
}

/* The maya skeleton: offsets of the tpose body (scaled) seen from the rotated joint frames. */
static void build_maya(const skeleton *t, const quat *orient, skeleton *s)
{
    assert_int_equal(skel_init(s, M_COUNT), 0);
    vec3 pos[T_COUNT];
    rest_positions(t, pos);
    for (int m = 0; m < M_COUNT; m++) {
        skel_joint *jt = &s->joints[m];
        snprintf(jt->name, sizeof jt->name, "%s", maya_def[m].name);
        jt->parent = maya_def[m].parent;
        const unsigned char six[6] = {CHAN_XPOS, CHAN_YPOS, CHAN_ZPOS, CHAN_ZROT, CHAN_XROT, CHAN_YROT};
        jt->nchannels = 6;
        memcpy(jt->channels, six, 6);
        int tj = maya_def[m].tpose, pm = jt->parent;
        if (m == M_JAW) {
            jt->offset = vec3_make(3, 0, 0);
            continue;
        }
        if (tj < 0 || pm < 0 || maya_def[pm].tpose < 0) continue; /* Root; Hips at the origin */
        vec3 world = vec3_scale(vec3_sub(pos[tj], pos[maya_def[pm].tpose]), MAYA_SCALE);
        jt->offset = quat_rotate(quat_conj(orient[pm]), world);
        if (t->joints[tj].has_end_site) {
            jt->has_end_site = 1;
            jt->end_site = quat_rotate(quat_conj(orient[m]), vec3_scale(t->joints[tj].end_site, MAYA_SCALE));
        }
    }
}

/* A maya-native encoding of a tpose motion: G_maya = G_tpose * O, positions scaled. */
static void native_maya(const skeleton *t, const motion *tm, const skeleton *ms, const quat *orient, motion *out)
{
    assert_int_equal(motion_init(out, tm->nframes, M_COUNT, tm->fps), 0);
    quat g[T_COUNT], gm[M_COUNT];
    for (int f = 0; f < tm->nframes; f++) {
        fk_frame(t, tm, f, NULL, g);
        for (int m = 0; m < M_COUNT; m++) {
            int tj = maya_def[m].tpose, pm = maya_def[m].parent;
            gm[m] = m == M_JAW ? quat_mul(gm[pm], quat_from_axis_angle(vec3_make(0, 0, 1), 0.3))
                    : tj >= 0  ? quat_mul(g[tj], orient[m])
                               : quat_identity();
            motion_rot(out, f)[m] = pm >= 0 ? quat_mul(quat_conj(gm[pm]), gm[m]) : gm[m];
            motion_trans(out, f)[m] = ms->joints[m].offset;
        }
        motion_trans(out, f)[M_HIPS] = vec3_scale(motion_trans(tm, f)[T_ROOT], MAYA_SCALE);
    }
}

/* A tpose motion: standing (arms lowered by pure swings about the forward
 * axis) at frame 0, then turning, bending the knees, raising the right arm. */
static void tpose_motion(const skeleton *t, motion *m, int nframes)
{
    assert_int_equal(motion_init(m, nframes, T_COUNT, 30), 0);
    double stand_y = 5 + 42 + 40 + 6 + 3; /* toe joints 3 over the floor, legs straight */
    for (int f = 0; f < nframes; f++) {
        double a = nframes > 1 ? (double)f / (nframes - 1) : 0;
        quat *r = motion_rot(m, f);
        vec3 *tr = motion_trans(m, f);
        for (int j = 0; j < T_COUNT; j++) tr[j] = t->joints[j].offset;
        vec3 z = vec3_make(0, 0, 1), x = vec3_make(1, 0, 0);
        r[T_LARM] = quat_from_axis_angle(z, -1.3 + 0.2 * sin(5 * a));
        r[T_RARM] = quat_from_axis_angle(z, 1.3 + 2.5 * a); /* up past the head */
        r[T_RFORE] = quat_from_axis_angle(vec3_make(0, 1, 0), 0.8 * a);
        r[T_ROOT] = quat_mul(quat_from_axis_angle(vec3_make(0, 1, 0), 2.0 * a), quat_from_axis_angle(x, 0.2 * a));
        r[T_SPINE] = quat_from_axis_angle(vec3_make(0.3, 1, 0.2), 0.4 * sin(3 * a));
        r[T_NECK] = quat_from_axis_angle(x, 0.3 * a);
        r[T_LTHIGH] = quat_from_axis_angle(x, -0.6 * a);
        r[T_LSHIN] = quat_from_axis_angle(x, 1.0 * a);
        r[T_RTHIGH] = quat_from_axis_angle(vec3_make(1, 0.2, 0.1), -0.3 * a);
        r[T_RSHIN] = quat_from_axis_angle(x, 0.5 * a);
        r[T_LFOOT] = quat_from_axis_angle(x, 0.2 * a);
        tr[T_ROOT] = vec3_make(40 * a, stand_y - 10 * a, -20 * a);
    }
}

typedef struct {
    skeleton tpose, maya;
    quat orient[M_COUNT];
    motion src, native;
    joint_map map;
} synthetic;

static void synthetic_init(synthetic *s, int nframes)
{
    build_skeleton(&s->tpose, tpose_def, T_COUNT);
    maya_orients(&s->tpose, s->orient);
    build_maya(&s->tpose, s->orient, &s->maya);
    tpose_motion(&s->tpose, &s->src, nframes);
    native_maya(&s->tpose, &s->src, &s->maya, s->orient, &s->native);
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_parse("synthetic.map", synthetic_map, &s->map, &d), 0);
    diag_sink_free(&d);
}

static void synthetic_free(synthetic *s)
{
    skel_free(&s->tpose);
    skel_free(&s->maya);
    motion_free(&s->src);
    motion_free(&s->native);
    joint_map_free(&s->map);
}

/* Lowest foot-joint height of the tpose motion (the retargeter's floor). */
static double tpose_floor(const synthetic *s)
{
    double low = INFINITY;
    vec3 pos[T_COUNT];
    const int feet[] = {T_LFOOT, T_LTOE, T_RFOOT, T_RTOE};
    for (int f = 0; f < s->src.nframes; f++) {
        fk_frame(&s->tpose, &s->src, f, pos, NULL);
        for (int k = 0; k < 4; k++) low = fmin(low, pos[feet[k]].y);
    }
    return low;
}

/* Every mapped joint lands where the scaled source puts it. */
static void assert_positions_follow(const synthetic *s, const motion *out, double lift)
{
    vec3 sp[T_COUNT], mp[M_COUNT];
    double floor_y = tpose_floor(s), worst = 0;
    for (int f = 0; f < out->nframes; f++) {
        fk_frame(&s->tpose, &s->src, f, sp, NULL);
        fk_frame(&s->maya, out, f, mp, NULL);
        for (int m = 0; m < M_COUNT; m++) {
            int tj = maya_def[m].tpose;
            if (tj < 0) continue;
            vec3 want = vec3_scale(vec3_sub(sp[tj], vec3_make(0, floor_y, 0)), MAYA_SCALE);
            want.y += lift;
            worst = fmax(worst, vec3_dist(mp[m], want));
        }
    }
    if (worst > 1e-6) fail_msg("mapped joints off by %g", worst);
}

/* With a native reference frame the output IS the native encoding: same
 * local rotations (twist conventions included), positions scaled. */
static void test_retarget_synthetic_native(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 40);
    motion out;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(retarget_motion_ref(&s.tpose, &s.src, &s.maya, &s.native, &s.map, &out, &d), 0);
    assert_int_equal(out.nframes, s.src.nframes);
    assert_int_equal(out.njoints, M_COUNT);
    double worst = 0;
    for (int f = 0; f < out.nframes; f++)
        for (int m = 0; m < M_COUNT; m++)
            worst = fmax(worst, quat_dist(motion_rot(&out, f)[m], motion_rot(&s.native, f)[m]));
    if (worst > 1e-6) fail_msg("local rotations differ from the native encoding by %g rad", worst);
    for (int f = 1; f < out.nframes; f++) /* quaternion curves stay on one hemisphere */
        for (int m = 0; m < M_COUNT; m++) assert_true(quat_dot(motion_rot(&out, f)[m], motion_rot(&out, f - 1)[m]) >= 0);
    /* floor: the lowest foot point of the clip sits as high as the reference
     * frame's feet, MAYA_SCALE * the source's toes in frame 0 */
    vec3 sp[T_COUNT];
    fk_frame(&s.tpose, &s.src, 0, sp, NULL);
    double ref_clearance = MAYA_SCALE * fmin(sp[T_LTOE].y, sp[T_RTOE].y);
    assert_positions_follow(&s, &out, ref_clearance);
    motion_free(&out);
    diag_sink_free(&d);
    synthetic_free(&s);
}

/* A declared hinge bends about the target's own hinge axis (the bend of its
 * reference frame), whichever roll the source's rest pose gave the limb, and
 * the hand's roll about the forearm moves into the forearm: the reference
 * frame here bends the right elbow about an axis of its own choosing, the
 * source bends it about another and rolls the hand. */
static void test_retarget_hinge_roll(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 40);
    for (int f = 0; f < s.src.nframes; f++) { /* the hand rolls 0.9 rad about its bone */
        double a = (double)f / (s.src.nframes - 1);
        motion_rot(&s.src, f)[T_RHAND] = quat_from_axis_angle(vec3_make(1, 0, 0), 0.9 * a);
    }
    motion_free(&s.native);
    native_maya(&s.tpose, &s.src, &s.maya, s.orient, &s.native);
    vec3 up = vec3_norm(s.maya.joints[M_RFORE].offset), fore = vec3_norm(s.maya.joints[M_RHAND].offset);
    vec3 hinge = vec3_norm(vec3_cross(up, vec3_make(0.3, 0.8, 0.5)));
    motion ref;
    assert_int_equal(motion_init(&ref, 1, M_COUNT, 30), 0);
    memcpy(motion_trans(&ref, 0), motion_trans(&s.native, 0), M_COUNT * sizeof(vec3));
    memcpy(motion_rot(&ref, 0), motion_rot(&s.native, 0), M_COUNT * sizeof(quat));
    quat *rf = &motion_rot(&ref, 0)[M_RFORE];
    *rf = quat_mul(quat_from_axis_angle(hinge, 35 * GEOM_DEG), *rf);
    char text[sizeof synthetic_map + 64];
    snprintf(text, sizeof text, "%shinge: ForeArm_R\n", synthetic_map);
    joint_map map;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_parse("hinge.map", text, &map, &d), 0);
    motion out, plain;
    assert_int_equal(retarget_motion_ref(&s.tpose, &s.src, &s.maya, &ref, &map, &out, &d), 0);
    assert_int_equal(retarget_motion_ref(&s.tpose, &s.src, &s.maya, &ref, &s.map, &plain, &d), 0);
    /* the rolls move no joint */
    vec3 p_out[M_COUNT], p_plain[M_COUNT];
    double moved = 0, worst_plane = 0, plain_plane = 0, worst_roll = 0, plain_roll = 0;
    quat roll0 = motion_rot(&out, 0)[M_RHAND], plain0 = motion_rot(&plain, 0)[M_RHAND];
    for (int f = 0; f < out.nframes; f++) {
        fk_frame(&s.maya, &out, f, p_out, NULL);
        fk_frame(&s.maya, &plain, f, p_plain, NULL);
        for (int m = 0; m < M_COUNT; m++) moved = fmax(moved, vec3_dist(p_out[m], p_plain[m]));
        /* the forearm swings in the plane across the reference's hinge */
        for (int k = 0; k < 2; k++) {
            vec3 dir = quat_rotate(motion_rot(k ? &plain : &out, f)[M_RFORE], fore);
            vec3 bend = vec3_cross(up, dir);
            if (vec3_len(bend) < sin(10 * GEOM_DEG)) continue;
            double off = acos(fmin(1, fabs(vec3_dot(vec3_norm(bend), hinge)))) / GEOM_DEG;
            if (k) plain_plane = fmax(plain_plane, off);
            else worst_plane = fmax(worst_plane, off);
        }
        /* the hand keeps its roll about the forearm; the forearm turns instead */
        for (int k = 0; k < 2; k++) {
            quat q = quat_mul(motion_rot(k ? &plain : &out, f)[M_RHAND], quat_conj(k ? plain0 : roll0));
            quat t = quat_twist(q, fore);
            double roll = 2 * atan2(sqrt(t.x * t.x + t.y * t.y + t.z * t.z), fabs(t.w));
            if (k) plain_roll = fmax(plain_roll, roll);
            else worst_roll = fmax(worst_roll, roll);
        }
    }
    if (moved > 1e-6) fail_msg("rolling the limb moved a joint by %g", moved);
    if (!(plain_plane > 20)) fail_msg("the test's hinges agree already (%.1f deg apart)", plain_plane);
    if (worst_plane > 0.5) fail_msg("the elbow bends %.2f deg out of the reference's hinge plane", worst_plane);
    if (!(plain_roll > 0.8)) fail_msg("the hand does not roll without the hinge (%.2f rad)", plain_roll);
    if (worst_roll > 1e-3) fail_msg("the hand still rolls %.4f rad about the forearm", worst_roll);
    motion_free(&out);
    motion_free(&plain);
    motion_free(&ref);
    joint_map_free(&map);
    diag_sink_free(&d);
    synthetic_free(&s);
}

/* From the meaningless rest pose: bone directions (so positions) still
 * follow exactly, but chain joints cannot know the target's twist. */
static void test_retarget_synthetic_rest(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 40);
    motion out;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(retarget_motion(&s.tpose, &s.src, &s.maya, &s.map, &out, &d), 0);
    assert_positions_follow(&s, &out, 0);
    /* global bone directions match the source's */
    quat gs[T_COUNT], gm[M_COUNT];
    vec3 sp[T_COUNT], mp[M_COUNT];
    fk_frame(&s.tpose, &s.src, 25, sp, gs);
    fk_frame(&s.maya, &out, 25, mp, gm);
    vec3 src_arm = vec3_norm(vec3_sub(sp[T_RFORE], sp[T_RARM])), dst_arm = vec3_norm(vec3_sub(mp[M_RFORE], mp[M_RARM]));
    assert_true(vec3_dist(src_arm, dst_arm) < 1e-9);
    /* the pelvis is fixed by three directions: its whole frame is native;
     * the right thigh's twist is not (the orient twisted it by pi + 0.7*6) */
    assert_true(quat_dist(gm[M_HIPS], quat_mul(gs[T_ROOT], s.orient[M_HIPS])) < 1e-9);
    assert_true(quat_dist(gm[M_RTHIGH], quat_mul(gs[T_RTHIGH], s.orient[M_RTHIGH])) > 0.5);
    /* the unmapped jaw keeps its rest local rotation: it follows the head */
    assert_true(quat_dist(motion_rot(&out, 25)[M_JAW], quat_identity()) < 1e-12);
    motion_free(&out);
    diag_sink_free(&d);
    synthetic_free(&s);
}

/* Longer target legs: the root path scales by the leg ratio and feet on
 * straight legs stay exactly on the floor. */
static void test_retarget_leg_scaling(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 30);
    const int legs[] = {T_LTHIGH, T_LSHIN, T_LFOOT, T_RTHIGH, T_RSHIN, T_RFOOT};
    for (int f = 0; f < s.src.nframes; f++) { /* walk upright on straight legs, turning */
        quat *r = motion_rot(&s.src, f);
        for (int i = 0; i < 6; i++) r[legs[i]] = quat_identity();
        r[T_ROOT] = quat_from_axis_angle(vec3_make(0, 1, 0), 0.1 * f);
        motion_trans(&s.src, f)[T_ROOT].y = 5 + 42 + 40 + 6 + 3;
    }
    skeleton tall;
    assert_int_equal(skel_copy(&tall, &s.maya), 0);
    double k = 1.3; /* shins (knee to ankle: the foot joints' offsets) 30 % longer */
    tall.joints[M_LFOOT].offset = vec3_scale(tall.joints[M_LFOOT].offset, k);
    tall.joints[M_RFOOT].offset = vec3_scale(tall.joints[M_RFOOT].offset, k);
    motion out;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(retarget_motion(&s.tpose, &s.src, &tall, &s.map, &out, &d), 0);
    double src_leg = 5 + 42 + 40 + 6, dst_leg = MAYA_SCALE * (5 + 42 + 40 * k + 6);
    double worst_root = 0, worst_toe = 0;
    vec3 mp[M_COUNT];
    for (int f = 0; f < out.nframes; f++) {
        vec3 root = motion_trans(&s.src, f)[T_ROOT];
        vec3 hips = motion_trans(&out, f)[M_HIPS]; /* Root is the identity at the origin */
        vec3 want = vec3_scale(vec3_make(root.x, root.y - 3, root.z), dst_leg / src_leg);
        worst_root = fmax(worst_root, vec3_dist(hips, want));
        fk_frame(&tall, &out, f, mp, NULL);
        worst_toe = fmax(worst_toe, fmax(fabs(mp[M_LTOE].y), fabs(mp[M_RTOE].y)));
    }
    if (worst_root > 1e-9 || worst_toe > 1e-9) fail_msg("root off by %g, toes off the floor by %g", worst_root, worst_toe);
    motion_free(&out);
    skel_free(&tall);
    diag_sink_free(&d);
    synthetic_free(&s);
}

/* CMU-style zero-length links: the source's neck and clavicle joints sit on
 * the chest (their bones start there), so the chest's own directions are all
 * zero; they are looked through to the head and the arms.  The reference
 * frame twists the target's chest 30 degrees about its bone: the alignment
 * must undo it, so the chest frame comes out native in every frame. */
static void test_retarget_zero_length_links(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 20);
    skeleton zero;
    assert_int_equal(skel_copy(&zero, &s.tpose), 0);
    zero.joints[T_NECK].offset = vec3_zero();
    zero.joints[T_HEAD].offset = vec3_make(0, 28, 1);
    zero.joints[T_LCLAV].offset = zero.joints[T_RCLAV].offset = vec3_zero();
    zero.joints[T_LARM].offset = vec3_make(19, 17, 0);
    zero.joints[T_RARM].offset = vec3_make(-19, 17, 0);
    motion ref;
    assert_int_equal(motion_copy(&ref, &s.native), 0);
    quat *chest = &motion_rot(&ref, 0)[M_CHEST];
    *chest = quat_mul(*chest, quat_from_axis_angle(vec3_make(1, 0, 0), 30 * GEOM_DEG));
    motion out;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(retarget_motion_ref(&zero, &s.src, &s.maya, &ref, &s.map, &out, &d), 0);
    quat gs[T_COUNT], gm[M_COUNT];
    double worst = 0;
    for (int f = 0; f < out.nframes; f++) {
        fk_frame(&zero, &s.src, f, NULL, gs);
        fk_frame(&s.maya, &out, f, NULL, gm);
        worst = fmax(worst, quat_dist(gm[M_CHEST], quat_mul(gs[T_CHEST], s.orient[M_CHEST])));
    }
    if (worst > 1e-9) fail_msg("chest frame off by %g rad", worst);
    motion_free(&out);
    motion_free(&ref);
    skel_free(&zero);
    diag_sink_free(&d);
    synthetic_free(&s);
}

static void expect_retarget_error(const skeleton *src, const motion *sm, const skeleton *dst, const char *map_text,
                                  const char *want)
{
    joint_map map;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_parse("t.map", map_text, &map, &d), 0);
    motion out;
    assert_int_equal(retarget_motion(src, sm, dst, &map, &out, &d), -1);
    assert_int_equal(out.nframes, 0);
    char got[600];
    assert_string_equal(diag_first_error(&d, got, sizeof got), want);
    joint_map_free(&map);
    diag_sink_free(&d);
}

static void test_retarget_errors(void **state)
{
    (void)state;
    synthetic s;
    synthetic_init(&s, 3);
    static const char *const cases[][2] = {
        {"root Hips\nlthigh UpLeg_X\n", "t.map:2: error: 'UpLeg_X' is not a joint of the target skeleton"},
        {"root Hips\nlthig UpLeg_L\n", "t.map:2: error: 'lthig' is not a joint of the source skeleton"},
        {"lthigh UpLeg_L\n", "t.map: error: the source root 'root' is not mapped (it carries the translation)"},
        {"root Hips\nlshin UpLeg_L\nlthigh Leg_L\n",
         "t.map:2: error: 'lshin UpLeg_L' does not follow the hierarchies: the nearest mapped joint above 'lshin' is "
         "'lthigh', above 'UpLeg_L' it is 'Hips'"},
        {"root Hips\nlshin Root\n",
         "t.map:2: error: 'lshin Root' does not follow the hierarchies: the nearest mapped joint above 'lshin' is "
         "'root', above 'Root' it is '(none)'"},
        {"root Hips\nhinge: Elbow\n", "t.map:2: error: hinge 'Elbow' is not a joint of the target skeleton"},
        {"root Hips\nrarm Arm_R\nhinge: ForeArm_R\n",
         "t.map:3: error: hinge 'ForeArm_R' needs to be mapped, below a mapped joint whose bone ends at it alone"},
        {"root Hips\nspine Spine\nhinge: Spine\n",
         "t.map:3: error: hinge 'Spine' needs to be mapped, below a mapped joint whose bone ends at it alone"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        expect_retarget_error(&s.tpose, &s.src, &s.maya, cases[i][0], cases[i][1]);
    motion short_ref;
    assert_int_equal(motion_init(&short_ref, 1, M_COUNT - 1, 30), 0);
    diag_sink d0;
    diag_sink_init(&d0);
    motion out0;
    assert_int_equal(retarget_motion_ref(&s.tpose, &s.src, &s.maya, &short_ref, &s.map, &out0, &d0), -1);
    char got0[600];
    assert_string_equal(diag_first_error(&d0, got0, sizeof got0),
                        "synthetic.map: error: the target reference motion needs 23 joints and a frame, it has 22 "
                        "joints and 1 frames");
    motion_free(&short_ref);
    diag_sink_free(&d0);
    /* the Maya-style rest pose cannot be the source's reference */
    motion rest;
    assert_int_equal(motion_init(&rest, 2, M_COUNT, 30), 0);
    motion_apply_rest_offsets(&rest, &s.maya);
    char want[400];
    joint_map back;
    diag_sink d;
    diag_sink_init(&d);
    assert_int_equal(joint_map_parse("b.map", "Root root\nUpLeg_L lthigh\nLeg_L lshin\nFoot_L lfoot\n", &back, &d), 0);
    motion out;
    assert_int_equal(retarget_motion(&s.maya, &rest, &s.tpose, &back, &out, &d), -1);
    char got[600];
    diag_first_error(&d, got, sizeof got);
    snprintf(want, sizeof want, "b.map: error: the source rest pose is not a standing pose");
    assert_memory_equal(got, want, strlen(want));
    joint_map_free(&back);
    diag_sink_free(&d);
    motion_free(&rest);
    synthetic_free(&s);
}

/* ================================================================ real data */

#define BANDAI_BVH "bandai-namco-research-motiondataset/dataset-2/dataset-2_raise-up-right-hand_normal_001.bvh"

typedef struct {
    const char *head, *hips, *hand, *feet[4];
    const char *limbs[4][2]; /* bones whose direction must carry over: joint, next joint */
    const char *hip_l, *hip_r;
} body_names;

static const body_names bandai_body = {"Head", "Hips", "Hand_R", {"Foot_L", "Toes_L", "Foot_R", "Toes_R"},
                                       {{"UpperArm_R", "LowerArm_R"}, {"LowerArm_R", "Hand_R"},
                                        {"UpperLeg_L", "LowerLeg_L"}, {"LowerLeg_R", "Foot_R"}},
                                       "UpperLeg_L", "UpperLeg_R"};
static const body_names hdm05_body = {"head", "root", "rwrist", {"lfoot", "ltoes", "rfoot", "rtoes"},
                                      {{"rhumerus", "rradius"}, {"rradius", "rwrist"}, {"lfemur", "ltibia"},
                                       {"rtibia", "rfoot"}},
                                      "lfemur", "rfemur"};
static const body_names cmu_body = {"Head", "Hips", "RightHand", {"LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"},
                                    {{"RightArm", "RightForeArm"}, {"RightForeArm", "RightHand"},
                                     {"LeftUpLeg", "LeftLeg"}, {"RightLeg", "RightFoot"}},
                                    "LeftUpLeg", "RightUpLeg"};

static int joint(const skeleton *s, const char *name)
{
    int j = skel_find(s, name);
    if (j < 0) fail_msg("no joint '%s'", name);
    return j;
}

/* Heights over the clip's lowest foot point: the head joint averaged over the
 * standing frames (first and last 0.25 s) is the actor height (neither
 * Bandai skeleton has a head-top length, so both use the head joint). */
typedef struct {
    double floor_y, height, hand_peak, standing_feet, head_over_hips;
} body_stats;

static body_stats measure_body(const skeleton *s, const motion *m, const body_names *n)
{
    int head = joint(s, n->head), hips = joint(s, n->hips), hand = joint(s, n->hand), feet[4];
    for (int i = 0; i < 4; i++) feet[i] = joint(s, n->feet[i]);
    int nstand = (int)(0.25 * m->fps);
    vec3 pos[SKEL_MAX_JOINTS];
    body_stats st = {INFINITY, 0, -INFINITY, -INFINITY, INFINITY};
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(s, m, f, pos, NULL);
        for (int i = 0; i < 4; i++) st.floor_y = fmin(st.floor_y, pos[feet[i]].y);
    }
    int counted = 0;
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(s, m, f, pos, NULL);
        if (f < nstand || f >= m->nframes - nstand) {
            st.height += pos[head].y - st.floor_y;
            counted++;
            double lowest = INFINITY;
            for (int i = 0; i < 4; i++) lowest = fmin(lowest, pos[feet[i]].y);
            st.standing_feet = fmax(st.standing_feet, lowest - st.floor_y);
        }
        st.hand_peak = fmax(st.hand_peak, pos[hand].y - st.floor_y);
        st.head_over_hips = fmin(st.head_over_hips, pos[head].y - pos[hips].y);
    }
    st.height /= counted;
    return st;
}

/* Largest angle (rad) between corresponding limb directions, and between the
 * horizontal hip axes (world facing), over all frames. */
static void compare_directions(const skeleton *ss, const motion *sm, const body_names *sn, const skeleton *ds,
                               const motion *dm, double *limb, double *facing)
{
    vec3 sp[SKEL_MAX_JOINTS], dp[SKEL_MAX_JOINTS];
    *limb = *facing = 0;
    for (int f = 0; f < sm->nframes; f++) {
        fk_frame(ss, sm, f, sp, NULL);
        fk_frame(ds, dm, f, dp, NULL);
        for (int i = 0; i < 4; i++) {
            vec3 a = vec3_sub(sp[joint(ss, sn->limbs[i][1])], sp[joint(ss, sn->limbs[i][0])]);
            vec3 b = vec3_sub(dp[joint(ds, bandai_body.limbs[i][1])], dp[joint(ds, bandai_body.limbs[i][0])]);
            *limb = fmax(*limb, quat_angle_between(quat_identity(), quat_between(a, b)));
        }
        vec3 a = vec3_sub(sp[joint(ss, sn->hip_l)], sp[joint(ss, sn->hip_r)]);
        vec3 b = vec3_sub(dp[joint(ds, bandai_body.hip_l)], dp[joint(ds, bandai_body.hip_r)]);
        a.y = b.y = 0;
        *facing = fmax(*facing, quat_angle_between(quat_identity(), quat_between(a, b)));
    }
}

typedef struct {
    skeleton skel;
    motion ref;
} bandai_target;

static void load_bandai(bandai_target *b)
{
    diag_sink d;
    diag_sink_init(&d);
    if (bvh_read_file(test_mocap_path(BANDAI_BVH), &b->skel, &b->ref, &d)) {
        char buf[600];
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    }
    diag_sink_free(&d);
}

/* Retargets onto Bandai with its standing frame as reference and checks the
 * figure: hand-height ratio, feet on the floor, upright, limb directions and
 * facing carried over, local rotations in Bandai's own conventions. */
static void check_onto_bandai(const char *tag, const skeleton *ss, const motion *sm, const body_names *sn,
                              const char *map_path, double ratio_tolerance)
{
    bandai_target b;
    load_bandai(&b);
    joint_map map;
    motion out;
    diag_sink d;
    diag_sink_init(&d);
    char buf[600];
    if (joint_map_read_file(map_path, &map, &d) || retarget_motion_ref(ss, sm, &b.skel, &b.ref, &map, &out, &d))
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    assert_int_equal(out.nframes, sm->nframes);

    body_stats src = measure_body(ss, sm, sn), dst = measure_body(&b.skel, &out, &bandai_body);
    double src_ratio = src.hand_peak / src.height, dst_ratio = dst.hand_peak / dst.height;
    double limb, facing;
    compare_directions(ss, sm, sn, &b.skel, &out, &limb, &facing);
    /* conventions: a standing frame's local rotations (below the pelvis, whose
     * local rotation holds the world heading) near the native standing frame */
    double worst_local = 0;
    const char *worst_joint = "";
    for (int j = joint(&b.skel, "Hips") + 1; j < b.skel.njoints; j++) {
        double e = quat_angle_between(motion_rot(&out, 0)[j], motion_rot(&b.ref, 0)[j]);
        if (e > worst_local) {
            worst_local = e;
            worst_joint = b.skel.joints[j].name;
        }
    }
    /* without the reference frame (the CLI's path) the conventions differ but
     * the figure does not: same body relative to the pelvis, same pelvis path
     * but for the reference frame's foot clearance */
    motion rest_out;
    if (retarget_motion(ss, sm, &b.skel, &map, &rest_out, &d)) fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    int hips = joint(&b.skel, "Hips");
    double body_gap = 0, path_gap = 0;
    vec3 pr[SKEL_MAX_JOINTS], po[SKEL_MAX_JOINTS], lift0 = vec3_zero();
    for (int f = 0; f < out.nframes; f++) {
        fk_frame(&b.skel, &rest_out, f, pr, NULL);
        fk_frame(&b.skel, &out, f, po, NULL);
        vec3 lift = vec3_sub(po[hips], pr[hips]);
        if (f == 0) lift0 = lift;
        path_gap = fmax(path_gap, vec3_dist(lift, lift0));
        for (int j = hips + 1; j < b.skel.njoints; j++)
            body_gap = fmax(body_gap, vec3_dist(vec3_sub(pr[j], pr[hips]), vec3_sub(po[j], po[hips])));
    }
    print_message("%s: hand peak / height %.4f -> %.4f (x%.4f); target lowest foot %.2f cm, standing feet <= %.2f cm "
                  "over it; head over hips >= %.1f cm; limb directions within %.2g rad, facing within %.2f deg; "
                  "standing locals within %.1f deg of native Bandai (worst %s); rest-pose reference: body within "
                  "%.2f cm, pelvis %.2f cm lower\n",
                  tag, src_ratio, dst_ratio, dst_ratio / src_ratio, dst.floor_y, dst.standing_feet,
                  dst.head_over_hips, limb, facing / GEOM_DEG, worst_local / GEOM_DEG, worst_joint, body_gap,
                  lift0.y);
    assert_true(body_gap < 2);
    assert_true(path_gap < 1e-9 && fabs(lift0.x) < 1e-9 && fabs(lift0.z) < 1e-9);
    motion_free(&rest_out);
    assert_true(fabs(dst_ratio / src_ratio - 1) < ratio_tolerance);
    /* the lowest foot point is on the floor, as high as Bandai's own standing feet */
    vec3 native[SKEL_MAX_JOINTS];
    fk_frame(&b.skel, &b.ref, 0, native, NULL);
    double native_low = INFINITY;
    for (int i = 0; i < 4; i++) native_low = fmin(native_low, native[joint(&b.skel, bandai_body.feet[i])].y);
    assert_true(fabs(dst.floor_y - native_low) < 1e-9 && fabs(dst.floor_y) < 5);
    assert_true(dst.standing_feet < 3);      /* standing, the feet stay down */
    assert_true(dst.head_over_hips > 30);    /* upright in every frame */
    assert_true(limb < 1e-6);                /* arms and legs point where the source's do */
    assert_true(facing < 3 * GEOM_DEG);      /* the world facing carries over */
    assert_true(worst_local < 90 * GEOM_DEG); /* no flipped joint frames (160-180 deg off without a reference) */
    motion_free(&out);
    joint_map_free(&map);
    diag_sink_free(&d);
    skel_free(&b.skel);
    motion_free(&b.ref);
}

static void test_retarget_hdm05_grab_high(void **state)
{
    (void)state;
    asf_skeleton a;
    motion m;
    diag_sink d;
    diag_sink_init(&d);
    char buf[600];
    if (asf_read_file(test_mocap_path("hdm05/asf/HDM_bd.asf"), 0, &a, &d) ||
        amc_read_file(test_mocap_path("hdm05/grabHighR/HDM_bd_grabHighR_001_120.amc"), &a, 120, &m, &d))
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    check_onto_bandai("HDM05 bd grabHighR 001", &a.skel, &m, &hdm05_body, "examples/models/hdm05_to_bandai.map", 0.05);
    motion_free(&m);
    asf_free(&a);
    diag_sink_free(&d);
}

/* CMU 69_56 (side-steps and a turn), frame 0 (the T-pose) dropped.  Its
 * proportions differ from Bandai's more than HDM05's: a hanging hand sits at
 * 0.573 of the head-joint height in the CMU skeleton and at 0.613 in Bandai's
 * own standing frame, so even a perfect transfer of this clip, whose hands
 * hang, moves the ratio by up to 7 %. */
static void test_retarget_cmu_side_steps(void **state)
{
    (void)state;
    skeleton s;
    motion all, m;
    diag_sink d;
    diag_sink_init(&d);
    char buf[600];
    if (bvh_read_file(test_mocap_path("cmu-subject69/69_56.bvh"), &s, &all, &d))
        fail_msg("%s", diag_first_error(&d, buf, sizeof buf));
    assert_int_equal(motion_init(&m, all.nframes - 1, all.njoints, all.fps), 0);
    size_t per_frame = (size_t)all.njoints;
    memcpy(m.trans, all.trans + per_frame, (size_t)m.nframes * per_frame * sizeof *m.trans);
    memcpy(m.rot, all.rot + per_frame, (size_t)m.nframes * per_frame * sizeof *m.rot);
    check_onto_bandai("CMU 69_56", &s, &m, &cmu_body, "examples/models/cmu_to_bandai.map", 0.07);
    motion_free(&all);
    motion_free(&m);
    skel_free(&s);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resample_up_down),
        cmocka_unit_test(test_resample_counts_and_common_times),
        cmocka_unit_test(test_resample_hemisphere),
        cmocka_unit_test(test_map_parse),
        cmocka_unit_test(test_map_errors),
        cmocka_unit_test(test_retarget_synthetic_native),
        cmocka_unit_test(test_retarget_synthetic_rest),
        cmocka_unit_test(test_retarget_hinge_roll),
        cmocka_unit_test(test_retarget_leg_scaling),
        cmocka_unit_test(test_retarget_zero_length_links),
        cmocka_unit_test(test_retarget_errors),
        cmocka_unit_test(test_retarget_hdm05_grab_high),
        cmocka_unit_test(test_retarget_cmu_side_steps),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
