#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/core/asf.h"
#include "runtime/core/bvh.h"

int cli_report(const diag_sink *s)
{
    diag_print(s, stderr);
    return s->errors ? CLI_INPUT_ERROR : CLI_OK;
}

int cli_wants_help(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) return 1;
    return 0;
}

int cli_usage_error(const char *usage, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("motionc: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputs("\n", stderr);
    va_end(ap);
    fputs(usage, stderr);
    return CLI_USAGE;
}

int cli_load_motion(const char *path, const char *asf_path, double amc_fps, skeleton *skel, motion *mot,
                    diag_sink *d)
{
    /* outputs stay zeroed on failure, so callers can free unconditionally */
    memset(skel, 0, sizeof *skel);
    memset(mot, 0, sizeof *mot);
    if (!asf_path) return bvh_read_file(path, skel, mot, d);
    asf_skeleton asf;
    if (asf_read_file(asf_path, 0, &asf, d)) return -1;
    int rc = amc_read_file(path, &asf, amc_fps > 0 ? amc_fps : 120.0, mot, d);
    if (rc == 0) rc = skel_copy(skel, &asf.skel) ? diag_error(d, path, 0, 0, "out of memory") : 0;
    if (rc) {
        motion_free(mot);
        skel_free(skel);
    }
    asf_free(&asf);
    return rc;
}
