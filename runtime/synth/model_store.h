/* model_store.h — motion models on disk: one SQLite file with a versioned schema.
 *
 * Schema (version MODEL_STORE_VERSION; arrays are BLOBs of little-endian IEEE
 * 754 doubles, "vec3" = 3 doubles):
 *   schema_version(version)                       one row
 *   model(fps, root_joint, unit_cm, njoints)      one row
 *   skeleton(joint, name, parent, offset vec3, channels BLOB of skel_channel
 *            bytes, end_site vec3 or NULL)
 *   primitive(prim, name, action, primitive, type 'start'|'standard'|'end',
 *            nframes, ndims, ncoefs, nspatial, ntcoefs, ntemporal, temporal_scale)
 *   mean(prim, part 'spatial'|'temporal', data)   ncoefs*ndims | ntcoefs doubles
 *   basis(prim, part, ncomp, data)                ncomp rows of the same length
 *   label(prim, idx, name, time)                  canonical frame
 *   gmm(prim, component, weight, mean, chol)      chol: d*d row-major lower factor
 *   tree(prim, node, first_child, nchildren, nsamples, center)
 *   graph(from_prim, to_prim)
 *   statistics(prim, nsamples, gmm_k, aic, bic, mean_loglik, loglik_p5, median_step_cm,
 *            median_heading_deg, median_frames, ncontacts, contact_min vec3,
 *            contact_max vec3)
 * Query it with `sqlite3 MODEL 'select name, nspatial from primitive'`.
 *
 * Saving writes a fresh database beside the target (fixed page size, no
 * journal, rows in index order) and renames it over the target once complete,
 * so the same model always gives the same bytes and a failed save leaves no
 * file.  Loading checks the schema version, the database's integrity, every
 * blob's size and then the model (model_validate); any fault is one error
 * naming the file. */
#ifndef MC_MODEL_STORE_H
#define MC_MODEL_STORE_H

#include "runtime/core/diag.h"
#include "runtime/synth/model.h"

#define MODEL_STORE_VERSION 2 /* 2: statistics.loglik_p5 */

int model_save(const char *path, const motion_model *m, diag_sink *d);
/* On failure *m is empty (model_free on it is harmless). */
int model_load(const char *path, motion_model *m, diag_sink *d);

#endif
