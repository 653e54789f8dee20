#include "runtime/synth/motion_eval.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "runtime/core/body.h"
#include "runtime/core/json_out.h"
#include "runtime/core/rng.h"
#include "runtime/synth/ik.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Sorts v in place; nearest-rank quantile q in [0, 1]. */
static double quantile(double *v, int n, double q)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    int k = (int)ceil(q * n) - 1;
    return v[k < 0 ? 0 : k >= n ? n - 1 : k];
}

/* Global positions of every frame in cm: [nframes * njoints], and the
 * lowest foot point of each frame in lowest[nframes]. */
static void positions_cm(const skeleton *s, const motion *m, const body_roles *roles, vec3 *pos, double *lowest)
{
    int nj = s->njoints;
    quat grot[SKEL_MAX_JOINTS];
    int foot_joints[2 * BODY_SIDES], nfoot = 0;
    for (int k = 0; k < BODY_SIDES; k++) {
        if (roles->foot[k] >= 0) foot_joints[nfoot++] = roles->foot[k];
        if (roles->toes[k] >= 0) foot_joints[nfoot++] = roles->toes[k];
    }
    for (int f = 0; f < m->nframes; f++) {
        vec3 *p = pos + (size_t)f * nj;
        fk_frame(s, m, f, p, grot);
        double low = INFINITY;
        for (int i = 0; i < nfoot; i++) {
            int j = foot_joints[i];
            low = fmin(low, fmin(p[j].y, fk_end_site(s, j, p, grot).y) * s->unit_cm);
        }
        lowest[f] = low;
        for (int j = 0; j < nj; j++) p[j] = vec3_scale(p[j], s->unit_cm);
    }
}

static void eval_foot(meval_foot *ft, const vec3 *pos, int nj, int nframes, double fps)
{
    int j = ft->joint;
    ft->lowest_cm = INFINITY;
    for (int f = 0; f < nframes; f++) ft->lowest_cm = fmin(ft->lowest_cm, pos[(size_t)f * nj + j].y);
    double band = ft->lowest_cm + MEVAL_PLANT_BAND_CM, dist = 0;
    ft->planted_pairs = 0;
    for (int f = 0; f + 1 < nframes; f++) {
        vec3 a = pos[(size_t)f * nj + j], b = pos[(size_t)(f + 1) * nj + j];
        if (a.y > band || b.y > band) continue;
        dist += hypot(b.x - a.x, b.z - a.z);
        ft->planted_pairs++;
    }
    ft->slide_cm_s = ft->planted_pairs ? dist * fps / ft->planted_pairs : 0;
}

static void eval_feet(meval_report *r, const skeleton *s, const body_roles *roles, const vec3 *pos)
{
    double sum = 0;
    int nankles = 0;
    for (int k = 0; k < BODY_SIDES; k++)
        for (int toe = 0; toe < 2; toe++) {
            int j = toe ? roles->toes[k] : roles->foot[k];
            if (j < 0) continue;
            meval_foot *ft = &r->feet[r->nfeet++];
            ft->joint = j;
            ft->is_toe = toe;
            snprintf(ft->name, sizeof ft->name, "%s", s->joints[j].name);
            eval_foot(ft, pos, s->njoints, r->nframes, r->fps);
            if (!toe) sum += ft->slide_cm_s, nankles++;
        }
    r->slide_cm_s = nankles ? sum / nankles : NAN;
}

static int eval_ground(meval_report *r, const double *lowest)
{
    int n = r->nframes;
    double *flt = malloc((size_t)n * sizeof *flt);
    if (!flt) return -1;
    r->lowest_cm = INFINITY;
    r->max_penetration_cm = 0;
    for (int f = 0; f < n; f++) {
        r->lowest_cm = fmin(r->lowest_cm, lowest[f]);
        r->max_penetration_cm = fmax(r->max_penetration_cm, -lowest[f]);
        flt[f] = fmax(0, lowest[f]);
    }
    r->median_float_cm = isfinite(r->lowest_cm) ? quantile(flt, n, 0.5) : NAN;
    if (!isfinite(r->lowest_cm)) r->max_penetration_cm = NAN; /* no foot joints */
    free(flt);
    return 0;
}

