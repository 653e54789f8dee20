/* segment.h — rule-based keyframe segmentation of capture into motion primitives
 * (D2.2.3 sections 2.1.1.1 and 2.1.1.2), fully automatic.
 *
 * A clip (skeleton + motion) is cut at key frames found by rules on the
 * positions of a few body joints, named by a role table so any skeleton works:
 *
 * Foot contacts.  A contact joint (ankle or ball of the foot) is planted when
 * its height above that joint's floor level and its horizontal speed are both
 * low, with hysteresis (enter below the "on" thresholds, leave above the "off"
 * ones).  A joint's floor level is a low percentile of its height over the clip
 * and both feet: the ankle sits ~8 cm above the ground when the heel is down,
 * the ball a few cm, so each needs its own.  A foot is in contact when either
 * joint is; interior gaps shorter than swing_min_s are closed and contacts
 * shorter than contact_min_s dropped.  Speeds are central differences over
 * ±velocity_window_s, so thresholds (cm, cm/s, s) do not depend on the frame
 * rate; skeleton.unit_cm converts the skeleton's units to cm.
 *
 * Walk steps.  A swing is a gap between two contacts of one foot: liftoff =
 * first frame off the ground, touchdown = first frame back on it.  The
 * primitives follow INTERACT's naming, where the name says the SWING foot (the
 * foot that steps and becomes the stance foot at touchdown; D2.2.3 2.1.1.2:
 * "walk_leftStance ... one step walking with left leg moving"):
 *   leftStance   [touchdown of the right foot, touchdown of the left foot]: the
 *                right foot is planted, the left swings; rightStance mirrored.
 *   beginLeftStance  [last standing frame before the left foot lifts off,
 *                touchdown of the left foot] — the first step out of standing.
 *   endLeftStance    [touchdown of the right foot, first standing frame after
 *                the left foot's touchdown] — the last step into standing.
 *   turnLeftRightStance  a rightStance-shaped step (left planted → right
 *                planted) that turns; turnRightLeftStance the leftStance-shaped
 *                one.  In each run of consecutive forward steps turning the same
 *                way by at least turn_deg, the two turning most are turn steps
 *                (a ~90° turn takes about one step of each foot; further steps
 *                of a longer turn stay left/rightStance).  The sign of
 *                heading_change_deg says the direction (+ = to the left,
 *                counter-clockwise seen from +Y).
 *   sidestepLeft  one side-step cycle to the character's left: the left (lead)
 *                foot steps out, the right one closes: [touchdown of the right
 *                foot before, touchdown of the right foot after]; sidestepRight
 *                mirrored.  A step is lateral when the hips travel between
 *                lateral_min_deg and 180 - lateral_min_deg off the facing.
 *   backLeftStance / backRightStance  as left/rightStance but the hips travel
 *                backwards (more than 180 - lateral_min_deg off the facing).
 * Consecutive steps share their boundary frame, so segments chain.  Standing =
 * both feet planted and hips horizontal speed below rest_speed_cms.  A step is
 * chained to the previous one when the feet alternate and the double support
 * between them is shorter than double_support_max_s without standing; an
 * overlap up to flight_max_s is tolerated (a touchdown is seen a frame or two
 * late while the heel still slides, and brisk walks have short double
 * support).  Steps that neither chain nor start from standing (the partial
 * first step of a clip cut mid-walk, shuffles) give no segment, nor does a
 * single step from standing to standing.  Swings count (nswings) when the
 * ankle travels at least step_min_cm, or, cut by the clip's ends, moves in two
 * frames.  Facing (heading) is the horizontal normal of the sum of the unit
 * hip-to-hip and shoulder-to-shoulder vectors: pelvis and shoulders
 * counter-rotate while walking, so their sum swings less than either.
 *
 * Reach/retrieve.  Per hand, extension = distance hand–hips minus its clip
 * rest value (a low percentile).  An extension event enters above
 * reach_enter_cm and leaves below reach_leave_cm (at least reach_min_s long).
 * Its contact is its frame of lowest hand speed: the hand stops at its target
 * — not necessarily where it is farthest from the hips, since squatting to the
 * floor brings the hips down to the hand.  Events whose hand still moves
 * faster than reach_contact_speed_cms there are arm swings of a walk (reaches
 * stop: 2-6 cm/s in the Bandai raises, 1-45 cm/s in HDM05, 45 when placing on
 * the floor in passing; walking arm swings never drop below ~58 cm/s).  A hold
 * (hand speed below hold_speed_cms for at least hold_min_s around the contact)
 * adds start_contact and end_contact.  reach = [start of motion, contact],
 * retrieve = [contact, back at rest]; the motion starts where the extension
 * leaves its low — the frame nearest the event within rest_band_cm of the
 * lowest extension back to the neighbouring event — or earlier, where the hand
 * was still relative to the hips (hand_rest_speed_cms), when the extension dips
 * on the way (a hand rising past the hip first comes closer to it); the end
 * mirrors this.  Simultaneous events of both hands (overlapping, contacts less
 * than both_hands_s apart) are one two-hand reach when alike (peak extensions
 * within both_hands_ratio, contact heights within both_hands_height_cm);
 * otherwise only the stronger is kept — the other hand follows the body (on
 * the knee in a squat).
 *
 * Walk and reach segments are independent and may overlap (HDM05 actors step
 * while reaching). */
