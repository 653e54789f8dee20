/* bvh.h — BVH reader and writer.
 *
 * The reader takes any channel count (0..6) and order per joint, tabs/CRLF/extra
 * white space, a UTF-8 byte-order mark and scientific notation; malformed input
 * yields one diagnostic "file:line:col: error: ..." and -1, never a crash, with
 * memory bounded by the limits below (the frame count is checked against the
 * bytes that follow before anything is allocated).  The writer is
 * deterministic (same motion, same bytes) and round-trips what the reader
 * reads. */
#ifndef MC_BVH_H
#define MC_BVH_H

#include <stddef.h>
#include <stdio.h>

#include "runtime/core/diag.h"
#include "runtime/core/skeleton.h"

#define BVH_MAX_FILE_BYTES ((size_t)1 << 30) /* 1 GiB */
#define BVH_MAX_FRAMES 10000000
/* frames x joints; 56 bytes each, so at most ~1.9 GB of motion */
#define BVH_MAX_SAMPLES ((size_t)1 << 25)
/* Decimal places the writer prints (values are rounded exactly, as printf %.6f). */
#define BVH_WRITE_DECIMALS 6

/* Parses a BVH text held in memory (need not be NUL-terminated); name is used
 * in diagnostics.  Joints keep file order (parents first, joint 0 the root).
 * Per frame, a joint's local translation is its OFFSET with the components it
 * has position channels for replaced by the channel values; its rotation is
 * the product of its rotation channels in file order (quat_from_euler with the
 * joint's order).  Each frame is one line.  unit_cm is set to 1 (BVH has no
 * unit; callers that know better override it) and fps to 1 / frame time.
 * On failure *s and *m are left empty (zeroed, safe to free). */
int bvh_parse(const char *name, const char *text, size_t len, skeleton *s, motion *m, diag_sink *d);
int bvh_read_file(const char *path, skeleton *s, motion *m, diag_sink *d);

/* Writes BVH text.  Joints are written depth first (children in index order),
 * which is the reader's order for skeletons that came from BVH.  Rotation
 * channels use each joint's channel order.  The first frame's Euler angles are
 * quat_to_euler's (middle angle within +-90, as exporters write them); after
 * that, of the equivalent triples (each angle +-360, and (a+180, 180-b, c+180))
 * each frame takes the one closest to the previous frame's, so curves stay
 * continuous.  Numbers get BVH_WRITE_DECIMALS decimals.  Joints without
 * channels are written with three rotation channels (ZXY) — all BVH readers
 * require them; translations of joints without position channels are their
 * OFFSET.  Returns -1 on invalid input (m->njoints != s->njoints, several roots,
 * non-finite values, names the reader would not read back) or a write error;
 * bvh_write_file says which. */
int bvh_write(FILE *out, const skeleton *s, const motion *m);
/* Atomic: the file appears whole or not at all ("-" writes to stdout). */
int bvh_write_file(const char *path, const skeleton *s, const motion *m, diag_sink *d);

#endif