/* Accelerations by second differences; interior frame f is stored at f - 1 of the scratch arrays. */
static int eval_acc(meval_report *r, const skeleton *s, const vec3 *pos)
{
    int nj = s->njoints, n = r->nframes, na = n - 2;
    if (na < 1) return 0;
    double fps2 = r->fps * r->fps;
    double *acc = malloc((size_t)na * nj * sizeof *acc);
    double *col = malloc((size_t)na * sizeof *col);
    r->frame_acc = calloc((size_t)n, sizeof *r->frame_acc);
    r->acc = calloc((size_t)nj, sizeof *r->acc);
    if (!acc || !col || !r->frame_acc || !r->acc) {
        free(acc), free(col);
        return -1;
    }
    double *frame_acc = r->frame_acc + 1; /* interior frames 1 .. n-2 */
    r->njoints_acc = nj;
    for (int i = 0; i < na; i++) {
        const vec3 *p0 = pos + (size_t)i * nj, *p1 = p0 + nj, *p2 = p1 + nj;
        frame_acc[i] = 0;
        for (int j = 0; j < nj; j++) {
            vec3 a = vec3_add(vec3_sub(p2[j], vec3_scale(p1[j], 2)), p0[j]);
            acc[(size_t)i * nj + j] = vec3_len(a) * fps2;
            frame_acc[i] = fmax(frame_acc[i], acc[(size_t)i * nj + j]);
        }
    }
    for (int j = 0; j < nj; j++) {
        meval_joint_acc *ja = &r->acc[j];
        snprintf(ja->name, sizeof ja->name, "%s", s->joints[j].name);
        ja->max_frame = 1;
        for (int i = 0; i < na; i++) {
            col[i] = acc[(size_t)i * nj + j];
            if (col[i] > ja->max_cm_s2) ja->max_cm_s2 = col[i], ja->max_frame = i + 1;
        }
        ja->p99_cm_s2 = quantile(col, na, 0.99);
    }
    r->frame_acc_max = 0;
    for (int i = 0; i < na; i++)
        if (frame_acc[i] > r->frame_acc_max) r->frame_acc_max = frame_acc[i], r->max_acc_frame = i + 1;
    memcpy(col, frame_acc, (size_t)na * sizeof *col);
    r->frame_acc_median = quantile(col, na, 0.5);
    for (int i = 0; i < na; i++) col[i] = fabs(frame_acc[i] - r->frame_acc_median);
    r->frame_acc_sigma = fmax(1.4826 * quantile(col, na, 0.5), MEVAL_SPIKE_SIGMA_FLOOR);
    r->spike_threshold = r->frame_acc_median + MEVAL_SPIKE_MADS * r->frame_acc_sigma;
    for (int i = 0; i < na; i++)
        if (frame_acc[i] > r->spike_threshold) {
            if (r->nspikes < MEVAL_MAX_SPIKES_LISTED) r->spikes[r->nspikes] = i + 1;
            r->nspikes++;
        }
    free(acc), free(col);
    return 0;
}

/* The joins between consecutive primitives, in frame order of the sidecar. */
static int eval_seams(meval_report *r, const sidecar *sc)
{
    size_t total = 0;
    for (size_t i = 0; i < sc->nactions; i++) total += sc->actions[i].nprims;
    r->seams = calloc(total ? total : 1, sizeof *r->seams);
    if (!r->seams) return -1;
    r->max_seam_deviations = NAN;
    int first = 1;
    for (size_t i = 0; i < sc->nactions; i++)
        for (size_t k = 0; k < sc->actions[i].nprims; k++, first = 0) {
            int f = sc->actions[i].prims[k].first;
            if (first || !r->njoints_acc || f < 0 || f >= r->nframes) continue;
            meval_seam *sm = &r->seams[r->nseams++];
            sm->frame = f;
            sm->model_cm_s2 = sm->vs_model = NAN;
            for (int g = f - 1; g <= f + 1; g++)
                if (g >= 0 && g < r->nframes) sm->acc_cm_s2 = fmax(sm->acc_cm_s2, r->frame_acc[g]);
            sm->deviations = (sm->acc_cm_s2 - r->frame_acc_median) / r->frame_acc_sigma;
            if (isnan(r->max_seam_deviations) || sm->deviations > r->max_seam_deviations)
                r->max_seam_deviations = sm->deviations;
        }
    return 0;
}