#ifndef MC_SEGMENT_H
#define MC_SEGMENT_H

#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

/* ---- body roles */
typedef enum {
    SEG_ROLE_HIPS,
    SEG_ROLE_HEAD,
    SEG_ROLE_LEFT_HIP,       /* thigh joint (hip joint centre) */
    SEG_ROLE_RIGHT_HIP,
    SEG_ROLE_LEFT_FOOT,      /* ankle */
    SEG_ROLE_RIGHT_FOOT,
    SEG_ROLE_LEFT_TOE,       /* ball of the foot */
    SEG_ROLE_RIGHT_TOE,
    SEG_ROLE_LEFT_SHOULDER,  /* upper-arm joint */
    SEG_ROLE_RIGHT_SHOULDER,
    SEG_ROLE_LEFT_HAND,
    SEG_ROLE_RIGHT_HAND,
    SEG_ROLE_COUNT
} seg_role;

/* Joint name per role. */
typedef struct {
    const char *joint[SEG_ROLE_COUNT];
} seg_role_names;

/* Presets: Bandai-Namco BVH (Hips, Foot_L, Toes_L, ...), Acclaim ASF as HDM05
 * and CMU use it (root, lfoot, ltoes, ...), CMU BVH (Hips, LeftFoot,
 * LeftToeBase, ...). */
extern const seg_role_names seg_roles_bandai;
extern const seg_role_names seg_roles_acclaim;
extern const seg_role_names seg_roles_cmu_bvh;

/* "hips", "head", "left_hip", ..., "right_hand" (for manifests); -1 if unknown. */
const char *seg_role_name(seg_role r);
int seg_role_from_name(const char *name);

/* Joint indices per role. */
typedef struct {
    int joint[SEG_ROLE_COUNT];
} seg_body;

/* Looks every role's joint up; on a missing name one error naming the role, the
 * joint and file (the clip, for the message). */
int seg_body_resolve(seg_body *b, const skeleton *s, const seg_role_names *names, const char *file,
                     diag_sink *d);
/* The first preset whose names all exist in s; an error when none fits. */
int seg_body_guess(seg_body *b, const skeleton *s, const char *file, diag_sink *d);

/* ---- parameters (cm, cm/s, s, degrees) */
typedef struct {
    double velocity_window_s;   /* half span of the central differences */
    double floor_percentile;    /* in [0, 1]: floor level of a contact joint */
    double contact_height_on_cm, contact_height_off_cm;
    double contact_speed_on_cms, contact_speed_off_cms;
    double contact_min_s;       /* shorter contacts are dropped */
    double swing_min_s;         /* shorter interior gaps are closed */
    double step_min_cm;         /* swing-foot travel for a swing to count as a step */
    double rest_speed_cms;      /* hips horizontal speed when standing */
    double double_support_max_s;
    double flight_max_s;        /* tolerated overlap of consecutive swings (late touchdowns) */
    double turn_deg;
    double lateral_min_deg;     /* travel direction vs facing: forward below, back above 180 - it */
    double hand_rest_percentile;
    double reach_enter_cm, reach_leave_cm;
    double reach_min_s;
    double reach_contact_speed_cms; /* hand speed at contact; faster = arm swing */
    double hold_speed_cms, hold_min_s;
    double hand_rest_speed_cms; /* hand still relative to the hips */
    double rest_band_cm;
    double both_hands_s;
    double both_hands_ratio;     /* weaker / stronger peak extension of a two-hand reach */
    double both_hands_height_cm; /* contact height difference of a two-hand reach */
} seg_params;

