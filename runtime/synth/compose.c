/* compose.c — elementary actions the capture does not cover, composed from
 * captured primitives, IK tracks and procedural layers (see synth.h).
 *
 * Hand tasks (pick, place, insert, screw) share one timeline:
 *     reach (captured) | middle phase (composed) | retrieve (captured)
 * The reach and retrieve come from a model action — "pickRight",
 * "placeRight", "raiseRight", ... — as captured, mirrored for the other hand,
 * or made symmetric for both hands: the REACH_CANDIDATES whose reach envelope
 * lies nearest the target are optimised (contact label onto the hand's first
 * target, ankles kept on the floor) and the one coming nearest wins.  Before
 * it the worker may step on the spot: both hands square up to the targets, a
 * one-hand target far to the side is faced.  The middle phase settles the
 * body and holds it while the hands work:
 *     pick, place  COMPOSE_GRASP_S at the grasp (contact in its middle);
 *     insert       a push from start_contact to contact along the approach
 *                  at COMPOSE_PUSH_CM_S (at least COMPOSE_PUSH_MIN_S), then
 *                  COMPOSE_RELEASE_S;
 *     screw        the push when start_contact and contact differ, then the
 *                  turns: params.turns (default COMPOSE_TURNS) at
 *                  COMPOSE_TURN_HAND_S per turn by hand or COMPOSE_TURN_TOOL_S
 *                  with a tool, or params.duration_s; each turn is a forearm
 *                  stroke of COMPOSE_TWIST_DEG (within the joint's twist range).
 * Labels: start_contact when the hand reaches its first target, contact (the
 * grasp, the end of the push), end_contact when it leaves.  The hands follow
 * IK tracks (track.h): a minimum-jerk straight way in from where the reach
 * starts the hand (a guide), an approach of COMPOSE_APPROACH_CM along the
 * keyframe's approach direction over COMPOSE_APPROACH_S before the contact,
 * the targets at their labels, and a straight way out to where the retrieve
 * leaves the hand; a keyframe direction is an aim of the hand's bone.  Holds
 * the arms still cannot reach below them make the knees bend (crouch).
 * Before the worker moves on it steps back to where it stood.
 *
 * Transfer: the body holds; both hands meet at the targets in
 * COMPOSE_TRANSFER_S + COMPOSE_TRANSFER_S_PER_M per metre the farther hand
 * travels, hold COMPOSE_TRANSFER_HOLD_S (contact: the object changes hand)
 * and go back as long.  Look at: the head and neck aim at the point, turning
 * in COMPOSE_LOOK_TURN_S + COMPOSE_LOOK_TURN_S_PER_90 per 90 degrees, for
 * params.duration_s (default COMPOSE_LOOK_S), and turn back over
 * COMPOSE_LOOK_BACK_S of whatever follows.  Turn: stepping in place (turn.h),
 * up to 45 degrees per step of COMPOSE_TURN_STEP_S.
 *
 * Holding: a hand that holds an object during a carry keeps it where the
 * object was taken relative to the body; an object held in both hands stays
 * between them (COMPOSE_CARRY_* in front of the body) during every action
 * until it is placed, going straight from the grasp to the carry pose and on
 * to the place target. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/synth/synth_int.h"
#include "runtime/synth/turn.h"

#define COMPOSE_GRASP_S 0.3
#define COMPOSE_APPROACH_CM 8.0
#define COMPOSE_APPROACH_S 0.3
#define COMPOSE_PUSH_CM_S 5.0
#define COMPOSE_PUSH_MIN_S 0.3
#define COMPOSE_RELEASE_S 0.2
#define COMPOSE_TURNS 3
#define COMPOSE_TURN_HAND_S 0.5
#define COMPOSE_TURN_TOOL_S 0.7
#define COMPOSE_TWIST_DEG 60.0
#define COMPOSE_BLEND_S 0.4  /* a carried pose's way from and back to the captured arms */
#define COMPOSE_TRANSFER_S 0.45
#define COMPOSE_TRANSFER_S_PER_M 0.8
#define COMPOSE_TRANSFER_HOLD_S 0.3
#define COMPOSE_LOOK_S 1.0
#define COMPOSE_LOOK_TURN_S 0.3
#define COMPOSE_LOOK_TURN_S_PER_90 0.35
#define COMPOSE_LOOK_BACK_S 0.5
#define COMPOSE_LOOK_TURN_DEG 60.0      /* a point this far to the side is turned towards first ... */
#define COMPOSE_LOOK_KEEP_DEG 20.0      /* ... until it is this far off, which the neck and head take */
#define COMPOSE_CARRY_HEIGHT_CM 100.0  /* an object in both hands: height of the hands */
#define COMPOSE_CARRY_FORWARD_CM 35.0  /* and their distance in front of the hips */
#define COMPOSE_TURN_STEP_S 0.65       /* a step of the turn in place (both feet): calm, not brisk */
#define COMPOSE_STAND_CM 3.0          /* after a retrieve: farther than this from the stance ... */
#define COMPOSE_STAND_DEG 5.0         /* ... or turned more: step back (up to COMPOSE_STEP_BACK_MAX_CM) */
#define COMPOSE_STEP_BACK_MAX_CM 60.0
#define COMPOSE_HAND_AZIMUTH_DEG 15.0   /* one hand: the target this far to its side of straight ahead ... */
#define COMPOSE_TURN_TO_DEG 40.0        /* ... is faced first when it is more than this off */
#define COMPOSE_SQUARE_UP_DEG 8.0     /* both hands: turn to face the targets' middle when askew by more */
#define COMPOSE_SQUARE_SIGMA_CM 2.0   /* how firmly (cm per 1/60 rad) a both-hand reach keeps its facing */
#define COMPOSE_IK_ITERATIONS 20
#define COMPOSE_CROUCH_MISS_CM 1.0   /* a hold missed by more, below the hand, ... */
#define COMPOSE_CROUCH_MARGIN_CM 2.0 /* ... lowers the hips by the shortfall and this much more, */
#define COMPOSE_CROUCH_MAX_CM 35.0   /* at most this far, */
#define COMPOSE_CROUCH_RAMP_S 0.5    /* ramped in and out over this */
#define COMPOSE_IK_TOLERANCE_CM 0.2 /* re-centring the regulariser stops below this (an invisible miss) */

enum { SLOT_START, SLOT_CONTACT, SLOT_END, NSLOTS };
static const char *const slot_labels[NSLOTS] = {IR_LABEL_START_CONTACT, IR_LABEL_CONTACT, IR_LABEL_END_CONTACT};

static int step_to(synth_ctx *c, action_run *ar, vec3 to, double facing, const char *name);

static int frames_of(const synth_ctx *c, double seconds)
{
    int n = (int)lround(seconds * c->m->fps);
    return n < 1 ? 1 : n;
}

/* ================================================================ hands */

/* The side (SYNTH_TRACK_LEFT/RIGHT) of a hand joint, or -1. */
static int hand_side(const synth_ctx *c, int joint)
{
    if (joint < 0) return -1;
    if (joint == c->tracks[SYNTH_TRACK_LEFT].joint) return SYNTH_TRACK_LEFT;
    if (joint == c->tracks[SYNTH_TRACK_RIGHT].joint) return SYNTH_TRACK_RIGHT;
    return -1;
}

/* A hand's keyframes of one action, by label slot. */
typedef struct {
    const ir_keyframe *key[NSLOTS];
} hand_keys;

static int slot_of(const char *label)
{
    for (int i = 0; i < NSLOTS; i++)
        if (strcmp(label, slot_labels[i]) == 0) return i;
    return -1;
}

/* The keys of both hands; returns the mask of hands with keys (1 left, 2 right). */
static int collect_keys(const synth_ctx *c, const ir_action *a, hand_keys hk[2])
{
    memset(hk, 0, 2 * sizeof *hk);
    int mask = 0;
    for (size_t i = 0; i < a->nconstraints; i++) {
        const ir_constraint *con = &a->constraints[i];
        if (con->kind != IR_KEYFRAME) continue;
        int side = hand_side(c, con->joint_index), slot = slot_of(con->key.label);
        if (side < 0 || slot < 0) continue;
        hk[side].key[slot] = &con->key;
        mask |= 1 << side;
    }
    return mask;
}