/* The largest frame acceleration (cm/s^2) of a model primitive's decoded
 * samples, or NAN when it cannot be decoded. */
static double model_prim_acc(const motion_model *m, model_decoder *dec, int prim, motion *buf, vec3 *pos)
{
    const model_primitive *p = &m->prims[prim];
    int dim = model_latent_dim(p);
    const gmm *g = &p->density;
    double *x = malloc((size_t)dim * sizeof *x), best = NAN, fps2 = m->fps * m->fps;
    if (!x) return NAN;
    rng rg;
    rng_seed_stream(&rg, 1, (uint64_t)prim);
    int nj = m->skel.njoints;
    for (int k = 0; k < g->k + MEVAL_MODEL_SAMPLES; k++) {
        int comp;
        if (k < g->k) memcpy(x, g->means + (size_t)k * dim, (size_t)dim * sizeof *x);
        else gmm_sample_typical(g, &rg, x, &comp);
        int n = model_decode_nframes(dec, prim, x);
        if (n < 3 || n > buf->nframes || model_decode(dec, prim, x, buf, 0, NULL) != n) continue;
        fk_range(&m->skel, buf, 0, n, pos);
        for (int f = 1; f + 1 < n; f++)
            for (int j = 0; j < nj; j++) {
                const vec3 *a = pos + (size_t)(f - 1) * nj;
                vec3 acc = vec3_add(vec3_sub(a[2 * nj + j], vec3_scale(a[nj + j], 2)), a[j]);
                double v = vec3_len(acc) * fps2;
                if (!(v <= best)) best = v;
            }
    }
    free(x);
    return best;
}

int meval_model_seams(meval_report *r, const motion_model *m, const char *model_file, const skeleton *s,
                      const sidecar *sc, diag_sink *d)
{
    if (s->njoints != m->skel.njoints)
        return diag_error(d, model_file, 0, 0, "the model's skeleton has %d joints, the motion's %d", m->skel.njoints,
                          s->njoints);
    int maxn = 2;
    for (int i = 0; i < m->nprims; i++) {
        int n = (int)ceil((m->prims[i].nframes - 1) * MODEL_WARP_MAX_RATE) + 2;
        if (n > maxn) maxn = n;
    }
    model_decoder *dec = model_decoder_create(m, d);
    double *ref = malloc((size_t)(m->nprims ? m->nprims : 1) * sizeof *ref);
    vec3 *pos = malloc((size_t)maxn * m->skel.njoints * sizeof *pos);
    motion buf;
    int ok = dec && ref && pos && !motion_init(&buf, maxn, m->skel.njoints, m->fps);
    if (!ok) {
        model_decoder_destroy(dec);
        free(ref);
        free(pos);
        return diag_error(d, model_file, 0, 0, "out of memory");
    }
    for (int i = 0; i < m->nprims; i++) ref[i] = -1; /* not measured yet */
    /* each join: the primitive before it and the one it starts */
    r->has_model = 1;
    r->seams_above_model = 0;
    r->max_vs_model = NAN;
    int seam = 0;
    const char *prev = NULL;
    for (size_t i = 0; i < sc->nactions; i++)
        for (size_t k = 0; k < sc->actions[i].nprims; k++) {
            const sidecar_prim *sp = &sc->actions[i].prims[k];
            const char *names[2] = {prev, sp->origin == SIDECAR_CAPTURED ? sp->name : NULL};
            int is_seam = i > 0 || k > 0;
            prev = names[1];
            if (!is_seam || seam >= r->nseams || r->seams[seam].frame != sp->first) continue;
            meval_seam *sm = &r->seams[seam++];
            sm->model_cm_s2 = NAN;
            for (int e = 0; e < 2; e++) {
                int pi = names[e] ? model_find(m, names[e]) : -1;
                if (pi < 0) continue;
                if (ref[pi] < 0) ref[pi] = model_prim_acc(m, dec, pi, &buf, pos);
                if (isfinite(ref[pi]) && !(ref[pi] <= sm->model_cm_s2)) sm->model_cm_s2 = ref[pi];
            }
            sm->vs_model = isfinite(sm->model_cm_s2) && sm->model_cm_s2 > 0 ? sm->acc_cm_s2 / sm->model_cm_s2 : NAN;
            if (isfinite(sm->vs_model)) {
                r->seams_above_model += sm->vs_model > 1;
                if (!(sm->vs_model <= r->max_vs_model)) r->max_vs_model = sm->vs_model;
            }
        }
    motion_free(&buf);
    model_decoder_destroy(dec);
    free(ref);
    free(pos);
    return 0;
}

