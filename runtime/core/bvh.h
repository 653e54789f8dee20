/* bvh.h — BVH reader and writer.
 *
 * The reader takes any channel count and order per joint, tabs/CRLF/extra
 * white space and scientific notation; malformed input yields one diagnostic
 * "file:line:col: error: ..." and -1, never a crash, with memory bounded by
 * the limits below.  The writer is deterministic (same motion, same bytes) and
 * round-trips what the reader reads. */
#ifndef MC_BVH_H
#define MC_BVH_H

#include <stddef.h>
#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

#define BVH_MAX_FILE_BYTES ((size_t)1 << 30) /* 1 GiB */
#define BVH_MAX_FRAMES 10000000

/* Parses a BVH text held in memory; name is used in diagnostics. */
int bvh_parse(const char *name, const char *text, size_t len, skeleton *s, motion *m, diag_sink *d);
int bvh_read_file(const char *path, skeleton *s, motion *m, diag_sink *d);

/* Writes BVH text.  Rotation channels use each joint's channel order; Euler
 * angles are unwrapped frame to frame so curves stay continuous.  Joints
 * without channels are written with three rotation channels (ZXY) — all BVH
 * readers require them. */
int bvh_write(FILE *out, const skeleton *s, const motion *m);
/* Atomic: the file appears whole or not at all. */
int bvh_write_file(const char *path, const skeleton *s, const motion *m, diag_sink *d);

#endif