/* The slot of a hand's first keyframe, or -1 without any. */
static int first_slot(const hand_keys *h)
{
    for (int s = 0; s < NSLOTS; s++)
        if (h->key[s]) return s;
    return -1;
}

static const ir_keyframe *first_key(const hand_keys *h)
{
    int s = first_slot(h);
    return s < 0 ? NULL : h->key[s];
}

/* A keyframe position with unconstrained components taken from fallback. */
static vec3 key_point(const ir_keyframe *k, vec3 fallback)
{
    vec3 p = fallback;
    for (int a = 0; a < 3; a++)
        if (k->position.mask & (1u << a)) p = vec3_set(p, a, vec3_get(k->position.p, a));
    return p;
}

/* ---------------------------------------------------------------- choosing primitives */

typedef struct {
    prim_set set;
    prim_variant variant;
    char action[MODEL_NAME_MAX];
    double envelope, score;
    int prim;  /* the winner's reach primitive ... */
    double *x; /* ... and its optimised latent (malloc'd) */
} reach_choice;

static int action_hand(const char *action)
{
    size_t n = strlen(action);
    if (n > 4 && strcmp(action + n - 4, "Left") == 0) return 1;
    if (n > 5 && strcmp(action + n - 5, "Right") == 0) return 2;
    if (n > 4 && strcmp(action + n - 4, "Both") == 0) return 3;
    return 0;
}

/* Whether a model action for hands ah (mask 1 left, 2 right, 3 both; 0
 * none) can serve the hands, and as which variant: as captured, the other
 * hand's mirrored, a one-hand action made symmetric for both (mirroring
 * needs mirror_ok). */
static int serves(int hands, int ah, int mirror_ok, prim_variant *v)
{
    if (ah == 0) return 0;
    if (ah == hands) *v = VARIANT_AS_CAPTURED;
    else if (hands == 3 && ah != 3) *v = VARIANT_SYMMETRIC;
    else if (hands != 3 && ah == 3 - hands) *v = VARIANT_MIRRORED;
    else return 0;
    return *v == VARIANT_AS_CAPTURED || mirror_ok;
}

/* The reach primitive of a model action (a start primitive with a contact
 * label and an envelope, followed by an end primitive), or -1. */
static int reach_prim(const motion_model *m, const prim_set *s)
{
    for (int i = 0; i < s->n; i++) {
        const model_primitive *p = &m->prims[s->idx[i]];
        int has_contact = 0;
        for (int l = 0; l < p->nlabels; l++) has_contact |= strcmp(p->labels[l].name, IR_LABEL_CONTACT) == 0;
        if (p->type != MODEL_PRIM_START || !has_contact || p->stats.ncontacts == 0) continue;
        for (int e = 0; e < m->nedges; e++)
            if (m->edges[e].from == s->idx[i] && m->prims[m->edges[e].to].type == MODEL_PRIM_END) return s->idx[i];
    }
    return -1;
}

/* Distance (cm) of a point from a box. */
static double box_distance(vec3 p, vec3 lo, vec3 hi)
{
    double d2 = 0;
    for (int a = 0; a < 3; a++) {
        double v = vec3_get(p, a), e = v < vec3_get(lo, a) ? vec3_get(lo, a) - v : v > vec3_get(hi, a) ? v - vec3_get(hi, a) : 0;
        d2 += e * e;
    }
    return sqrt(d2);
}

/* A world point in the frame the envelopes use (x left, y up from the floor, z forward of the hips' floor point). */
static vec3 body_point(const synth_ctx *c, vec3 p)
{
    vec3 r = vec3_sub(p, c->pos);
    double h = c->heading;
    return vec3_make(r.x * cos(h) - r.z * sin(h), r.y, r.x * sin(h) + r.z * cos(h));
}

#define REACH_CANDIDATES 3 /* sets tried by optimisation, the best by envelope first */

/* Each model action's primitives as they could serve the hands (mask 1 left,
 * 2 right, 3 both): as captured, mirrored, or symmetric.  The candidates
 * whose reach envelope lies nearest the target (the hand's, mirrored; both
 * hands' middle) have their reach optimised for the keys, and the one that
 * comes nearest wins (the IK takes less), with small preferences for the
 * same kind of action (3 cm), captured over mirrored (1 cm) over symmetric
 * (2 cm).  An envelope alone misleads: one low pick among 29 high ones
 * widens pickRight's box to a height its latent space hardly reaches. */
static int choose_reach(synth_ctx *c, const action_run *ar, int hands, const vec3 targets[2], const synth_key *keys,
                        int nkeys, const synth_end *end, reach_choice *best)
{
    const motion_model *m = c->m;
    reach_choice cand[REACH_CANDIDATES];
    int ncand = 0;
    for (int i = 0; i < m->nprims; i++) {
        const char *act = m->prims[i].action;
        int dup = 0;
        for (int k = 0; k < i; k++) dup |= strcmp(m->prims[k].action, act) == 0;
        int ah = action_hand(act);
        if (dup || ah == 0) continue;
        reach_choice rc;
        synth_prims_named(m, act, &rc.set);
        int rp = reach_prim(m, &rc.set);
        if (rp < 0) continue;
        if (!serves(hands, ah, c->has_mirror, &rc.variant)) continue;
        vec3 p;
        if (hands == 3)
            p = rc.variant == VARIANT_SYMMETRIC ? targets[ah == 1 ? 0 : 1] : vec3_lerp(targets[0], targets[1], 0.5);
        else
            p = targets[hands == 1 ? 0 : 1];
        vec3 b = body_point(c, p);
        if (rc.variant == VARIANT_MIRRORED) b.x = -b.x;
        const model_stats *st = &m->prims[rp].stats;
        const char *kn = ir_action_name(ar->a->kind == IR_PLACE ? IR_PLACE : IR_PICK);
        rc.score = (strncmp(act, kn, strlen(kn)) == 0 ? 0 : 3.0) +
                   (rc.variant == VARIANT_MIRRORED ? 1.0 : rc.variant == VARIANT_SYMMETRIC ? 2.0 : 0);
        double envelope = box_distance(b, st->contact_min_cm, st->contact_max_cm) + rc.score;
        snprintf(rc.action, sizeof rc.action, "%s", act);
        /* keep the REACH_CANDIDATES nearest by envelope, in that order */
        int at = ncand;
        while (at > 0 && envelope < cand[at - 1].envelope) at--;
        if (at >= REACH_CANDIDATES) continue;
        if (ncand < REACH_CANDIDATES) ncand++;
        memmove(&cand[at + 1], &cand[at], (size_t)(ncand - 1 - at) * sizeof cand[0]);
        rc.envelope = envelope;
        cand[at] = rc;
    }
    best->score = HUGE_VAL;
    best->x = NULL;
    for (int i = 0; i < ncand; i++) {
        double miss, *x;
        int prim, r = synth_step_solve(c, ar, &cand[i].set, cand[i].variant, -1, keys, nkeys, end, &prim, &x, &miss);
        if (r < 0) {
            free(best->x);
            best->x = NULL;
            return -1;
        }
        if (r == 0 && miss + cand[i].score < best->score) {
            free(best->x);
            *best = cand[i];
            best->score = miss + cand[i].score;
            best->prim = prim;
            best->x = x;
        } else if (r == 0) {
            free(x);
        }
    }
    return best->score < HUGE_VAL ? 0 : 1;
}

/* ---------------------------------------------------------------- tracks */

/* The chain joint every other chain joint hangs from (0, the root, when none does). */
static int chain_top(const skeleton *s, const ik_chain *chain)
{
    for (int a = 0; a < chain->njoints; a++) {
        int top = chain->joints[a], all = 1;
        for (int b = 0; b < chain->njoints && all; b++) {
            int j = chain->joints[b];
            while (j >= 0 && j != top) j = s->joints[j].parent;
            all = j == top;
        }
        if (all) return top;
    }
    return 0;
}

