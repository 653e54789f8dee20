/* render.h — pictures of a motion for people reviewing a work plan (cairo; the only user of it).
 *
 * One PNG: a header (file, frames, rate), a contact sheet — per sampled frame
 * a side view and a top view of the stick figure (left side blue, right red),
 * the frame number, time and, with a sidecar, the action — and two plots:
 * the top-view paths of the hips and hands (x, z in cm) and the heights of
 * hips, hands and lowest foot point over time, with the sidecar's action spans
 * and constraint targets drawn against them.  Same input, same bytes (fixed
 * font options, no time stamps). */
#ifndef MC_RENDER_H
#define MC_RENDER_H

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"
#include "runtime/synth/sidecar.h"

#define RENDER_MAX_PANELS 60

typedef struct {
    const char *title;  /* shown in the header (usually the file name) */
    int every;          /* frames between panels; 0 = every half second, fewer when panels would exceed the max */
    const sidecar *sc;  /* NULL without one */
} render_options;

/* Renders to a PNG file, atomically.  0 or -1 with one diagnostic. */
int render_png(const char *path, const skeleton *s, const motion *m, const render_options *opt, diag_sink *d);

#endif
