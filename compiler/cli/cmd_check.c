/* motionc check / compile — the compiler front end on a plan and its scene.
 *
 * check parses and resolves (fast, for editors and CI).  compile runs the
 * pipeline up to the stage --emit names and writes that stage's output; each
 * stage is one entry of emit_modes, so a later stage (synthesis to BVH) is one
 * more entry built on front_end(). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "compiler/lower.h"
#include "compiler/sema.h"
#include "grammar/grammar.h"
#include "kb/kb.h"
#include "runtime/core/fileio.h"
#include "runtime/synth/ir.h"

static const char check_usage[] =
    "usage: motionc check PLAN.wi --scene SCENE.db\n"
    "Parses the plan and resolves it against the scene: every error, warning and\n"
    "note on stderr as file:line:col.  Exit 0 ok, 1 errors in the input, 2 usage.\n";

static const char compile_usage[] =
    "usage: motionc compile PLAN.wi --emit=MODE [--scene SCENE.db] [-o OUT]\n"
    "Compiles the plan up to the stage MODE names and writes it to OUT (default: stdout):\n"
    "  --emit=tokens  the plan's tokens, one per line\n"
    "  --emit=ast     the syntax tree\n"
    "  --emit=ir      the elementary-action IR as JSON (needs --scene)\n"
    "Exit 0 ok, 1 errors in the input, 2 usage.\n";

typedef struct {
    const char *plan_path, *scene_path, *out_path;
    diag_sink d;
} job;

/* Parse, resolve, lower: the IR of the plan, or -1 (errors in d). */
static int front_end(job *j, ir_plan *ir)
{
    ast_plan *ast = NULL;
    kb *k = NULL;
    sema_plan sp = {0};
    int rc = grammar_parse_file(j->plan_path, &j->d, &ast);
    if (!ast) rc = -1;
    if (kb_open(&k, j->scene_path, &j->d)) rc = -1;
    if (ast && k) {
        sema_options opt = sema_options_default();
        /* resolve even after syntax errors: every well-formed instruction is checked */
        opt.incomplete = rc != 0;
        if (sema_analyze(ast, k, &opt, &sp, &j->d)) rc = -1;
        if (ir && rc == 0 && lower_plan(&sp, ast, ir, &j->d)) rc = -1;
    }
    sema_plan_free(&sp);
    kb_close(k);
    ast_plan_free(ast);
    return rc;
}

static int emit_tokens(job *j)
{
    char *text;
    size_t len;
    if (file_read_all(j->plan_path, GRAMMAR_MAX_SOURCE, &text, &len, &j->d)) return -1;
    atomic_file af;
    int rc = atomic_open(&af, j->out_path, &j->d);
    if (rc == 0) {
        rc = grammar_dump_tokens(j->plan_path, text, len, af.fp, &j->d);
        rc = rc == 0 ? atomic_commit(&af, &j->d) : (atomic_abort(&af), -1);
    }
    free(text);
    return rc;
}

static int emit_ast(job *j)
{
    ast_plan *ast = NULL;
    int rc = grammar_parse_file(j->plan_path, &j->d, &ast);
    atomic_file af;
    if (rc == 0 && ast && atomic_open(&af, j->out_path, &j->d) == 0) {
        ast_dump(ast, af.fp);
        rc = atomic_commit(&af, &j->d);
    } else {
        rc = -1;
    }
    ast_plan_free(ast);
    return rc;
}

static int emit_ir(job *j)
{
    ir_plan ir = {0}; /* lower_plan initialises it */
    int rc = front_end(j, &ir);
    if (rc == 0) rc = ir_write_file(&ir, j->out_path, &j->d);
    ir_free(&ir);
    return rc;
}

static const struct {
    const char *name;
    int needs_scene;
    int (*run)(job *j);
} emit_modes[] = {
    {"tokens", 0, emit_tokens},
    {"ast", 0, emit_ast},
    {"ir", 1, emit_ir},
};

/* Shared option parsing; *mode is set only for compile (mode != NULL). */
static int parse_args(int argc, char **argv, const char *usage, job *j, int *mode)
{
    memset(j, 0, sizeof *j);
    j->out_path = "-";
    if (mode) *mode = -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--scene") == 0 && i + 1 < argc) {
            j->scene_path = argv[++i];
        } else if (mode && strcmp(a, "-o") == 0 && i + 1 < argc) {
            j->out_path = argv[++i];
        } else if (mode && strncmp(a, "--emit=", 7) == 0) {
            *mode = -1;
            for (size_t m = 0; m < sizeof emit_modes / sizeof emit_modes[0]; m++)
                if (strcmp(a + 7, emit_modes[m].name) == 0) *mode = (int)m;
            if (*mode < 0) return cli_usage_error(usage, "unknown --emit mode '%s'", a + 7);
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error(usage, "unknown option '%s'", a);
        } else if (!j->plan_path) {
            j->plan_path = a;
        } else {
            return cli_usage_error(usage, "more than one plan file");
        }
    }
    if (!j->plan_path) return cli_usage_error(usage, "no plan file");
    if (mode && *mode < 0) return cli_usage_error(usage, "no --emit=MODE");
    if ((!mode || emit_modes[*mode].needs_scene) && !j->scene_path)
        return cli_usage_error(usage, "no scene database (--scene SCENE.db)");
    return CLI_OK;
}

int cmd_check(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(check_usage, stdout);
        return CLI_OK;
    }
    job j;
    int rc = parse_args(argc, argv, check_usage, &j, NULL);
    if (rc != CLI_OK) return rc;
    diag_sink_init(&j.d);
    front_end(&j, NULL);
    rc = cli_report(&j.d);
    diag_sink_free(&j.d);
    return rc;
}

int cmd_compile(int argc, char **argv)
{
    if (cli_wants_help(argc, argv)) {
        fputs(compile_usage, stdout);
        return CLI_OK;
    }
    job j;
    int mode;
    int rc = parse_args(argc, argv, compile_usage, &j, &mode);
    if (rc != CLI_OK) return rc;
    diag_sink_init(&j.d);
    emit_modes[mode].run(&j);
    rc = cli_report(&j.d);
    diag_sink_free(&j.d);
    return rc;
}