static int eval_sidecar(meval_report *r, const char *file, const skeleton *s, const vec3 *pos, const sidecar *sc,
                        diag_sink *d)
{
    if (sc->nframes != r->nframes)
        return diag_error(d, file, 0, 0, "sidecar is for %d frames, the motion has %d", sc->nframes, r->nframes);
    r->actions = calloc(sc->nactions ? sc->nactions : 1, sizeof *r->actions);
    if (!r->actions) return diag_error(d, file, 0, 0, "out of memory");
    r->nactions = sc->nactions;
    for (size_t i = 0; i < sc->nactions; i++) {
        const sidecar_action *sa = &sc->actions[i];
        meval_action *ea = &r->actions[i];
        ea->src = sa;
        if (sa->first < 0 || sa->last < sa->first || sa->last >= r->nframes)
            return diag_error(d, file, 0, 0, "sidecar action %zu: frames [%d, %d] outside the motion's %d", i,
                              sa->first, sa->last, r->nframes);
        ea->duration_s = (sa->last - sa->first + 1) / r->fps;
        ea->constraints = calloc(sa->nconstraints ? sa->nconstraints : 1, sizeof *ea->constraints);
        if (!ea->constraints) return diag_error(d, file, 0, 0, "out of memory");
        for (size_t k = 0; k < sa->nconstraints; k++) {
            const sidecar_constraint *c = &sa->constraints[k];
            meval_constraint *ec = &ea->constraints[k];
            ec->src = c;
            ec->joint = skel_find(s, c->joint);
            if (ec->joint < 0)
                return diag_error(d, file, 0, 0, "sidecar action %zu constraint %d: joint '%s' not in the skeleton",
                                  i, c->index, c->joint);
            if (c->frame < 0 || c->frame >= r->nframes)
                return diag_error(d, file, 0, 0, "sidecar action %zu constraint %d: frame %d outside the motion", i,
                                  c->index, c->frame);
            ec->achieved = pos[(size_t)c->frame * s->njoints + ec->joint];
            double e2 = 0;
            for (int axis = 0; axis < 3; axis++)
                if (c->mask & (1u << axis)) {
                    double e = vec3_get(ec->achieved, axis) - vec3_get(c->target, axis);
                    e2 += e * e;
                }
            ec->error_cm = sqrt(e2);
            r->max_constraint_error_cm = fmax(r->max_constraint_error_cm, ec->error_cm);
        }
    }
    if (eval_seams(r, sc)) return diag_error(d, file, 0, 0, "out of memory");
    return 0;
}

int meval_run(const char *file, const skeleton *s, const motion *m, const sidecar *sc, meval_report *r,
              diag_sink *d)
{
    memset(r, 0, sizeof *r);
    r->max_seam_deviations = NAN;
    if (m->nframes <= 0) return diag_error(d, file, 0, 0, "motion has no frames");
    r->nframes = m->nframes;
    r->fps = m->fps;
    body_roles roles;
    body_find_roles(s, &roles);
    vec3 *pos = malloc((size_t)m->nframes * s->njoints * sizeof *pos);
    double *lowest = malloc((size_t)m->nframes * sizeof *lowest);
    int rc = 0;
    if (!pos || !lowest) rc = diag_error(d, file, 0, 0, "out of memory");
    if (rc == 0) {
        positions_cm(s, m, &roles, pos, lowest);
        eval_feet(r, s, &roles, pos);
        if (eval_ground(r, lowest) || eval_acc(r, s, pos)) rc = diag_error(d, file, 0, 0, "out of memory");
    }
    if (rc == 0 && sc) rc = eval_sidecar(r, file, s, pos, sc, d);
    free(pos);
    free(lowest);
    if (rc) meval_free(r);
    return rc;
}

