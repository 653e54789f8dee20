/* motionc info — what a motion file holds: joints, frames, rate, size. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/cli/cli.h"

static const char usage[] =
    "usage: motionc info FILE.bvh [--joints]\n"
    "       motionc info FILE.amc --asf SKELETON.asf [--in-fps N] [--joints]\n"
    "Prints joints, frames, frame rate, duration, figure height and bounding box (cm).\n"
    "  --asf FILE   the ASF skeleton of an AMC motion\n"
    "  --in-fps N   AMC capture rate (default 120)\n"
    "  --joints     also list the joint hierarchy with channels\n";

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void print_joints(const skeleton *s)
{
    static const char *chan_names[] = {"Xpos", "Ypos", "Zpos", "Xrot", "Yrot", "Zrot"};
    int depth[SKEL_MAX_JOINTS];
    for (int j = 0; j < s->njoints; j++) {
        const skel_joint *jt = &s->joints[j];
        depth[j] = jt->parent < 0 ? 0 : depth[jt->parent] + 1;
        printf("  %*s%s  offset (%.3f %.3f %.3f)", 2 * depth[j], "", jt->name, jt->offset.x, jt->offset.y,
               jt->offset.z);
        if (jt->nchannels) {
            printf("  channels");
            for (int c = 0; c < jt->nchannels; c++) printf(" %s", chan_names[jt->channels[c]]);
        }
        printf("%s\n", jt->has_end_site ? "  +end site" : "");
    }
}

/* Figure height: the median over frames of the vertical extent of all joints
 * and end sites, robust to a T-pose frame or a crouch. */
static void print_extent(const skeleton *s, const motion *m)
{
    int nj = s->njoints;
    vec3 *p = malloc((size_t)nj * sizeof *p);
    quat *g = malloc((size_t)nj * sizeof *g);
    double *heights = malloc((size_t)(m->nframes ? m->nframes : 1) * sizeof *heights);
    if (!p || !g || !heights) {
        fprintf(stderr, "motionc: out of memory\n");
        free(p), free(g), free(heights);
        return;
    }
    vec3 lo = vec3_make(INFINITY, INFINITY, INFINITY), hi = vec3_scale(lo, -1);
    for (int f = 0; f < m->nframes; f++) {
        fk_frame(s, m, f, p, g);
        double ylo = INFINITY, yhi = -INFINITY;
        for (int j = 0; j < nj; j++) {
            vec3 pts[2] = {p[j], fk_end_site(s, j, p, g)};
            for (int k = 0; k < 2; k++) {
                lo = vec3_make(fmin(lo.x, pts[k].x), fmin(lo.y, pts[k].y), fmin(lo.z, pts[k].z));
                hi = vec3_make(fmax(hi.x, pts[k].x), fmax(hi.y, pts[k].y), fmax(hi.z, pts[k].z));
                ylo = fmin(ylo, pts[k].y);
                yhi = fmax(yhi, pts[k].y);
            }
        }
        heights[f] = yhi - ylo;
    }
    double u = s->unit_cm;
    if (m->nframes) {
        qsort(heights, (size_t)m->nframes, sizeof *heights, cmp_double);
        printf("height:    %.1f cm (median vertical extent over frames)\n", heights[m->nframes / 2] * u);
        printf("bbox:      min (%.1f %.1f %.1f) max (%.1f %.1f %.1f) cm\n", lo.x * u, lo.y * u, lo.z * u,
               hi.x * u, hi.y * u, hi.z * u);
    }
    free(p);
    free(g);
    free(heights);
}

int cmd_info(int argc, char **argv)
{
    const char *asf = NULL, *file;
    double fps = 0;
    int joints = 0, nfiles, status;
    const cli_option options[] = {
        {"--asf", CLI_STRING, &asf, 0, 0},
        {"--in-fps", CLI_NUMBER, &fps, 1e-3, 1e4},
        {"--joints", CLI_FLAG, &joints, 0, 0},
    };
    if (cli_parse_args(argc, argv, usage, options, 3, &file, 1, &nfiles, &status)) return status;
    if (!nfiles) return cli_usage_error(usage, "no input file");

    diag_sink d;
    diag_sink_init(&d);
    skeleton s;
    motion m;
    if (cli_load_motion(file, asf, fps, &s, &m, &d)) {
        int rc = cli_report(&d);
        diag_sink_free(&d);
        return rc;
    }
    printf("file:      %s\n", file);
    printf("format:    %s\n", asf ? "ASF/AMC" : "BVH");
    printf("joints:    %d (%d channels per frame)\n", s.njoints, skel_channel_count(&s));
    printf("frames:    %d\n", m.nframes);
    printf("fps:       %g\n", m.fps);
    printf("duration:  %.3f s\n", m.nframes / m.fps);
    printf("units:     %g cm per unit\n", s.unit_cm);
    print_extent(&s, &m);
    if (joints) print_joints(&s);
    motion_free(&m);
    skel_free(&s);
    diag_sink_free(&d);
    return CLI_OK;
}