/* The chains and axes of the tracks, from the rig's reference pose. */
static int init_tracks(synth_ctx *c)
{
    ik_rig *rig = synth_rig(c);
    if (!rig) return -1;
    if (c->tracks[SYNTH_TRACK_HEAD].chain.njoints || c->tracks[SYNTH_TRACK_LEFT].chain.njoints) return 0;
    diag_sink quiet;
    diag_sink_init(&quiet);
    int f = c->out.n - 1;
    vec3 gp[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    fk_pose(&c->m->skel, out_trans(c, f), out_rot(c, f), gp, gr);
    for (int side = 0; side < 2; side++) {
        track *t = &c->tracks[side];
        if (t->joint < 0 || ik_chain_arm(rig, side == 0 ? IK_SIDE_LEFT : IK_SIDE_RIGHT, 1, &t->chain, &quiet)) {
            t->joint = -1;
            continue;
        }
        /* the hand continues the forearm: its bone runs along its own offset's direction */
        t->axis = vec3_norm(c->m->skel.joints[t->joint].offset);
    }
    track *h = &c->tracks[SYNTH_TRACK_HEAD];
    if (h->joint >= 0 && !ik_chain_head(rig, &h->chain, &quiet))
        h->axis = quat_rotate(quat_conj(gr[h->joint]), rig->forward); /* the gaze: the body's forward in the head's frame */
    else
        h->joint = -1;
    for (int i = 0; i < SYNTH_NTRACKS; i++)
        if (c->tracks[i].joint >= 0) c->tracks[i].top = chain_top(&c->m->skel, &c->tracks[i].chain);
    diag_sink_free(&quiet);
    return 0;
}

static track_body body_of(const void *user, const vec3 *gpos, const quat *grot)
{
    const synth_ctx *c = user;
    track_body b;
    vec3 h = gpos[c->root];
    b.origin = vec3_make(h.x, c->pos.y, h.z);
    b.facing = synth_body_facing(c, gpos, grot);
    return b;
}

/* Adds a segment, starting after the track's last one (a segment squeezed to nothing is dropped). */
static int add_seg(synth_ctx *c, track *t, track_seg seg)
{
    track_seg *prev = track_last(t);
    if (prev && seg.first <= prev->last) seg.first = prev->last + 1;
    if (seg.first > seg.last) return 0;
    return track_add(t, &seg, c->d);
}

static track_seg seg_make(track_kind kind, int first, int last, vec3 a, vec3 b, int blend_in, int blend_out)
{
    track_seg s;
    memset(&s, 0, sizeof s);
    s.kind = kind;
    s.first = first;
    s.last = last;
    s.a = a;
    s.b = b;
    s.blend_in = blend_in;
    s.blend_out = blend_out;
    return s;
}

/* The hand's world position on an output frame as synthesised so far. */
static vec3 hand_at(synth_ctx *c, int side, int f)
{
    vec3 gp[SKEL_MAX_JOINTS];
    fk_pose(&c->m->skel, out_trans(c, f), out_rot(c, f), gp, NULL);
    return gp[c->tracks[side].joint];
}

static vec3 hand_now(synth_ctx *c, int side) { return hand_at(c, side, c->out.n - 1); }

/* Is the hand holding an object it shares with the other hand? */
static int held_by_both(const synth_ctx *c)
{
    return c->held[0] && c->held[1] && strcmp(c->held[0], c->held[1]) == 0;
}

/* Per hand of a task: its targets at the three frames and what shapes the way there. */
typedef struct {
    vec3 p[NSLOTS];
    const ir_keyframe *first;
    int has_dir;
    vec3 dir;
    int has_approach;
    vec3 approach;
} hand_plan;

static void plan_hand(const hand_keys *hk, vec3 fallback, hand_plan *hp)
{
    memset(hp, 0, sizeof *hp);
    hp->first = first_key(hk);
    vec3 prev = key_point(hp->first, fallback);
    for (int s = 0; s < NSLOTS; s++) {
        const ir_keyframe *k = hk->key[s];
        hp->p[s] = k ? key_point(k, prev) : prev;
        prev = hp->p[s];
        if (k && k->has_direction && !hp->has_dir) {
            hp->has_dir = 1;
            hp->dir = k->direction;
        }
        if (k && k->has_approach && !hp->has_approach) {
            hp->has_approach = 1;
            hp->approach = vec3_norm(k->approach);
        }
    }
}

/* The hand's track of a task: approach, the targets at start_contact (S),
 * contact (C) and end_contact (E), and back to the captured motion.  The
 * way in spans the reach from its first frame (or, where the track still
 * leads the hand then, as for an object carried, goes straight on from
 * there), the way out blend_out frames of the retrieve: the farther the IK
 * takes the hand from the captured reach, the more time it gets to get there. */
static int hand_track(synth_ctx *c, int side, const hand_plan *hp, int reach_first, int S, int C, int E,
                      int from_held, int blend_out)
{
    track *t = &c->tracks[side];
    int napp = frames_of(c, COMPOSE_APPROACH_S);
    track_seg seg;
    if (hp->has_approach) {
        vec3 from = vec3_sub(hp->p[SLOT_START], vec3_scale(hp->approach, COMPOSE_APPROACH_CM));
        seg = seg_make(TRACK_LINE, S - napp, S, from, hp->p[SLOT_START], 0, 0);
    } else {
        seg = seg_make(TRACK_POINT, S, S, hp->p[SLOT_START], hp->p[SLOT_START], 0, 0);
    }
    track_seg *prev = track_last(t);
    if (prev && seg.first <= prev->last) seg.first = prev->last + 1;
    /* a hand the track still leads when the reach starts (an object held, a
     * hold just ended) goes on from there, not from where the captured reach
     * has it */
    int go_on = prev && (from_held || (prev->kind == TRACK_BODY && prev->last + 1 >= reach_first));
    seg.blend_in = go_on ? seg.first - prev->last : seg.first - reach_first;
    if (seg.blend_in < 1) seg.blend_in = 1;
    seg.has_direction = hp->has_dir;
    seg.direction = hp->dir;
    if (!go_on && seg.first - reach_first > 2) {
        /* the way in: a minimum-jerk straight line from where the hand is when the reach starts (a
         * captured reach made for another height would take the hand there by a detour, down to the
         * floor and back up for a table) */
        track_seg way = seg_make(TRACK_LINE, reach_first + 1, seg.first - 1, hand_at(c, side, reach_first), seg.a, 1, 0);
        way.guide = 1;
        if (add_seg(c, t, way)) return -1;
        seg.blend_in = 0;
    }
    if (add_seg(c, t, seg)) return -1;
    track_seg *ls = track_last(t);
    int from = ls && ls->last >= S ? ls->last + 1 : S;
    if (C >= from) {
        seg = seg_make(TRACK_LINE, from, C, hp->p[SLOT_START], hp->p[SLOT_CONTACT], 0, 0);
        seg.has_direction = hp->has_dir;
        seg.direction = hp->dir;
        if (add_seg(c, t, seg)) return -1;
    }
    seg = seg_make(TRACK_LINE, C + 1, E, hp->p[SLOT_CONTACT], hp->p[SLOT_END], 0, blend_out);
    seg.has_direction = hp->has_dir;
    seg.direction = hp->dir;
    if (E >= C + 1 && add_seg(c, t, seg)) return -1;
    if (blend_out <= 2) {
        track_seg *l = track_last(t);
        if (l) l->blend_out = blend_out;
        return 0;
    }
    /* the way out: straight to where the captured retrieve leaves the hand */
    int end = E + blend_out;
    track_seg way = seg_make(TRACK_LINE, E + 1, end - 1, hp->p[SLOT_END], hand_at(c, side, end), 0, 1);
    way.guide = 1;
    track_seg *l = track_last(t);
    if (l) l->blend_out = 0;
    return add_seg(c, t, way);
}

/* ---------------------------------------------------------------- checks */

static int has_hand_action(const motion_model *m, int hands, int mirror_ok)
{
    for (int i = 0; i < m->nprims; i++) {
        int ah = action_hand(m->prims[i].action);
        prim_set set;
        prim_variant v;
        if (!serves(hands, ah, mirror_ok, &v)) continue;
        synth_prims_named(m, m->prims[i].action, &set);
        if (reach_prim(m, &set) >= 0) return 1;
    }
    return 0;
}

int compose_check_hand(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    int rc = 0, hands = 0;
    char msg[240];
    int left = ir_joint_lookup(&m->skel, "LeftHand"), right = ir_joint_lookup(&m->skel, "RightHand");
    for (size_t i = 0; i < a->nconstraints; i++) {
        const ir_constraint *con = &a->constraints[i];
        if (con->kind != IR_KEYFRAME) {
            snprintf(msg, sizeof msg, "%s supports only keyframe constraints", ir_action_name(a->kind));
            rc = synth_action_error(plan, a, con->loc, d, msg);
        } else if (con->joint_index != left && con->joint_index != right) {
            snprintf(msg, sizeof msg, "%s takes keyframes on the hands only, not on %s", ir_action_name(a->kind),
                     con->joint);
            rc = synth_action_error(plan, a, con->joint_loc.line ? con->joint_loc : con->loc, d, msg);
        } else if (slot_of(con->key.label) < 0) {
            snprintf(msg, sizeof msg, "%s has the labels start_contact, contact and end_contact, not \"%s\"",
                     ir_action_name(a->kind), con->key.label);
            rc = synth_action_error(plan, a, con->key.label_loc, d, msg);
        } else {
            hands |= con->joint_index == left ? 1 : 2;
        }
    }
    for (size_t i = 0; i < a->nevents; i++)
        if (slot_of(a->events[i].label) < 0) {
            snprintf(msg, sizeof msg, "%s has the labels start_contact, contact and end_contact, not \"%s\" for the %s event",
                     ir_action_name(a->kind), a->events[i].label, ir_event_name(a->events[i].kind));
            rc = synth_action_error(plan, a, a->events[i].loc, d, msg);
        }
    if (rc) return rc;
    if (!hands) {
        snprintf(msg, sizeof msg, "%s needs a keyframe on a hand (where to reach)", ir_action_name(a->kind));
        return synth_action_error(plan, a, a->loc, d, msg);
    }
    if (!has_hand_action(m, hands, left >= 0 && right >= 0)) {
        snprintf(msg, sizeof msg, "the model has no reach primitive for %s with %s", ir_action_name(a->kind),
                 hands == 3 ? "both hands" : hands == 1 ? "the left hand" : "the right hand");
        return synth_action_error(plan, a, a->loc, d, msg);
    }
    return 0;
}

/* ---------------------------------------------------------------- the hand task */

static int add_label(synth_ctx *c, action_run *ar, const char *label, int frame)
{
    return sidecar_add_label(ar->sa, label, frame) ? 0 : diag_error(c->d, NULL, 0, 0, "out of memory");
}

static int add_composition(synth_ctx *c, action_run *ar, const char *text)
{
    return sidecar_add_composition(ar->sa, text) ? diag_error(c->d, NULL, 0, 0, "out of memory") : 0;
}

/* The middle phase's frames: push (start_contact to contact) and work (contact to end_contact). */
static void middle_frames(const synth_ctx *c, const ir_action *a, const hand_plan hp[2], int hands, int *push,
                          int *work, const char **what)
{
    double dist = 0;
    for (int s = 0; s < 2; s++)
        if (hands & (1 << s)) dist = fmax(dist, vec3_dist(hp[s].p[SLOT_START], hp[s].p[SLOT_CONTACT]));
    *push = 0;
    switch (a->kind) {
    case IR_INSERT:
        *push = frames_of(c, fmax(COMPOSE_PUSH_MIN_S, dist / COMPOSE_PUSH_CM_S));
        *work = frames_of(c, COMPOSE_RELEASE_S);
        *what = "push";
        break;
    case IR_SCREW: {
        if (dist > 0.01) *push = frames_of(c, fmax(COMPOSE_PUSH_MIN_S, dist / COMPOSE_PUSH_CM_S));
        const ir_params *pr = &a->params;
        double per = a->tool.id || a->tool.name ? COMPOSE_TURN_TOOL_S : COMPOSE_TURN_HAND_S;
        double turns = (pr->present & IR_PARAM_TURNS) ? pr->turns : COMPOSE_TURNS;
        double secs = (pr->present & IR_PARAM_DURATION) ? pr->duration_s : turns * per;
        *work = frames_of(c, secs);
        *what = "screw";
        break;
    }
    default:
        *work = frames_of(c, COMPOSE_GRASP_S);
        *what = "grasp";
        break;
    }
}

/* The screwing hand: the one holding the tool, else the one at the contact. */
static int twist_hand(const hand_keys hk[2], int hands)
{
    if (hands != 3) return hands == 1 ? 0 : 1;
    return hk[1].key[SLOT_CONTACT] || !hk[0].key[SLOT_CONTACT] ? 1 : 0;
}

static int add_twist(synth_ctx *c, int side, int first, int last, double turns)
{
    const char *forearm = side == 0 ? "LeftForeArm" : "RightForeArm";
    int j = ir_joint_lookup(&c->m->skel, forearm);
    if (j < 0 || last <= first) return 0;
    synth_twist *tw = synth_grow((void **)&c->twists, &c->ntwists, &c->twists_cap, sizeof *tw);
    if (!tw) return diag_error(c->d, NULL, 0, 0, "out of memory");
    tw->joint = j;
    tw->first = first;
    tw->last = last;
    tw->turns = turns;
    tw->amplitude = COMPOSE_TWIST_DEG * GEOM_DEG;
    return 0;
}

int compose_run_hand(synth_ctx *c, action_run *ar)
{
    const ir_action *a = ar->a;
    hand_keys hk[2];
    int hands = collect_keys(c, a, hk);
    if (init_tracks(c)) return -1;
    for (int s = 0; s < 2; s++)
        if ((hands & (1 << s)) && c->tracks[s].joint < 0)
            return diag_error(c->d, NULL, 0, 0, "the skeleton has no arm chain for the %s hand", s ? "right" : "left");
    hand_plan hp[2];
    vec3 targets[2];
    int was_held_by_both = held_by_both(c) && hands == 3, stepped_back = 0;
    for (int s = 0; s < 2; s++) {
        if (!(hands & (1 << s))) continue;
        plan_hand(&hk[s], hand_now(c, s), &hp[s]);
        targets[s] = hp[s].p[SLOT_START];
    }
    if (hands != 3) targets[hands == 1 ? 1 : 0] = targets[hands == 1 ? 0 : 1];
    /* one hand: a target far to the side is faced first (people turn to what they take; the captured
     * reaches turn a little, not a quarter turn) */
    if (hands != 3) {
        int side = hands == 1 ? 0 : 1;
        vec3 b = body_point(c, targets[side]);
        double az = atan2(b.x, b.z), want = (side == 0 ? 1 : -1) * COMPOSE_HAND_AZIMUTH_DEG * GEOM_DEG;
        if (fabs(az - want) > COMPOSE_TURN_TO_DEG * GEOM_DEG && hypot(b.x, b.z) > 10.0) {
            if (step_to(c, ar, c->pos, c->heading + az - want, "turnToTarget")) return -1;
            if (add_composition(c, ar, "composed: steps on the spot to face the target")) return -1;
        }
    }
    /* both hands work symmetrically: square up first when the worker stands askew (as the symmetric
     * variants assume): face across the line between the two targets, their middle straight ahead */
    if (hands == 3) {
        vec3 lr = vec3_sub(targets[0], targets[1]), mid = vec3_lerp(targets[0], targets[1], 0.5);
        double face = atan2(-lr.z, lr.x), dist = hypot(body_point(c, mid).x, body_point(c, mid).z);
        vec3 stand_at = vec3_make(mid.x - dist * sin(face), c->pos.y, mid.z - dist * cos(face));
        double askew = synth_wrap_angle(face - c->heading);
        if (hypot(lr.x, lr.z) > 5.0 && (fabs(askew) > COMPOSE_SQUARE_UP_DEG * GEOM_DEG ||
                                        hypot(stand_at.x - c->pos.x, stand_at.z - c->pos.z) > COMPOSE_STAND_CM)) {
            if (step_to(c, ar, stand_at, face, "squareUp")) return -1;
            if (add_composition(c, ar, "composed: steps on the spot to face what both hands take")) return -1;
        }
    }
    /* the composed middle's length (it does not depend on the reach) */
    int push, work;
    const char *what;
    middle_frames(c, a, hp, hands, &push, &work, &what);
    int pick_like = a->kind == IR_PICK || a->kind == IR_PLACE;
    int slot_offset[NSLOTS] = {0, pick_like ? work / 2 : push, push + work};
    /* reach: the contact label onto each hand's first target, at the time its label asks for */
    synth_key keys[2];
    int nkeys = 0;
    for (int s = 0; s < 2; s++)
        if (hands & (1 << s)) {
            memset(&keys[nkeys], 0, sizeof keys[nkeys]);
            keys[nkeys].joint = c->tracks[s].joint;
            keys[nkeys].target = ir_point_xyz(targets[s]);
            keys[nkeys].label = IR_LABEL_CONTACT;
            keys[nkeys].has_time = hp[s].first->has_time;
            keys[nkeys].time_s = hp[s].first->time_s - slot_offset[first_slot(&hk[s])] / c->m->fps;
            nkeys++;
        }
    synth_end stand = {c->pos, c->heading, 1, 0}; /* the retrieve comes back to where the worker stood */
    /* a symmetric reach keeps facing the middle (the captured one-hand reach turns towards its side) */
    synth_end square = {c->pos, c->heading, 0, COMPOSE_SQUARE_SIGMA_CM};
    reach_choice rc;
    int r = choose_reach(c, ar, hands, targets, keys, nkeys, hands == 3 ? &square : NULL, &rc);
    if (r) return r < 0 ? -1 : diag_error(c->d, NULL, 0, 0, "the model has no reach primitive for %s", ir_action_name(a->kind));
    int cur = rc.prim, first, labels[MODEL_MAX_LABELS];
    r = synth_step_append(c, ar, rc.prim, rc.x, rc.variant, &first, labels);
    free(rc.x);
    if (r) return -1;
    const model_primitive *reach = &c->m->prims[cur];
    int S = c->out.n - 1;
    for (int l = 0; l < reach->nlabels; l++)
        if (strcmp(reach->labels[l].name, IR_LABEL_CONTACT) == 0) S = labels[l];
    /* the composed middle */
    int base = c->out.n - 1;
    if (synth_hold(c, push + work)) return -1;
    if (synth_record(c, ar, what, base, SIDECAR_COMPOSED, 0, NULL)) return -1;
    int C = base + slot_offset[SLOT_CONTACT], E = base + slot_offset[SLOT_END];
    /* retrieve */
    int retr_first;
    r = synth_step(c, ar, &rc.set, rc.variant, &cur, NULL, 0, &stand, &retr_first, labels);
    if (r < 0) return -1;
    /* the reach often steps towards the target and the retrieve rarely comes all the way back: before the
     * worker moves on (the plan's paths and turns start where it stood) it steps back there; between hand
     * tasks it stays, nearer the work */
    double back = hypot(stand.pos.x - c->pos.x, stand.pos.z - c->pos.z), turned = fabs(synth_wrap_angle(stand.facing - c->heading));
    ir_action_kind nk = ar->next ? ar->next->kind : IR_WAIT;
    int moving_on = !ar->next || nk == IR_WALK || nk == IR_CARRY || nk == IR_SIDESTEP || nk == IR_TURN;
    if (moving_on && (back > COMPOSE_STAND_CM || turned > COMPOSE_STAND_DEG * GEOM_DEG) && back <= COMPOSE_STEP_BACK_MAX_CM) {
        if (step_to(c, ar, stand.pos, stand.facing, "stepBack")) return -1;
        stepped_back = 1;
    }
    int blend_out = c->out.n - 1 - E;
    /* an object both hands keep: no way back to the captured arms, the hold layer takes over */
    int keep = 0;
    for (size_t i = 0; i < a->nevents; i++) keep += a->events[i].kind == IR_EVENT_ATTACH;
    if (hands == 3 && keep >= 2) blend_out = 0;
    for (int s = 0; s < 2; s++)
        if ((hands & (1 << s)) && hand_track(c, s, &hp[s], first, S, C, E, was_held_by_both, blend_out)) return -1;
    if (a->kind == IR_SCREW) {
        const ir_params *pr = &a->params;
        double turns = (pr->present & IR_PARAM_TURNS) ? pr->turns : COMPOSE_TURNS;
        if (add_twist(c, twist_hand(hk, hands), base + push, E, turns)) return -1;
    }
    if (add_label(c, ar, IR_LABEL_START_CONTACT, S) || add_label(c, ar, IR_LABEL_CONTACT, C) ||
        add_label(c, ar, IR_LABEL_END_CONTACT, E))
        return -1;
    char text[320];
    const char *hand_text = hands == 3 ? "both hands" : hands == 1 ? "the left hand" : "the right hand";
    snprintf(text, sizeof text, "reach and retrieve: captured %s primitives%s; %s: composed, %.2f s%s; %s to %s by IK "
             "with joint limits%s",
             rc.action,
             rc.variant == VARIANT_MIRRORED ? ", mirrored to the other hand"
             : rc.variant == VARIANT_SYMMETRIC ? ", the other arm made their mirror image" : "",
             what, (push + work) / c->m->fps, a->kind == IR_SCREW ? " of forearm turns" : "", hand_text,
             (hands == 3 ? hp[0].has_approach || hp[1].has_approach : hp[hands - 1].has_approach)
                 ? "the targets along the approach"
                 : "the targets",
             hp[hands == 1 ? 0 : 1].has_dir ? ", hand direction aimed" : "");
    if (add_composition(c, ar, text)) return -1;
    return stepped_back ? add_composition(c, ar, "composed: steps on the spot back to where the worker stood") : 0;
}

/* ================================================================ transfer */

int compose_check_transfer(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    int left = ir_joint_lookup(&m->skel, "LeftHand"), right = ir_joint_lookup(&m->skel, "RightHand");
    if (left < 0 || right < 0)
        return synth_action_error(plan, a, a->loc, d, "transfer needs a skeleton with both hands");
    for (size_t i = 0; i < a->nconstraints; i++) {
        const ir_constraint *con = &a->constraints[i];
        if (con->kind != IR_KEYFRAME || (con->joint_index != left && con->joint_index != right) ||
            slot_of(con->key.label) < 0)
            return synth_action_error(plan, a, con->loc, d,
                                      "transfer takes keyframes of the hands at start_contact, contact or end_contact");
    }
    for (size_t i = 0; i < a->nevents; i++)
        if (slot_of(a->events[i].label) < 0)
            return synth_action_error(plan, a, a->events[i].loc, d,
                                      "transfer events are at start_contact, contact or end_contact");
    return 0;
}

int compose_run_transfer(synth_ctx *c, action_run *ar)
{
    const ir_action *a = ar->a;
    if (init_tracks(c)) return -1;
    if (c->tracks[0].joint < 0 || c->tracks[1].joint < 0)
        return diag_error(c->d, NULL, 0, 0, "transfer needs both arms");
    hand_keys hk[2];
    collect_keys(c, a, hk);
    /* without keyframes the hands meet in front of the chest */
    vec3 now[2] = {hand_now(c, 0), hand_now(c, 1)};
    double h = c->heading;
    vec3 meet = vec3_add(c->pos, vec3_make(30 * sin(h), 105, 30 * cos(h)));
    hand_plan hp[2];
    double travel = 0;
    for (int s = 0; s < 2; s++) {
        if (first_key(&hk[s])) plan_hand(&hk[s], meet, &hp[s]);
        else {
            memset(&hp[s], 0, sizeof hp[s]);
            for (int k = 0; k < NSLOTS; k++) hp[s].p[k] = meet;
        }
        travel = fmax(travel, vec3_dist(now[s], hp[s].p[SLOT_START]));
    }
    int reach = frames_of(c, COMPOSE_TRANSFER_S + COMPOSE_TRANSFER_S_PER_M * travel / 100.0);
    int hold = frames_of(c, COMPOSE_TRANSFER_HOLD_S);
    int base = c->out.n - 1;
    if (synth_hold(c, reach + hold + reach)) return -1;
    if (synth_record(c, ar, "transfer", base, SIDECAR_COMPOSED, 0, NULL)) return -1;
    int S = base + reach, C = S + hold / 2, E = S + hold;
    for (int s = 0; s < 2; s++) {
        track *t = &c->tracks[s];
        track_seg seg = seg_make(TRACK_POINT, S, C, hp[s].p[SLOT_START], hp[s].p[SLOT_START], reach, 0);
        if (add_seg(c, t, seg)) return -1;
        seg = seg_make(TRACK_LINE, C + 1, E, hp[s].p[SLOT_CONTACT], hp[s].p[SLOT_END], 0, reach);
        if (add_seg(c, t, seg)) return -1;
    }
    if (add_label(c, ar, IR_LABEL_START_CONTACT, S) || add_label(c, ar, IR_LABEL_CONTACT, C) ||
        add_label(c, ar, IR_LABEL_END_CONTACT, E))
        return -1;
    char text[200];
    snprintf(text, sizeof text, "composed: the body holds, both hands meet by IK in %.2f s, hold %.2f s (the object "
             "changes hand at contact) and return in %.2f s", reach / c->m->fps, hold / c->m->fps, reach / c->m->fps);
    return add_composition(c, ar, text);
}

/* ================================================================ look at */

int compose_check_look(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    if (ir_joint_lookup(&m->skel, "Head") < 0 || ir_joint_lookup(&m->skel, "Neck") < 0)
        return synth_action_error(plan, a, a->loc, d, "look_at needs a skeleton with a neck and a head");
    if (!(a->params.present & IR_PARAM_LOOK_AT))
        return synth_action_error(plan, a, a->loc, d, "look_at needs params.look_at (the point looked at)");
    if (a->nconstraints || a->nevents)
        return synth_action_error(plan, a, a->loc, d, "look_at takes no constraints or events (params.look_at says where)");
    return 0;
}

int compose_run_look(synth_ctx *c, action_run *ar)
{
    const ir_params *pr = &ar->a->params;
    if (init_tracks(c)) return -1;
    track *t = &c->tracks[SYNTH_TRACK_HEAD];
    if (t->joint < 0) return diag_error(c->d, NULL, 0, 0, "look_at: the skeleton has no head chain");
    /* the neck and head turn some 80 degrees: a point further to the side is faced first, on the spot */
    vec3 b = body_point(c, pr->look_at);
    double az = atan2(b.x, b.z), keep = COMPOSE_LOOK_KEEP_DEG * GEOM_DEG, turned = 0;
    if (fabs(az) > COMPOSE_LOOK_TURN_DEG * GEOM_DEG && hypot(b.x, b.z) > 10.0) {
        if (step_to(c, ar, c->pos, c->heading + az - (az > 0 ? keep : -keep), "turnToLook")) return -1;
        turned = 1;
    }
    /* the angle the gaze turns decides how long the head takes */
    vec3 gp[SKEL_MAX_JOINTS];
    quat gr[SKEL_MAX_JOINTS];
    fk_pose(&c->m->skel, out_trans(c, c->out.n - 1), out_rot(c, c->out.n - 1), gp, gr);
    vec3 gaze = quat_rotate(gr[t->joint], t->axis), to = vec3_sub(pr->look_at, gp[t->joint]);
    double angle = acos(fmax(-1.0, fmin(1.0, vec3_dot(vec3_norm(gaze), vec3_norm(to)))));
    int turn = frames_of(c, COMPOSE_LOOK_TURN_S + COMPOSE_LOOK_TURN_S_PER_90 * angle / (0.5 * GEOM_PI));
    double dur = (pr->present & IR_PARAM_DURATION) ? pr->duration_s : COMPOSE_LOOK_S;
    int n = frames_of(c, dur);
    if (n < turn + 2) n = turn + 2;
    int base = c->out.n - 1;
    if (synth_hold(c, n)) return -1;
    if (synth_record(c, ar, "look", base, SIDECAR_COMPOSED, 0, NULL)) return -1;
    track_seg seg = seg_make(TRACK_AIM, base + turn, base + n, pr->look_at, pr->look_at, turn,
                             frames_of(c, COMPOSE_LOOK_BACK_S));
    if (add_seg(c, t, seg)) return -1;
    char text[240];
    snprintf(text, sizeof text, "composed: %sthe body holds, neck and head aim at the point by IK (joint limits) in "
             "%.2f s, turning back over %.2f s of what follows", turned ? "steps on the spot to turn towards it; " : "",
             turn / c->m->fps, COMPOSE_LOOK_BACK_S);
    return add_composition(c, ar, text);
}

/* ================================================================ turn in place */

int compose_check_turn(const motion_model *m, const ir_plan *plan, const ir_action *a, diag_sink *d)
{
    static const char *const legs[] = {"UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"};
    for (size_t i = 0; i < sizeof legs / sizeof legs[0]; i++)
        if (skel_find(&m->skel, legs[i]) < 0)
            return synth_action_error(plan, a, a->loc, d, "turn needs the model skeleton's legs (UpperLeg, LowerLeg, Foot)");
    if (!(a->params.present & IR_PARAM_ANGLE))
        return synth_action_error(plan, a, a->loc, d, "turn needs params.angle_deg");
    return synth_check_hips_path_only(m, plan, a, d);
}

/* The turn moves the skeleton's top joint; the model's root joint (the hips,
 * below a static joint_Root in Bandai-Namco files) must carry it, as in every
 * decoded primitive: frame f's joints above the root get frame ref's values
 * and the root the global transform it had. */
static void keep_above_root(synth_ctx *c, int ref, int f)
{
    const skeleton *sk = &c->m->skel;
    vec3 *tr = out_trans(c, f);
    quat *rt = out_rot(c, f);
    const vec3 *rtr = out_trans(c, ref);
    const quat *rrt = out_rot(c, ref);
    vec3 gp = tr[c->root], gp_ref = vec3_make(0, 0, 0);
    quat gr = rt[c->root], gr_ref = quat_identity();
    for (int j = sk->joints[c->root].parent; j >= 0; j = sk->joints[j].parent) {
        gp = vec3_add(tr[j], quat_rotate(rt[j], gp));
        gr = quat_mul(rt[j], gr);
    }
    /* the reference ancestors' transform, outermost first */
    int chain[SKEL_MAX_DEPTH], n = 0;
    for (int j = sk->joints[c->root].parent; j >= 0 && n < SKEL_MAX_DEPTH; j = sk->joints[j].parent) chain[n++] = j;
    for (int i = n - 1; i >= 0; i--) {
        int j = chain[i];
        gp_ref = vec3_add(gp_ref, quat_rotate(gr_ref, rtr[j]));
        gr_ref = quat_mul(gr_ref, rrt[j]);
        tr[j] = rtr[j];
        rt[j] = rrt[j];
    }
    quat inv = quat_conj(gr_ref);
    tr[c->root] = quat_rotate(inv, vec3_sub(gp, gp_ref));
    rt[c->root] = quat_normalize(quat_mul(inv, gr));
}

/* Steps on the spot to the hips floor point `to` facing `facing` (radians):
 * turns, moves shorter than a captured step, squaring up and stepping back
 * to where the worker stood; recorded as the composed primitive `name`. */
static int step_to(synth_ctx *c, action_run *ar, vec3 to, double facing, const char *name)
{
    double angle = synth_wrap_angle(facing - c->heading), dx = to.x - c->pos.x, dz = to.z - c->pos.z;
    if (synth_ensure_pose(c)) return -1;
    /* the legs' ranges relative to the stance the stepping starts from (a plan-wide reference can have a
     * knee bent the other way, which leaves a foot no room to lift) */
    int base = c->out.n - 1;
    ik_rig rig;
    if (ik_rig_init(&rig, &c->m->skel, out_trans(c, base), out_rot(c, base), c->d)) return -1;
    turn_options o;
    turn_options_default(&o);
    o.step_s = COMPOSE_TURN_STEP_S;
    int n = turn_move_nframes(angle, dx, dz, c->m->fps, &o);
    motion mo;
    if (n < 2 || motion_init(&mo, n, c->nj, c->m->fps)) {
        ik_rig_free(&rig);
        return n < 2 ? diag_error(c->d, NULL, 0, 0, "stepping: bad turn %g deg or move %g, %g cm", angle / GEOM_DEG, dx, dz)
                     : diag_error(c->d, NULL, 0, 0, "out of memory");
    }
    int rc = turn_compose_move(&rig, out_trans(c, base), out_rot(c, base), angle, dx, dz, c->m->fps, &o, &mo, NULL,
                               NULL, c->d);
    if (!rc && synth_reserve(c, base + n)) rc = diag_error(c->d, NULL, 0, 0, "out of memory");
    if (!rc) {
        for (int k = 1; k < n; k++) {
            memcpy(out_trans(c, base + k), motion_trans(&mo, k), (size_t)c->nj * sizeof(vec3));
            memcpy(out_rot(c, base + k), motion_rot(&mo, k), (size_t)c->nj * sizeof(quat));
            keep_above_root(c, base, base + k);
            quat *r = out_rot(c, base + k), *p = out_rot(c, base + k - 1);
            for (int j = 0; j < c->nj; j++) r[j] = quat_hemisphere(r[j], p[j]);
        }
        c->out.n = base + n;
        c->heading = synth_wrap_angle(c->heading + angle);
        c->pos = vec3_make(to.x, c->pos.y, to.z);
        rc = synth_record(c, ar, name, base, SIDECAR_COMPOSED, 0, NULL);
    }
    motion_free(&mo);
    ik_rig_free(&rig);
    return rc;
}

int compose_run_turn(synth_ctx *c, action_run *ar)
{
    double angle = ar->a->params.angle_deg * GEOM_DEG;
    /* an end facing (the compiler's) is where the turn must end: the turn nearest the angle that gets there */
    const ir_constraint *tc = synth_find_trajectory(c, ar->a);
    if (tc && tc->traj.has_end_facing)
        angle += synth_wrap_angle(tc->traj.end_facing_deg * GEOM_DEG - c->heading - angle);
    /* beyond half a turn: in two parts (stepping takes the shorter way round) */
    if (fabs(angle) > GEOM_PI && step_to(c, ar, c->pos, c->heading + 0.5 * angle, "turnInPlace")) return -1;
    if (fabs(angle) > GEOM_PI) angle *= 0.5;
    if (step_to(c, ar, c->pos, c->heading + angle, "turnInPlace")) return -1;
    return add_composition(c, ar, "composed: stepping in place (the capture has no turn on the spot), legs by IK "
                                  "with the feet planted");
}

int compose_reposition(synth_ctx *c, action_run *ar, vec3 to, double facing)
{
    double dist = hypot(to.x - c->pos.x, to.z - c->pos.z);
    int base = c->out.n > 0 ? c->out.n - 1 : 0;
    if (step_to(c, ar, to, facing, "stepOnTheSpot")) return -1;
    char text[200];
    snprintf(text, sizeof text, "composed: stepping on the spot over %.0f cm in %.2f s (shorter than a captured "
             "step), legs by IK with the feet planted", dist, (c->out.n - 1 - base) / c->m->fps);
    return add_composition(c, ar, text);
}

/* ================================================================ holding */

/* The hands holding objects during an action that does not move them itself:
 * an object in both hands stays between them in front of the body; during a
 * carry a single hand keeps its object where the body had it at the start. */
int compose_hold_layer(synth_ctx *c, action_run *ar)
{
    const ir_action *a = ar->a;
    ir_action_kind k = a->kind;
    int own = k == IR_PICK || k == IR_PLACE || k == IR_INSERT || k == IR_SCREW || k == IR_TRANSFER;
    int first = ar->first_frame > 0 ? ar->first_frame : 0, last = c->out.n - 1;
    int both = held_by_both(c);
    if (!own && last > first && (both || k == IR_CARRY) && (c->held[0] || c->held[1])) {
        if (init_tracks(c)) return -1;
        for (int s = 0; s < 2; s++) {
            if (!c->held[s] || c->tracks[s].joint < 0) continue;
            vec3 off;
            if (both) {
                off = vec3_make((s == 0 ? 0.5 : -0.5) * c->hold_width, COMPOSE_CARRY_HEIGHT_CM, COMPOSE_CARRY_FORWARD_CM);
            } else {
                /* where the body holds it now, relative to the body */
                vec3 gp[SKEL_MAX_JOINTS];
                quat gr[SKEL_MAX_JOINTS];
                fk_pose(&c->m->skel, out_trans(c, first), out_rot(c, first), gp, gr);
                track_body b = body_of(c, gp, gr);
                vec3 r = vec3_sub(gp[c->tracks[s].joint], b.origin);
                double h = b.facing;
                off = vec3_make(r.x * cos(h) - r.z * sin(h), r.y, r.x * sin(h) + r.z * cos(h));
            }
            int blend = frames_of(c, COMPOSE_BLEND_S);
            track *t = &c->tracks[s];
            track_seg *prev = track_last(t);
            track_seg seg = seg_make(TRACK_BODY, first, last, off, off, blend, blend);
            if (both && prev && prev->last < first) seg.blend_in = first - prev->last;
            if (prev && prev->kind == TRACK_BODY && prev->last == first) seg.first = first + 1;
            if (add_seg(c, t, seg)) return -1;
        }
        if (add_composition(c, ar, both ? "arms: composed over the steps, both hands keep the object in front "
                                          "of the body (IK)"
                                        : "arms: composed over the steps, the holding hand keeps its place "
                                          "relative to the body (IK)"))
            return -1;
    }
    /* what the hands hold from now on */
    int was_both = held_by_both(c);
    for (size_t i = 0; i < a->nevents; i++) {
        int s = hand_side(c, a->events[i].joint_index);
        if (s < 0) continue;
        c->held[s] = a->events[i].kind == IR_EVENT_ATTACH ? (a->events[i].object ? a->events[i].object : "") : NULL;
    }
    if (held_by_both(c) && !was_both && k != IR_TRANSFER) {
        hand_keys hk[2];
        collect_keys(c, a, hk);
        const ir_keyframe *l = first_key(&hk[0]), *r = first_key(&hk[1]);
        c->hold_width = l && r ? vec3_dist(l->position.p, r->position.p) : 30.0;
        /* the grasp hold ends straight in the carry pose */
        for (int s = 0; s < 2; s++) {
            track_seg *ls = track_last(&c->tracks[s]);
            if (ls) ls->blend_out = 0;
        }
    }
    return 0;
}

/* ================================================================ after all actions */

/* Forearm strokes: per turn the forearm turns out by the amplitude and back
 * (a smooth cosine stroke) about its own bone, so the wrist stays where the
 * IK put it, within the joint's twist range. */
static void apply_twists(synth_ctx *c)
{
    const skeleton *sk = &c->m->skel;
    for (int i = 0; i < c->ntwists; i++) {
        const synth_twist *tw = &c->twists[i];
        const ik_joint *ij = &c->rig.joints[tw->joint];
        int child = -1;
        for (int j = tw->joint + 1; j < sk->njoints && child < 0; j++)
            if (sk->joints[j].parent == tw->joint) child = j;
        if (child < 0 || vec3_len(sk->joints[child].offset) < 1e-9) continue;
        vec3 bone = vec3_norm(sk->joints[child].offset);
        int n = tw->last - tw->first;
        for (int f = tw->first; f <= tw->last && f < c->out.n; f++) {
            double u = (double)(f - tw->first) / n * tw->turns;
            double stroke = 0.5 * (1 - cos(2 * GEOM_PI * u)) * tw->amplitude;
            quat *q = &out_rot(c, f)[tw->joint];
            /* the rig's twist axis is the bone signed by side: the stroke in its coordinate */
            double c0 = ik_joint_coords(&c->rig, tw->joint, *q).x, sign = vec3_dot(bone, ij->axis[0]) < 0 ? -1 : 1;
            stroke = sign * fmin(ij->hi[0] - c0, fmax(ij->lo[0] - c0, sign * stroke));
            *q = quat_normalize(quat_mul(*q, quat_from_axis_angle(bone, stroke)));
        }
    }
}

/* ---------------------------------------------------------------- crouching */

/* The legs keep the feet where they were while the hips go down: per frame
 * the ankles' positions and the feet's global rotations from before. */
typedef struct {
    const synth_ctx *c;
    int first;
    int ankle[2];
    ik_chain legs;
    vec3 *pos;  /* [frames][2] */
    quat *rot;  /* [frames][2] */
} crouch_legs;

static int crouch_targets(void *user, int f, const vec3 *gpos, const quat *grot, ik_chain *chain, ik_target *targets,
                          int *full, diag_sink *d)
{
    (void)gpos, (void)grot, (void)d; /* the targets are the feet's places before the hips went down */
    const crouch_legs *cl = user;
    *chain = cl->legs;
    *full = 1;
    for (int k = 0; k < 2; k++) {
        memset(&targets[k], 0, sizeof targets[k]);
        targets[k].joint = cl->ankle[k];
        targets[k].has_position = 1;
        targets[k].position = cl->pos[(size_t)(f - cl->first) * 2 + k];
        targets[k].has_orientation = 1;
        targets[k].orientation = cl->rot[(size_t)(f - cl->first) * 2 + k];
    }
    return 2;
}

/* How far the hips must go down for the hands to reach what the IK left
 * below them: per hold segment of a hand track still missed by more than
 * COMPOSE_CROUCH_MISS_CM with the target below the hand, the vertical
 * shortfall plus a margin (at most COMPOSE_CROUCH_MAX_CM), ramped in and out
 * over COMPOSE_CROUCH_RAMP_S.  Returns whether any frame needs it. */
static int crouch_depths(synth_ctx *c, double *drop, int *wfirst, int *wlast)
{
    int ramp = frames_of(c, COMPOSE_CROUCH_RAMP_S), any = 0;
    vec3 g[SKEL_MAX_JOINTS];
    *wfirst = c->out.n;
    *wlast = -1;
    for (int side = 0; side < 2; side++) {
        const track *t = &c->tracks[side];
        for (int i = 0; t->joint >= 0 && i < t->nsegs; i++) {
            const track_seg *sg = &t->segs[i];
            if ((sg->kind != TRACK_POINT && sg->kind != TRACK_LINE) || sg->guide) continue;
            double need = 0;
            for (int f = sg->first; f <= sg->last && f < c->out.n; f++) {
                fk_pose(&c->m->skel, out_trans(c, f), out_rot(c, f), g, NULL);
                double u = sg->last > sg->first ? (double)(f - sg->first) / (sg->last - sg->first) : 1.0;
                vec3 want = sg->kind == TRACK_LINE ? vec3_lerp(sg->a, sg->b, ik_blend_weight(u)) : sg->a;
                double miss = vec3_dist(g[t->joint], want), below = g[t->joint].y - want.y;
                if (miss > COMPOSE_CROUCH_MISS_CM && below > 0) need = fmax(need, below + COMPOSE_CROUCH_MARGIN_CM);
            }
            if (need <= 0) continue;
            need = fmin(need, COMPOSE_CROUCH_MAX_CM);
            for (int f = sg->first - ramp; f <= sg->last + ramp; f++) {
                if (f < 0 || f >= c->out.n) continue;
                int dist = f < sg->first ? sg->first - f : f > sg->last ? f - sg->last : 0;
                double w = ik_blend_weight(1.0 - (double)dist / ramp);
                drop[f] = fmax(drop[f], need * w);
                if (drop[f] > 0) {
                    *wfirst = f < *wfirst ? f : *wfirst;
                    *wlast = f > *wlast ? f : *wlast;
                    any = 1;
                }
            }
        }
    }
    return any;
}

/* Low targets the arms cannot reach from the captured bend: the knees bend
 * (hips lowered, the feet kept where they were by leg IK with the joint
 * limits), then the hands are solved again. */
static int crouch(synth_ctx *c, track_set *ts, const ik_options *io)
{
    double *drop = calloc((size_t)c->out.n, sizeof *drop);
    if (!drop) return diag_error(c->d, NULL, 0, 0, "out of memory");
    int first, last;
    if (!crouch_depths(c, drop, &first, &last)) {
        free(drop);
        return 0;
    }
    crouch_legs cl = {c, first, {ir_joint_lookup(&c->m->skel, "LeftFoot"), ir_joint_lookup(&c->m->skel, "RightFoot")},
                      {0}, NULL, NULL};
    static const char *const legs[] = {"UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"};
    diag_sink quiet;
    diag_sink_init(&quiet);
    int ok = cl.ankle[0] >= 0 && cl.ankle[1] >= 0 && !ik_chain_named(&c->rig, legs, 6, &cl.legs, &quiet);
    diag_sink_free(&quiet);
    int n = last - first + 1, rc = 0;
    cl.pos = ok ? malloc((size_t)n * 2 * sizeof *cl.pos) : NULL;
    cl.rot = ok ? malloc((size_t)n * 2 * sizeof *cl.rot) : NULL;
    if (ok && (!cl.pos || !cl.rot)) rc = diag_error(c->d, NULL, 0, 0, "out of memory");
    if (ok && !rc) {
        vec3 g[SKEL_MAX_JOINTS];
        quat gr[SKEL_MAX_JOINTS];
        for (int f = first; f <= last; f++) {
            fk_pose(&c->m->skel, out_trans(c, f), out_rot(c, f), g, gr);
            for (int k = 0; k < 2; k++) {
                cl.pos[(size_t)(f - first) * 2 + k] = g[cl.ankle[k]];
                cl.rot[(size_t)(f - first) * 2 + k] = gr[cl.ankle[k]];
            }
            out_trans(c, f)[c->root].y -= drop[f];
        }
        motion view = {c->out.n, c->nj, c->m->fps, c->out.trans, c->out.rot};
        ik_report rep;
        rc = ik_edit_frames(&c->rig, &view, first, last, crouch_targets, &cl, io, &rep, c->d);
        if (!rc) rc = ik_edit_frames(&c->rig, &view, first, last, track_targets, ts, io, &rep, c->d);
    }
    free(cl.pos);
    free(cl.rot);
    free(drop);
    return rc;
}

int compose_apply(synth_ctx *c)
{
    if (!c->has_rig || c->out.n == 0) return 0;
    track_set ts = {c->tracks, SYNTH_NTRACKS, body_of, c};
    int first, last;
    /* tracks of skeletons without that effector stay empty */
    track_span(&ts, &first, &last);
    if (last >= first && c->o->ik) {
        motion view = {c->out.n, c->nj, c->m->fps, c->out.trans, c->out.rot};
        ik_options io;
        ik_options_default(&io);
        io.max_iterations = COMPOSE_IK_ITERATIONS;
        io.tolerance_cm = COMPOSE_IK_TOLERANCE_CM;
        ik_report rep;
        if (ik_edit_frames(&c->rig, &view, first, last, track_targets, &ts, &io, &rep, c->d)) return -1;
        if (crouch(c, &ts, &io)) return -1;
    }
    apply_twists(c);
    return 0;
}
