#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "compiler/cli/cli.h"
#include "runtime/core/asf.h"
#include "runtime/core/bvh.h"

int cli_report(const diag_sink *s)
{
    diag_print(s, stderr);
    return s->errors ? CLI_INPUT_ERROR : CLI_OK;
}

int cli_print_help(int argc, char **argv, const char *usage)
{
    for (int i = 1; i < argc; i++)
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            fputs(usage, stdout);
            return 1;
        }
    return 0;
}

static const cli_option *find_option(const cli_option *options, int n, const char *arg, const char **inline_value)
{
    *inline_value = NULL;
    for (int k = 0; k < n; k++) {
        size_t len = strlen(options[k].name);
        if (strncmp(arg, options[k].name, len) != 0) continue;
        if (arg[len] == 0) return &options[k];
        if (arg[len] == '=' && options[k].kind != CLI_FLAG) {
            *inline_value = arg + len + 1;
            return &options[k];
        }
    }
    return NULL;
}

static int set_option_value(const cli_option *o, const char *text)
{
    char *end;
    switch (o->kind) {
    case CLI_STRING:
        *(const char **)o->value = text;
        return 0;
    case CLI_INT: {
        errno = 0;
        long v = strtol(text, &end, 10);
        if (end == text || *end || errno || v < o->min || v > o->max) return -1;
        *(long *)o->value = v;
        return 0;
    }
    case CLI_NUMBER: {
        double v = strtod(text, &end);
        if (end == text || *end || !isfinite(v) || v < o->min || v > o->max) return -1;
        *(double *)o->value = v;
        return 0;
    }
    case CLI_FLAG:
        break;
    }
    return -1;
}

int cli_parse_args(int argc, char **argv, const char *usage, const cli_option *options, int noptions,
                   const char **positional, int max_positional, int *npositional, int *status)
{
    *npositional = 0;
    *status = CLI_OK;
    if (cli_print_help(argc, argv, usage)) return -1;
    *status = CLI_USAGE;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i], *value;
        const cli_option *o = arg[0] == '-' && arg[1] ? find_option(options, noptions, arg, &value) : NULL;
        if (!o && arg[0] == '-' && arg[1]) {
            cli_usage_error(usage, "unknown option '%s'", arg);
            return -1;
        }
        if (!o) {
            if (*npositional == max_positional) {
                cli_usage_error(usage, "unexpected argument '%s'", arg);
                return -1;
            }
            positional[(*npositional)++] = arg;
            continue;
        }
        if (o->kind == CLI_FLAG) {
            *(int *)o->value = 1;
            continue;
        }
        if (!value) {
            if (i + 1 == argc) {
                cli_usage_error(usage, "%s needs a value", o->name);
                return -1;
            }
            value = argv[++i];
        }
        if (set_option_value(o, value)) {
            if (o->kind == CLI_STRING)
                cli_usage_error(usage, "bad value '%s' for %s", value, o->name);
            else
                cli_usage_error(usage, "bad value '%s' for %s (a number from %g to %g)", value, o->name, o->min,
                                o->max);
            return -1;
        }
    }
    *status = CLI_OK;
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

char *cli_sidecar_path(const char *bvh_path)
{
    size_t n = strlen(bvh_path);
    char *p = malloc(n + 6);
    if (!p) return NULL;
    memcpy(p, bvh_path, n + 1);
    if (n > 4 && strcmp(bvh_path + n - 4, ".bvh") == 0) p[n - 4] = 0;
    strcat(p, ".json");
    return p;
}

int cli_write_motion(const char *bvh_path, const char *sidecar_path, const skeleton *s, const motion *m,
                     const sidecar *sc, diag_sink *d)
{
    if (bvh_write_file(bvh_path, s, m, d)) return -1;
    if (sidecar_write_file(sc, sidecar_path, d) == 0) return 0;
    if (strcmp(bvh_path, "-") != 0) unlink(bvh_path);
    return -1;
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

int cli_load_motion_sidecar(const char *path, const char *sidecar_path, skeleton *skel, motion *mot, sidecar *sc,
                            diag_sink *d)
{
    memset(sc, 0, sizeof *sc); /* sidecar_read_file initialises it; zeroed is safe to free */
    if (cli_load_motion(path, NULL, 0, skel, mot, d)) return -1;
    if (!sidecar_path || sidecar_read_file(sidecar_path, sc, d) == 0) return 0;
    sidecar_free(sc);
    motion_free(mot);
    skel_free(skel);
    return -1;
}