int meval_limits(meval_report *r, const skeleton *s, const motion *m, const char *ref_file, const skeleton *ref_s,
                 const motion *ref_m, diag_sink *d)
{
    if (ref_m->nframes < 1) return diag_error(d, ref_file, 0, 0, "reference motion has no frames");
    vec3 ref_trans[SKEL_MAX_JOINTS];
    quat ref_rot[SKEL_MAX_JOINTS];
    for (int j = 0; j < s->njoints; j++) {
        int k = skel_find(ref_s, s->joints[j].name);
        if (k < 0) return diag_error(d, ref_file, 0, 0, "reference pose lacks joint '%s'", s->joints[j].name);
        ref_trans[j] = motion_trans(ref_m, 0)[k];
        ref_rot[j] = motion_rot(ref_m, 0)[k];
    }
    ik_rig rig;
    diag_sink rig_d; /* ik's own message has no file: re-issued with the reference's name */
    diag_sink_init(&rig_d);
    if (ik_rig_init(&rig, s, ref_trans, ref_rot, &rig_d)) {
        int rc = diag_error(d, ref_file, 0, 0, "joint limits: %s", rig_d.count ? rig_d.items[0].message : "ik failed");
        diag_sink_free(&rig_d);
        return rc;
    }
    diag_sink_free(&rig_d);
    int checked[SKEL_MAX_JOINTS], n = 0;
    for (int j = 0; j < s->njoints; j++)
        if (rig.joints[j].limited) checked[n++] = j;
    free(r->limits);
    r->limits = calloc(n ? (size_t)n : 1, sizeof *r->limits);
    if (!r->limits) {
        ik_rig_free(&rig);
        return diag_error(d, ref_file, 0, 0, "out of memory");
    }
    r->has_limits = 1;
    r->nlimits = n;
    r->limit_frames = 0;
    for (int i = 0; i < n; i++) snprintf(r->limits[i].name, sizeof r->limits[i].name, "%s", s->joints[checked[i]].name);
    for (int f = 0; f < m->nframes; f++) {
        int any = 0;
        for (int i = 0; i < n; i++) {
            int j = checked[i];
            vec3 c = ik_joint_coords(&rig, j, motion_rot(m, f)[j]);
            meval_limit *lim = &r->limits[i];
            double worst = 0;
            int axis = 0;
            for (int k = 0; k < 3; k++) {
                double v = vec3_get(c, k);
                double excess = fmax(rig.joints[j].lo[k] - v, v - rig.joints[j].hi[k]) / GEOM_DEG;
                if (excess > worst) worst = excess, axis = k;
            }
            if (worst <= MEVAL_LIMIT_TOL_DEG) continue;
            any = 1;
            lim->frames++;
            if (worst > lim->worst_deg) lim->worst_deg = worst, lim->worst_frame = f, lim->worst_axis = axis;
        }
        r->limit_frames += any;
    }
    ik_rig_free(&rig);
    return 0;
}

int meval_model_limits(meval_report *r, const motion_model *model, const char *model_file, const skeleton *s,
                       const motion *m, diag_sink *d)
{
    motion stand;
    if (motion_init(&stand, 1, model->skel.njoints, model->fps)) return diag_error(d, model_file, 0, 0, "out of memory");
    model_decoder *dec = model_decoder_create(model, d);
    int rc = dec ? 0 : -1;
    if (!rc && model_standing_pose(model, dec, motion_trans(&stand, 0), motion_rot(&stand, 0)))
        rc = diag_error(d, model_file, 0, 0, "the model has no start primitive to take a standing pose from");
    if (!rc) rc = meval_limits(r, s, m, model_file, &model->skel, &stand, d);
    model_decoder_destroy(dec);
    motion_free(&stand);
    return rc;
}

void meval_free(meval_report *r)
{
    free(r->seams);
    free(r->frame_acc);
    free(r->limits);
    for (size_t i = 0; i < r->nactions; i++) free(r->actions[i].constraints);
    free(r->actions);
    free(r->acc);
    memset(r, 0, sizeof *r);
}

