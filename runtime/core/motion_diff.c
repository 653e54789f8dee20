#include "runtime/core/motion_diff.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "runtime/core/json_out.h"

int mdiff_parse_length(const char *text, double *cm)
{
    static const struct {
        const char *unit;
        double cm;
    } units[] = {{"", 1.0}, {"cm", 1.0}, {"mm", 0.1}, {"m", 100.0}};
    char *end;
    double v = strtod(text, &end);
    if (end == text || !isfinite(v) || v < 0) return -1;
    while (*end == ' ') end++;
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strcasecmp(end, units[i].unit) == 0) {
            *cm = v * units[i].cm;
            return 0;
        }
    return -1;
}

/* map[j] = index in sb of sa's joint j; -1 with a diagnostic naming the first mismatch. */
static int match_joints(const char *name_a, const skeleton *sa, const char *name_b, const skeleton *sb, int *map,
                        diag_sink *d)
{
    for (int j = 0; j < sa->njoints; j++) {
        map[j] = skel_find(sb, sa->joints[j].name);
        if (map[j] < 0)
            return diag_error(d, name_b, 0, 0, "skeletons differ: joint '%s' of %s is missing", sa->joints[j].name,
                              name_a);
    }
    for (int j = 0; j < sb->njoints; j++)
        if (skel_find(sa, sb->joints[j].name) < 0)
            return diag_error(d, name_a, 0, 0, "skeletons differ: joint '%s' of %s is missing", sb->joints[j].name,
                              name_b);
    if (sa->njoints != sb->njoints)
        return diag_error(d, name_b, 0, 0, "skeletons differ: %d joints in %s, %d here (repeated names)", sa->njoints,
                          name_a, sb->njoints);
    return 0;
}

/* Distance of joint j of a (and its End Site when both have one) to joint k of b, in cm. */
static double joint_error(const skeleton *sa, const vec3 *pa, const quat *ga, int j, const skeleton *sb,
                          const vec3 *pb, const quat *gb, int k)
{
    double e = vec3_dist(vec3_scale(pa[j], sa->unit_cm), vec3_scale(pb[k], sb->unit_cm));
    if (sa->joints[j].has_end_site && sb->joints[k].has_end_site) {
        vec3 ea = vec3_scale(fk_end_site(sa, j, pa, ga), sa->unit_cm);
        vec3 eb = vec3_scale(fk_end_site(sb, k, pb, gb), sb->unit_cm);
        e = fmax(e, vec3_dist(ea, eb));
    }
    return e;
}

int mdiff_compare(const char *name_a, const skeleton *sa, const motion *ma, const char *name_b, const skeleton *sb,
                  const motion *mb, double tol_cm, mdiff_result *r, diag_sink *d)
{
    memset(r, 0, sizeof *r);
    int map[SKEL_MAX_JOINTS];
    if (match_joints(name_a, sa, name_b, sb, map, d)) return -1;
    if (ma->nframes <= 0) return diag_error(d, name_a, 0, 0, "motion has no frames");
    if (mb->nframes <= 0) return diag_error(d, name_b, 0, 0, "motion has no frames");

    int nj = sa->njoints;
    r->joints = calloc((size_t)nj, sizeof *r->joints);
    if (!r->joints) return diag_error(d, name_a, 0, 0, "out of memory");
    r->njoints = nj;
    r->tol_cm = tol_cm;
    r->frames_a = ma->nframes;
    r->frames_b = mb->nframes;
    r->frames_compared = ma->nframes < mb->nframes ? ma->nframes : mb->nframes;
    r->fps_a = ma->fps;
    r->fps_b = mb->fps;
    r->frames_differ = ma->nframes != mb->nframes || fabs(ma->fps - mb->fps) > 1e-9 * fabs(ma->fps);
    r->first_frame = r->first_joint = -1;
    for (int j = 0; j < nj; j++) snprintf(r->joints[j].name, sizeof r->joints[j].name, "%s", sa->joints[j].name);

    vec3 pa[SKEL_MAX_JOINTS], pb[SKEL_MAX_JOINTS];
    quat ga[SKEL_MAX_JOINTS], gb[SKEL_MAX_JOINTS];
    double total = 0;
    for (int f = 0; f < r->frames_compared; f++) {
        fk_frame(sa, ma, f, pa, ga);
        fk_frame(sb, mb, f, pb, gb);
        for (int j = 0; j < nj; j++) {
            double e = joint_error(sa, pa, ga, j, sb, pb, gb, map[j]);
            mdiff_joint *jr = &r->joints[j];
            jr->mean_cm += e;
            total += e;
            if (e > jr->max_cm || f == 0) jr->max_cm = e, jr->max_frame = f;
            if (e > r->max_cm || (f == 0 && j == 0)) r->max_cm = e, r->max_joint = j, r->max_frame = f;
            if (e > tol_cm && r->first_frame < 0) r->first_frame = f, r->first_joint = j;
        }
    }
    for (int j = 0; j < nj; j++) r->joints[j].mean_cm /= r->frames_compared;
    r->mean_cm = total / ((double)r->frames_compared * nj);
    r->differs = r->frames_differ || r->first_frame >= 0;
    return 0;
}