void seg_params_default(seg_params *p);

/* ---- results */
typedef enum {
    SEG_BEGIN_LEFT_STANCE,
    SEG_BEGIN_RIGHT_STANCE,
    SEG_LEFT_STANCE,
    SEG_RIGHT_STANCE,
    SEG_END_LEFT_STANCE,
    SEG_END_RIGHT_STANCE,
    SEG_TURN_LEFT_RIGHT_STANCE,
    SEG_TURN_RIGHT_LEFT_STANCE,
    SEG_SIDESTEP_LEFT,
    SEG_SIDESTEP_RIGHT,
    SEG_BACK_LEFT_STANCE,
    SEG_BACK_RIGHT_STANCE,
    SEG_REACH,
    SEG_RETRIEVE,
    SEG_PRIMITIVE_COUNT
} seg_primitive;

/* The graph vocabulary: "beginLeftStance", ..., "reach", "retrieve". */
const char *seg_primitive_name(seg_primitive p);
int seg_primitive_is_walk(seg_primitive p);

typedef enum { SEG_HAND_NONE, SEG_HAND_LEFT, SEG_HAND_RIGHT, SEG_HAND_BOTH, SEG_HAND_COUNT } seg_hand;
const char *seg_hand_name(seg_hand h); /* "", "left", "right", "both" */

typedef enum {
    SEG_LABEL_CONTACT,        /* hand at its target */
    SEG_LABEL_START_CONTACT,  /* hand hold begins */
    SEG_LABEL_END_CONTACT,    /* hand hold ends */
    SEG_LABEL_LEFT_CONTACT,   /* left foot touchdown */
    SEG_LABEL_RIGHT_CONTACT,
    SEG_LABEL_LEFT_LIFTOFF,
    SEG_LABEL_RIGHT_LIFTOFF,
    SEG_LABEL_KIND_COUNT
} seg_label_kind;

/* "contact", "start_contact", "end_contact", "left_contact", "right_contact",
 * "left_liftoff", "right_liftoff". */
const char *seg_label_name(seg_label_kind k);

#define SEG_MAX_LABELS 8

typedef struct {
    seg_label_kind kind;
    int frame; /* clip frame, within [first, last] of its segment */
} seg_label;

typedef struct {
    seg_primitive primitive;
    seg_hand hand;             /* reach/retrieve: which hand(s); SEG_HAND_NONE for steps */
    int first, last;           /* clip frames, inclusive; consecutive segments share a frame */
    double step_length_cm;     /* hips displacement on the floor, first → last */
    double heading_change_deg; /* signed facing change first → last, + = to the left */
    /* reach/retrieve: the hand's position at contact relative to the hips'
     * floor point at the reach's first frame, in that frame's facing (x = to
     * the left, y = up from the floor, z = forward); for two hands the right
     * hand's, and contact_local2_cm the left hand's. */
    vec3 contact_local_cm;
    vec3 contact_local2_cm;
    int nlabels;
    seg_label labels[SEG_MAX_LABELS];
} seg_segment;

typedef struct {
    int nframes;
    double fps;
    double floor_cm;                 /* floor height (lowest foot point, low percentile), cm */
    unsigned char *foot_contact[2];  /* [nframes] per foot (0 left, 1 right): 1 = planted */
    int nswings;                     /* swing phases of both feet, incl. ones cut by the clip ends */
    int nsegments;
    seg_segment *segments;           /* by first frame, then primitive */
} seg_result;

enum { SEG_WALK = 1, SEG_REACHES = 2 };

/* Segments one clip; what selects walk steps (SEG_WALK) and/or reaches
 * (SEG_REACHES).  file names the clip in diagnostics.  On error *out is empty. */
int seg_clip(const skeleton *s, const motion *m, const seg_body *b, const seg_params *p, int what,
             seg_result *out, const char *file, diag_sink *d);
void seg_result_free(seg_result *r);

/* ---- report over many clips */
typedef struct {
    int clips;
    int swings;
    int segments[SEG_PRIMITIVE_COUNT][SEG_HAND_COUNT];
    int sources[SEG_PRIMITIVE_COUNT][SEG_HAND_COUNT]; /* clips giving at least one */
} seg_report;

void seg_report_init(seg_report *r);
void seg_report_add(seg_report *r, const seg_result *res);
/* One line per primitive (reach/retrieve per hand) with segment and clip
 * counts; primitives without data are marked "no data". */
void seg_report_print(const seg_report *r, FILE *out);

#endif
