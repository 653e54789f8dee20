/* testmodel.h — the small training manifest and model training shared by the
 * tests that train a model from real capture (test_train, test_synth). */
#ifndef MC_TESTMODEL_H
#define MC_TESTMODEL_H

#include <stddef.h>

#include "runtime/offline/train.h"
#include "runtime/synth/model.h"

/* Absolute data root (MOCAP_DIR) and HDM05 → Bandai map: manifests live in the temporary directory. */
void test_manifest_paths(char *root, size_t rootlen, char *map, size_t maplen);

/* Writes the small manifest: three Bandai-Namco forward walks (action walk) and four HDM05 high right
 * grabs retargeted (action pick), at most 60 samples a primitive, with the given GMM cap and seed;
 * extra_actions (may be NULL) go after the actions, extra_sources (may be NULL) is appended.
 * Returns the line number the extra sources start on. */
int test_write_small_manifest(const char *path, int gmm_kmax, int seed, const char *extra_actions,
                              const char *extra_sources);

/* Trains manifest into model_path with the given worker threads, printing the diagnostics;
 * rep (may be NULL) receives the report. Returns train_model_file's result. */
int test_train_model(const char *manifest, const char *model_path, int threads, train_report *rep);

/* Writes the small manifest (name.train in the temporary directory, seed, extras as for
 * test_write_small_manifest), trains it into name.model there and loads it into *m; *model_file
 * receives its path.  Returns 0 or non-zero with the diagnostics printed (for a group setup). */
int test_small_model(const char *name, int seed, const char *extra_actions, const char *extra_sources, motion_model *m,
                     const char **model_file);

#endif