int mdiff_compare_timing(mdiff_result *r, const mdiff_span *a, int na, const mdiff_span *b, int nb, int frame_tol)
{
    int n = na > nb ? na : nb;
    free(r->spans);
    r->spans = calloc(n ? (size_t)n : 1, sizeof *r->spans);
    if (!r->spans) return -1;
    r->has_timing = 1;
    r->nspans = n;
    r->frame_tol = frame_tol;
    r->timing_differs = 0;
    for (int i = 0; i < n; i++) {
        mdiff_span_diff *sd = &r->spans[i];
        sd->present_a = i < na, sd->present_b = i < nb;
        if (sd->present_a) sd->a = a[i];
        if (sd->present_b) sd->b = b[i];
        sd->differs = !sd->present_a || !sd->present_b || strcmp(sd->a.name, sd->b.name) != 0 ||
                      abs(sd->a.first - sd->b.first) > frame_tol || abs(sd->a.last - sd->b.last) > frame_tol;
        r->timing_differs |= sd->differs;
    }
    r->differs |= r->timing_differs;
    return 0;
}

void mdiff_free(mdiff_result *r)
{
    free(r->spans);
    free(r->joints);
    memset(r, 0, sizeof *r);
}

void mdiff_print_text(FILE *out, const mdiff_result *r)
{
    fprintf(out, "frames:    %d vs %d (%d compared)", r->frames_a, r->frames_b, r->frames_compared);
    fprintf(out, "%s\n", r->frames_a != r->frames_b ? "  DIFFERENT frame counts" : "");
    fprintf(out, "fps:       %g vs %g%s\n", r->fps_a, r->fps_b,
            fabs(r->fps_a - r->fps_b) > 1e-9 * fabs(r->fps_a) ? "  DIFFERENT frame rates" : "");
    fprintf(out, "tolerance: %g cm\n", r->tol_cm);
    fprintf(out, "max error: %.3f cm (%s, frame %d)\n", r->max_cm, r->joints[r->max_joint].name, r->max_frame);
    fprintf(out, "mean error: %.3f cm\n", r->mean_cm);
    if (r->first_frame >= 0)
        fprintf(out, "first over tolerance: frame %d, joint %s\n", r->first_frame, r->joints[r->first_joint].name);
    else fprintf(out, "first over tolerance: none\n");
    fprintf(out, "%-24s %10s %10s %8s\n", "joint", "max cm", "mean cm", "at frame");
    for (int j = 0; j < r->njoints; j++)
        fprintf(out, "%-24s %10.3f %10.3f %8d\n", r->joints[j].name, r->joints[j].max_cm, r->joints[j].mean_cm,
                r->joints[j].max_frame);
    if (r->has_timing) {
        fprintf(out, "timing (%d actions and labels, boundaries may move %d frames): %s\n", r->nspans, r->frame_tol,
                r->timing_differs ? "DIFFERENT" : "same");
        for (int i = 0; i < r->nspans; i++) {
            const mdiff_span_diff *sd = &r->spans[i];
            if (!sd->differs) continue;
            if (!sd->present_a || !sd->present_b)
                fprintf(out, "  %-32s only in %s: frames %d-%d\n", sd->present_a ? sd->a.name : sd->b.name,
                        sd->present_a ? "A" : "B", sd->present_a ? sd->a.first : sd->b.first,
                        sd->present_a ? sd->a.last : sd->b.last);
            else if (strcmp(sd->a.name, sd->b.name) != 0)
                fprintf(out, "  %-32s vs %s\n", sd->a.name, sd->b.name);
            else if (sd->a.first == sd->a.last && sd->b.first == sd->b.last)
                fprintf(out, "  %-32s frame %d vs %d (%+d)\n", sd->a.name, sd->a.first, sd->b.first,
                        sd->b.first - sd->a.first);
            else
                fprintf(out, "  %-32s frames %d-%d vs %d-%d (start %+d, end %+d)\n", sd->a.name, sd->a.first,
                        sd->a.last, sd->b.first, sd->b.last, sd->b.first - sd->a.first, sd->b.last - sd->a.last);
        }
    }
    fprintf(out, "result: %s\n", r->differs ? "DIFFERENT" : "same within tolerance");
}

