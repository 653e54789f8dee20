#include "tests/support/testmodel.h"

#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "runtime/synth/model_store.h"
#include "tests/support/testutil.h"

#define BANDAI "bandai-namco-research-motiondataset/dataset-2/"

void test_manifest_paths(char *root, size_t rootlen, char *map, size_t maplen)
{
    char cwd[PATH_MAX];
    if (!getcwd(cwd, sizeof cwd)) fail_msg("getcwd failed");
    snprintf(map, maplen, "%s/examples/models/hdm05_to_bandai.map", cwd);
    const char *mocap = test_mocap_dir();
    if (mocap[0] == '/') snprintf(root, rootlen, "%s", mocap);
    else snprintf(root, rootlen, "%s/%s", cwd, mocap);
}

int test_write_small_manifest(const char *path, int gmm_kmax, int seed, const char *extra_actions,
                              const char *extra_sources)
{
    char root[PATH_MAX + 64], map[PATH_MAX + 64];
    test_manifest_paths(root, sizeof root, map, sizeof map);
    const char *extra = extra_sources ? extra_sources : "";
    char text[16384];
    int n = snprintf(text, sizeof text,
                     "# small manifest for tests\n"
                     "data_root %s\n"
                     "target " BANDAI "dataset-2_walk_normal_001.bvh\n"
                     "max_samples 60\nmin_samples 3\ngmm_kmax %d\nseed %d\n"
                     "action walk walk\n"
                     "action pick reach\n"
                     "%s"
                     "source walks\n"
                     "  format bvh\n"
                     "  files " BANDAI "dataset-2_walk_normal_00[1-3].bvh\n"
                     "  action walk\n"
                     "source grabs\n"
                     "  format amc\n"
                     "  files hdm05/grabHighR/HDM_bd_grabHighR_00[1-4]_120.amc\n"
                     "  asf hdm05/asf/HDM_{2}.asf\n"
                     "  fps 120\n"
                     "  map %s\n"
                     "  action pick\n"
                     "%s",
                     root, gmm_kmax, seed, extra_actions ? extra_actions : "", map, extra);
    if (n < 0 || (size_t)n >= sizeof text) fail_msg("manifest for %s does not fit", path);
    test_write_file(path, text);
    int line = 1;
    for (const char *c = text; c < text + (size_t)n - strlen(extra); c++) line += *c == '\n';
    return line;
}

int test_train_model(const char *manifest, const char *model_path, int threads, train_report *rep)
{
    diag_sink d;
    diag_sink_init(&d);
    train_options o = {NULL, NULL, threads};
    int rc = train_model_file(manifest, NULL, model_path, &o, rep, &d);
    diag_print(&d, stderr);
    diag_sink_free(&d);
    return rc;
}

int test_small_model(const char *name, int seed, const char *extra_actions, const char *extra_sources, motion_model *m,
                     const char **model_file)
{
    char file[256];
    snprintf(file, sizeof file, "%s.train", name);
    const char *mf = test_tmp_path(file);
    test_write_small_manifest(mf, 2, seed, extra_actions, extra_sources);
    snprintf(file, sizeof file, "%s.model", name);
    *model_file = test_tmp_path(file);
    int rc = test_train_model(mf, *model_file, 2, NULL);
    diag_sink d;
    diag_sink_init(&d);
    if (!rc) rc = model_load(*model_file, m, &d);
    diag_print(&d, stderr);
    diag_sink_free(&d);
    return rc;
}