int meval_timing_spans(const sidecar *sc, mdiff_span **spans, int *n)
{
    size_t total = 0;
    for (size_t i = 0; i < sc->nactions; i++) total += 1 + sc->actions[i].nlabels + sc->actions[i].nevents;
    *n = 0;
    *spans = calloc(total ? total : 1, sizeof **spans);
    if (!*spans) return -1;
    for (size_t i = 0; i < sc->nactions; i++) {
        const sidecar_action *a = &sc->actions[i];
        char action[SKEL_NAME_MAX];
        snprintf(action, sizeof action, "#%d %s", a->index, ir_action_name(a->kind));
        mdiff_span *sp = &(*spans)[(*n)++];
        if (a->hand == IR_HAND_NONE) snprintf(sp->name, sizeof sp->name, "%s", action);
        else snprintf(sp->name, sizeof sp->name, "%s %s", action, ir_hand_name(a->hand));
        sp->first = a->first, sp->last = a->last;
        for (size_t k = 0; k < a->nlabels; k++) {
            sp = &(*spans)[(*n)++];
            snprintf(sp->name, sizeof sp->name, "%s: %s", action, a->labels[k].label);
            sp->first = sp->last = a->labels[k].frame;
        }
        for (size_t k = 0; k < a->nevents; k++) {
            sp = &(*spans)[(*n)++];
            snprintf(sp->name, sizeof sp->name, "%s: %s %s", action, ir_event_name(a->events[k].kind),
                     a->events[k].joint);
            sp->first = sp->last = a->events[k].frame;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- text */

void meval_print_text(FILE *out, const meval_report *r)
{
    fprintf(out, "frames:    %d at %g fps (%.3f s)\n", r->nframes, r->fps, r->nframes / r->fps);
    fprintf(out, "foot slide (mean horizontal speed while within %g cm of the joint's lowest height):\n",
            MEVAL_PLANT_BAND_CM);
    for (int i = 0; i < r->nfeet; i++)
        fprintf(out, "  %-16s %8.3f cm/s over %4d frame pairs (lowest %.2f cm)\n", r->feet[i].name,
                r->feet[i].slide_cm_s, r->feet[i].planted_pairs, r->feet[i].lowest_cm);
    fprintf(out, "  slide (feet mean) %7.3f cm/s\n", r->slide_cm_s);
    fprintf(out, "ground (lowest foot point vs y=0): lowest %.2f cm, max penetration %.2f cm, median float %.2f cm\n",
            r->lowest_cm, r->max_penetration_cm, r->median_float_cm);
    if (r->njoints_acc) {
        fprintf(out, "acceleration (cm/s^2): frame max %.0f at frame %d, median %.0f; spike threshold %.0f; "
                     "%d spike frame(s)",
                r->frame_acc_max, r->max_acc_frame, r->frame_acc_median, r->spike_threshold, r->nspikes);
        for (int i = 0; i < r->nspikes && i < MEVAL_MAX_SPIKES_LISTED; i++) fprintf(out, "%s%d", i ? " " : ": ", r->spikes[i]);
        fprintf(out, "\n  %-24s %12s %12s %8s\n", "joint", "max", "p99", "at frame");
        for (int j = 0; j < r->njoints_acc; j++)
            fprintf(out, "  %-24s %12.0f %12.0f %8d\n", r->acc[j].name, r->acc[j].max_cm_s2, r->acc[j].p99_cm_s2,
                    r->acc[j].max_frame);
    } else fprintf(out, "acceleration: needs 3 frames\n");
    if (r->has_limits) {
        static const char *axis_names[] = {"twist", "flex", "side"};
        fprintf(out, "joint limits: %d of %d frames beyond a limit (by more than %g deg)\n", r->limit_frames,
                r->nframes, MEVAL_LIMIT_TOL_DEG);
        for (int i = 0; i < r->nlimits; i++)
            if (r->limits[i].frames)
                fprintf(out, "  %-24s %5d frames, worst %.1f deg %s at frame %d\n", r->limits[i].name,
                        r->limits[i].frames, r->limits[i].worst_deg, axis_names[r->limits[i].worst_axis],
                        r->limits[i].worst_frame);
    }
    for (size_t i = 0; i < r->nactions; i++) {
        const meval_action *a = &r->actions[i];
        fprintf(out, "action %d %s (%s): frames %d-%d, %.3f s\n", a->src->index, ir_action_name(a->src->kind),
                ir_hand_name(a->src->hand), a->src->first, a->src->last, a->duration_s);
        for (size_t k = 0; k < a->src->nconstraints; k++) {
            const meval_constraint *c = &a->constraints[k];
            fprintf(out, "  constraint %d %s %s%s%s at frame %d: error %.3f cm (sidecar says %.3f)\n", c->src->index,
                    c->src->kind == IR_KEYFRAME ? "keyframe" : "trajectory", c->src->joint,
                    c->src->label[0] ? " " : "", c->src->label, c->src->frame, c->error_cm, c->src->error_cm);
        }
    }
    if (r->nactions) fprintf(out, "max constraint error: %.3f cm\n", r->max_constraint_error_cm);
    if (r->nseams) {
        fprintf(out, "seams (frame acceleration at primitive joins, deviations from the clip's median; spike at %g):",
                MEVAL_SPIKE_MADS);
        for (int i = 0; i < r->nseams; i++)
            fprintf(out, "%s%d: %.0f cm/s^2 (%.1f)", i ? ", " : " ", r->seams[i].frame, r->seams[i].acc_cm_s2,
                    r->seams[i].deviations);
        fprintf(out, "\n");
    }
    if (r->has_model) {
        fprintf(out, "seams against the model's own accelerations (the adjoining primitives decoded): %d of %d above",
                r->seams_above_model, r->nseams);
        if (isfinite(r->max_vs_model)) fprintf(out, "; worst %.2f x the model's", r->max_vs_model);
        const char *sep = ": frames ";
        for (int i = 0; i < r->nseams; i++)
            if (r->seams[i].vs_model > 1) {
                fprintf(out, "%s%d (%.2f x)", sep, r->seams[i].frame, r->seams[i].vs_model);
                sep = ", ";
            }
        fprintf(out, "\n");
    }
}

/* ---------------------------------------------------------------- JSON */

static void json_num_member(FILE *out, const char *indent, const char *key, double v, int comma)
{
    fputs(indent, out);
    jout_key(out, key);
    jout_number(out, v);
    fputs(comma ? ",\n" : "\n", out);
}

void meval_print_json(FILE *out, const meval_report *r)
{
    fprintf(out, "{\n  \"frames\": %d,\n", r->nframes);
    json_num_member(out, "  ", "fps", r->fps, 1);
    json_num_member(out, "  ", "plant_band_cm", MEVAL_PLANT_BAND_CM, 1);
    fputs("  \"feet\": [", out);
    for (int i = 0; i < r->nfeet; i++) {
        const meval_foot *ft = &r->feet[i];
        fputs(i ? ",\n    {\"joint\": " : "\n    {\"joint\": ", out);
        jout_string(out, ft->name);
        fprintf(out, ", \"toe\": %s, \"slide_cm_s\": ", ft->is_toe ? "true" : "false");
        jout_number(out, ft->slide_cm_s);
        fprintf(out, ", \"planted_pairs\": %d, \"lowest_cm\": ", ft->planted_pairs);
        jout_number(out, ft->lowest_cm);
        fputs("}", out);
    }
    fputs(r->nfeet ? "\n  ],\n" : "],\n", out);
    json_num_member(out, "  ", "slide_cm_s", r->slide_cm_s, 1);
    fputs("  \"ground\": {", out);
    jout_key(out, "lowest_cm");
    jout_number(out, r->lowest_cm);
    fputs(", ", out);
    jout_key(out, "max_penetration_cm");
    jout_number(out, r->max_penetration_cm);
    fputs(", ", out);
    jout_key(out, "median_float_cm");
    jout_number(out, r->median_float_cm);
    fputs("},\n  \"acceleration\": {\n", out);
    json_num_member(out, "    ", "frame_max_cm_s2", r->njoints_acc ? r->frame_acc_max : NAN, 1);
    fprintf(out, "    \"frame_max_at\": %d,\n", r->njoints_acc ? r->max_acc_frame : -1);
    json_num_member(out, "    ", "frame_median_cm_s2", r->njoints_acc ? r->frame_acc_median : NAN, 1);
    json_num_member(out, "    ", "spike_threshold_cm_s2", r->njoints_acc ? r->spike_threshold : NAN, 1);
    fprintf(out, "    \"spike_count\": %d,\n    \"spikes\": [", r->nspikes);
    for (int i = 0; i < r->nspikes && i < MEVAL_MAX_SPIKES_LISTED; i++) fprintf(out, "%s%d", i ? ", " : "", r->spikes[i]);
    fputs("],\n    \"joints\": [", out);
    for (int j = 0; j < r->njoints_acc; j++) {
        fputs(j ? ",\n      {\"joint\": " : "\n      {\"joint\": ", out);
        jout_string(out, r->acc[j].name);
        fputs(", \"max_cm_s2\": ", out);
        jout_number(out, r->acc[j].max_cm_s2);
        fputs(", \"p99_cm_s2\": ", out);
        jout_number(out, r->acc[j].p99_cm_s2);
        fprintf(out, ", \"max_frame\": %d}", r->acc[j].max_frame);
    }
    fputs(r->njoints_acc ? "\n    ]\n  },\n" : "]\n  },\n", out);
    fputs("  \"limits\": ", out);
    if (r->has_limits) {
        fprintf(out, "{\"frames\": %d, \"tol_deg\": ", r->limit_frames);
        jout_number(out, MEVAL_LIMIT_TOL_DEG);
        fputs(", \"joints\": [", out);
        for (int i = 0; i < r->nlimits; i++) {
            const meval_limit *l = &r->limits[i];
            fputs(i ? ",\n    {\"joint\": " : "\n    {\"joint\": ", out);
            jout_string(out, l->name);
            fprintf(out, ", \"frames\": %d, \"worst_deg\": ", l->frames);
            jout_number(out, l->worst_deg);
            fprintf(out, ", \"worst_frame\": %d, \"worst_axis\": \"%s\"}", l->worst_frame,
                    l->worst_axis == 0 ? "twist" : l->worst_axis == 1 ? "flex" : "side");
        }
        fputs(r->nlimits ? "\n  ]},\n" : "]},\n", out);
    } else fputs("null,\n", out);
    fputs("  \"actions\": [", out);
    for (size_t i = 0; i < r->nactions; i++) {
        const meval_action *a = &r->actions[i];
        fprintf(out, "%s\n    {\"index\": %d, \"action\": ", i ? "," : "", a->src->index);
        jout_string(out, ir_action_name(a->src->kind));
        fputs(", \"hand\": ", out);
        jout_string(out, ir_hand_name(a->src->hand));
        fprintf(out, ", \"frames\": [%d, %d], \"duration_s\": ", a->src->first, a->src->last);
        jout_number(out, a->duration_s);
        fputs(", \"constraints\": [", out);
        for (size_t k = 0; k < a->src->nconstraints; k++) {
            const meval_constraint *c = &a->constraints[k];
            fprintf(out, "%s\n      {\"index\": %d, \"type\": \"%s\", \"joint\": ", k ? "," : "", c->src->index,
                    c->src->kind == IR_KEYFRAME ? "keyframe" : "trajectory");
            jout_string(out, c->src->joint);
            fprintf(out, ", \"frame\": %d, \"error_cm\": ", c->src->frame);
            jout_number(out, c->error_cm);
            fputs(", \"sidecar_error_cm\": ", out);
            jout_number(out, c->src->error_cm);
            fputs("}", out);
        }
        fputs(a->src->nconstraints ? "\n    ]}" : "]}", out);
    }
    fputs(r->nactions ? "\n  ],\n" : "],\n", out);
    json_num_member(out, "  ", "max_constraint_error_cm", r->nactions ? r->max_constraint_error_cm : NAN, 1);
    fputs("  \"seams\": [", out);
    for (int i = 0; i < r->nseams; i++) {
        fprintf(out, "%s{\"frame\": %d, \"acc_cm_s2\": ", i ? ", " : "", r->seams[i].frame);
        jout_number(out, r->seams[i].acc_cm_s2);
        fputs(", \"deviations\": ", out);
        jout_number(out, r->seams[i].deviations);
        if (r->has_model) {
            fputs(", \"model_cm_s2\": ", out);
            jout_number(out, r->seams[i].model_cm_s2);
            fputs(", \"vs_model\": ", out);
            jout_number(out, r->seams[i].vs_model);
        }
        fputs("}", out);
    }
    fputs("],\n", out);
    if (r->has_model) {
        fprintf(out, "  \"seams_above_model\": %d,\n", r->seams_above_model);
        json_num_member(out, "  ", "max_seam_vs_model", r->max_vs_model, 1);
    }
    json_num_member(out, "  ", "max_seam_deviations", r->max_seam_deviations, 0);
    fputs("}\n", out);
}