void mdiff_print_json(FILE *out, const mdiff_result *r)
{
    fputs("{\n  ", out);
    jout_key(out, "same");
    fputs(r->differs ? "false" : "true", out);
    fputs(",\n  ", out);
    jout_key(out, "tolerance_cm");
    jout_number(out, r->tol_cm);
    fprintf(out, ",\n  \"frames\": [%d, %d],\n  \"frames_compared\": %d,\n  \"fps\": [", r->frames_a, r->frames_b,
            r->frames_compared);
    jout_number(out, r->fps_a);
    fputs(", ", out);
    jout_number(out, r->fps_b);
    fprintf(out, "],\n  \"frames_differ\": %s,\n  \"max_cm\": ", r->frames_differ ? "true" : "false");
    jout_number(out, r->max_cm);
    fputs(",\n  \"max_joint\": ", out);
    jout_string(out, r->joints[r->max_joint].name);
    fprintf(out, ",\n  \"max_frame\": %d,\n  \"mean_cm\": ", r->max_frame);
    jout_number(out, r->mean_cm);
    fputs(",\n  \"first_over\": ", out);
    if (r->first_frame >= 0) {
        fprintf(out, "{\"frame\": %d, \"joint\": ", r->first_frame);
        jout_string(out, r->joints[r->first_joint].name);
        fputs("}", out);
    } else fputs("null", out);
    fputs(",\n  \"joints\": [", out);
    for (int j = 0; j < r->njoints; j++) {
        fputs(j ? ",\n    {\"name\": " : "\n    {\"name\": ", out);
        jout_string(out, r->joints[j].name);
        fputs(", \"max_cm\": ", out);
        jout_number(out, r->joints[j].max_cm);
        fputs(", \"mean_cm\": ", out);
        jout_number(out, r->joints[j].mean_cm);
        fprintf(out, ", \"max_frame\": %d}", r->joints[j].max_frame);
    }
    fputs("\n  ],\n  \"timing\": ", out);
    if (!r->has_timing) {
        fputs("null\n}\n", out);
        return;
    }
    fprintf(out, "{\"same\": %s, \"frame_tol\": %d, \"spans\": [", r->timing_differs ? "false" : "true",
            r->frame_tol);
    for (int i = 0; i < r->nspans; i++) {
        const mdiff_span_diff *sd = &r->spans[i];
        fputs(i ? ",\n    {" : "\n    {", out);
        for (int k = 0; k < 2; k++) {
            int present = k ? sd->present_b : sd->present_a;
            const mdiff_span *sp = k ? &sd->b : &sd->a;
            fputs(k ? ", \"b\": " : "\"a\": ", out);
            if (!present) {
                fputs("null", out);
                continue;
            }
            fputs("{\"name\": ", out);
            jout_string(out, sp->name);
            fprintf(out, ", \"frames\": [%d, %d]}", sp->first, sp->last);
        }
        fprintf(out, ", \"same\": %s}", sd->differs ? "false" : "true");
    }
    fputs(r->nspans ? "\n  ]}\n}\n" : "]}\n}\n", out);
}
