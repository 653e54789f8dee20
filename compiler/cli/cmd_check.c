/* motionc check / compile — the compiler on plans and their scene.
 *
 * check parses and resolves (fast, for editors and CI).  compile runs the
 * pipeline up to the stage --emit names (by default all of it: synthesis to a
 * BVH and its sidecar) and writes that stage's output; each stage is one entry
 * of emit_modes, built on front_end().  Several plans (or --out-dir) make a
 * batch: one worker process per plan (batch.h), outputs named after the plans,
 * a summary at the end. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "compiler/cli/batch.h"
#include "compiler/cli/cli.h"
#include "compiler/lower.h"
#include "compiler/sema.h"
#include "grammar/grammar.h"
#include "kb/kb.h"
#include "runtime/core/fileio.h"
#include "runtime/synth/ir.h"
#include "runtime/synth/model_store.h"
#include "runtime/synth/sidecar.h"
#include "runtime/synth/synth.h"

static const char check_usage[] =
    "usage: motionc check PLAN.wi --scene SCENE.db\n"
    "Parses the plan and resolves it against the scene: every error, warning and\n"
    "note on stderr as file:line:col.  Exit 0 ok, 1 errors in the input, 2 usage.\n";

static const char compile_usage[] =
    "usage: motionc compile PLAN.wi --scene SCENE.db [--model MODEL] [--seed N] -o OUT.bvh\n"
    "       motionc compile PLAN.wi... --scene SCENE.db [--model MODEL] [--seed N] --out-dir DIR [-j N]\n"
    "       motionc compile PLAN.wi --emit=MODE [--scene SCENE.db] [-o OUT]\n"
    "Compiles plans to motion: front end, IR, synthesis on the model; writes OUT.bvh and its\n"
    "sidecar OUT.json (frames and source line of every instruction's action).\n"
    "  --model MODEL  the motion model (default: $MOTIONC_MODEL; one of them is required)\n"
    "  --seed N       synthesis seed, 0 .. 2^31-1 (default 1): same plan, scene, model, seed: same bytes\n"
    "  --out-dir DIR  batch: DIR/NAME.bvh and DIR/NAME.json per plan NAME.wi (DIR is created)\n"
    "  -j N           batch: N plans at a time, each in its own process (default 1); a failed\n"
    "                 plan does not stop the others; a summary ends the run on stdout\n"
    "  --emit=MODE    stop early and write that stage to OUT (default: stdout; in a batch\n"
    "                 DIR/NAME.tokens, .ast, .ir.json):\n"
    "                   tokens  the plan's tokens, one per line\n"
    "                   ast     the syntax tree\n"
    "                   ir      the elementary-action IR as JSON (needs --scene)\n"
    "                   bvh     the motion (the default)\n"
    "Outputs appear whole or not at all, also on Ctrl-C.\n"
    "Exit 0 ok, 1 errors in the input (in a batch: any plan failed), 2 usage.\n";

/* What every plan of a run shares. */
typedef struct {
    const char *scene_path, *model_path;
    motion_model model; /* loaded once, for the stages that synthesise */
    synth_options synth;
} compile_env;

typedef struct {
    const char *plan_path, *out_path;
    const compile_env *env;
    diag_sink *d;
} job;

/* Parse, resolve, lower: the IR of the plan, or -1 (errors in d). */
static int front_end(job *j, ir_plan *ir)
{
    ast_plan *ast = NULL;
    kb *k = NULL;
    sema_plan sp = {0};
    int rc = grammar_parse_file(j->plan_path, j->d, &ast);
    if (!ast) rc = -1;
    if (kb_open(&k, j->env->scene_path, j->d)) rc = -1;
    if (ast && k) {
        sema_options opt = sema_options_default();
        /* resolve even after syntax errors: every well-formed instruction is checked */
        opt.incomplete = rc != 0;
        if (sema_analyze(ast, k, &opt, &sp, j->d)) rc = -1;
        if (ir && rc == 0 && lower_plan(&sp, ast, ir, j->d)) rc = -1;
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
    if (file_read_all(j->plan_path, GRAMMAR_MAX_SOURCE, &text, &len, j->d)) return -1;
    atomic_file af;
    int rc = atomic_open(&af, j->out_path, j->d);
    if (rc == 0) {
        rc = grammar_dump_tokens(j->plan_path, text, len, af.fp, j->d);
        rc = rc == 0 ? atomic_commit(&af, j->d) : (atomic_abort(&af), -1);
    }
    free(text);
    return rc;
}

static int emit_ast(job *j)
{
    ast_plan *ast = NULL;
    int rc = grammar_parse_file(j->plan_path, j->d, &ast);
    atomic_file af;
    if (rc == 0 && ast && atomic_open(&af, j->out_path, j->d) == 0) {
        ast_dump(ast, af.fp);
        rc = atomic_commit(&af, j->d);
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
    if (rc == 0) rc = ir_write_file(&ir, j->out_path, j->d);
    ir_free(&ir);
    return rc;
}

/* A note on each instruction whose motion was partly composed (what the
 * capture lacked), saying what was captured and what was built. */
static void note_compositions(const sidecar *sc, diag_sink *d)
{
    for (size_t i = 0; i < sc->nactions; i++) {
        const sidecar_action *a = &sc->actions[i];
        if (a->composition)
            diag_add(d, DIAG_NOTE, a->source_file, a->source_line, a->source_col, "%s: %s", ir_action_name(a->kind),
                     a->composition);
    }
}

/* The motion and, beside it, its sidecar (OUT.bvh -> OUT.json). */
static int emit_bvh(job *j)
{
    ir_plan ir = {0}; /* lower_plan initialises it */
    int rc = front_end(j, &ir);
    char *side = rc == 0 ? cli_sidecar_path(j->out_path) : NULL;
    if (rc == 0 && !side) rc = diag_error(j->d, NULL, 0, 0, "out of memory");
    if (rc == 0) {
        motion mo;
        sidecar sc;
        rc = synth_plan(&j->env->model, j->env->model_path, &ir, &j->env->synth, &mo, &sc, NULL, j->d);
        if (rc == 0) {
            note_compositions(&sc, j->d);
            rc = cli_write_motion(j->out_path, side, &j->env->model.skel, &mo, &sc, j->d);
            motion_free(&mo);
            sidecar_free(&sc);
        }
    }
    free(side);
    ir_free(&ir);
    return rc;
}

/* The first entry is the default: the whole pipeline. */
static const struct {
    const char *name;
    int needs_scene, needs_model;
    const char *ext; /* batch output name: NAME + ext */
    int sidecar;     /* also writes NAME.json */
    int (*run)(job *j);
} emit_modes[] = {
    {"bvh", 1, 1, ".bvh", 1, emit_bvh},
    {"tokens", 0, 0, ".tokens", 0, emit_tokens},
    {"ast", 0, 0, ".ast", 0, emit_ast},
    {"ir", 1, 0, ".ir.json", 0, emit_ir},
};

typedef struct {
    const char **plans;
    size_t nplans;
    const char *out_path, *out_dir;
    int mode;     /* compile's stage; -1 for check */
    int parallel; /* -j; 0 = not given */
} options;

/* Shared option parsing (after --help): compile's options only when compile
 * is set.  On CLI_OK o->plans is malloc'd and env is filled except for the model. */
static int parse_args(int argc, char **argv, const char *usage, int compile, options *o, compile_env *env)
{
    memset(o, 0, sizeof *o);
    memset(env, 0, sizeof *env);
    synth_options_default(&env->synth);
    o->mode = compile ? 0 : -1;
    o->plans = malloc((size_t)argc * sizeof *o->plans);
    if (!o->plans) return cli_usage_error(usage, "out of memory");
    const char *emit = NULL;
    long seed = (long)env->synth.seed, parallel = 0;
    const cli_option options[] = {
        {"--scene", CLI_STRING, &env->scene_path, 0, 0}, /* check: this one only */
        {"-o", CLI_STRING, &o->out_path, 0, 0},
        {"--out-dir", CLI_STRING, &o->out_dir, 0, 0},
        {"--model", CLI_STRING, &env->model_path, 0, 0},
        {"--seed", CLI_INT, &seed, 0, 0x7fffffffL}, /* as motionc synth takes it */
        {"-j", CLI_INT, &parallel, 1, BATCH_MAX_PARALLEL},
        {"--emit", CLI_STRING, &emit, 0, 0},
    };
    int nplans, rc;
    if (cli_parse_args(argc, argv, usage, options, compile ? (int)(sizeof options / sizeof options[0]) : 1, o->plans,
                       argc, &nplans, &rc))
        return rc;
    o->nplans = (size_t)nplans;
    o->parallel = (int)parallel;
    env->synth.seed = (uint64_t)seed;
    if (emit) {
        o->mode = -1;
        for (size_t m = 0; m < sizeof emit_modes / sizeof emit_modes[0]; m++)
            if (strcmp(emit, emit_modes[m].name) == 0) o->mode = (int)m;
        if (o->mode < 0) return cli_usage_error(usage, "unknown --emit mode '%s'", emit);
    }
    if (!o->nplans) return cli_usage_error(usage, "no plan file");
    if (!compile && o->nplans > 1) return cli_usage_error(usage, "more than one plan file");
    if ((!compile || emit_modes[o->mode].needs_scene) && !env->scene_path)
        return cli_usage_error(usage, "no scene database (--scene SCENE.db)");
    if (!compile) return CLI_OK;
    if (o->out_dir && o->out_path) return cli_usage_error(usage, "-o and --out-dir exclude each other");
    if (o->nplans > 1 && !o->out_dir) return cli_usage_error(usage, "several plans need --out-dir DIR");
    if (o->parallel && !o->out_dir) return cli_usage_error(usage, "-j needs --out-dir DIR");
    if (!env->model_path) env->model_path = getenv("MOTIONC_MODEL");
    if (emit_modes[o->mode].needs_model && (!env->model_path || !*env->model_path))
        return cli_usage_error(usage, "no model (--model MODEL, or set MOTIONC_MODEL)");
    if (!o->out_path) o->out_path = "-";
    if (emit_modes[o->mode].sidecar && !o->out_dir && strcmp(o->out_path, "-") == 0)
        return cli_usage_error(usage, "the motion needs a file: -o OUT.bvh (its sidecar goes beside it)");
    return CLI_OK;
}

int cmd_check(int argc, char **argv)
{
    if (cli_print_help(argc, argv, check_usage)) return CLI_OK;
    options o;
    compile_env env;
    int rc = parse_args(argc, argv, check_usage, 0, &o, &env);
    if (rc == CLI_OK) {
        diag_sink d;
        diag_sink_init(&d);
        job j = {o.plans[0], NULL, &env, &d};
        front_end(&j, NULL);
        rc = cli_report(&d);
        diag_sink_free(&d);
    }
    free(o.plans);
    return rc;
}

/* ---------------------------------------------------------------- batch */

typedef struct {
    const options *o;
    const compile_env *env;
} batch_ctx;

static int compile_worker(void *ctx, size_t index, char *const staged[BATCH_MAX_OUTPUTS], diag_sink *d)
{
    const batch_ctx *b = ctx;
    job j = {b->o->plans[index], staged[0], b->env, d};
    return emit_modes[b->o->mode].run(&j);
}

/* DIR/NAME + ext for plan DIRS/NAME.wi; malloc'd or NULL. */
static char *batch_output(const char *dir, const char *plan, const char *ext)
{
    const char *base = strrchr(plan, '/');
    base = base ? base + 1 : plan;
    size_t n = strlen(base);
    if (n > 3 && strcmp(base + n - 3, ".wi") == 0) n -= 3;
    size_t size = strlen(dir) + 1 + n + strlen(ext) + 1;
    char *p = malloc(size);
    if (p) snprintf(p, size, "%s/%.*s%s", dir, (int)n, base, ext);
    return p;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Per plan: ok/failed, frames and duration (from its sidecar), time taken. */
static void print_summary(const options *o, const batch_job *jobs, double wall)
{
    int width = 4, failed = 0;
    for (size_t i = 0; i < o->nplans; i++)
        if ((int)strlen(jobs[i].input) > width) width = (int)strlen(jobs[i].input);
    printf("%-*s  result  frames  duration     time\n", width, "plan");
    for (size_t i = 0; i < o->nplans; i++) {
        const batch_job *b = &jobs[i];
        sidecar sc;
        diag_sink d;
        diag_sink_init(&d);
        int have = b->ok && b->outputs[1] && sidecar_read_file(b->outputs[1], &sc, &d) == 0;
        diag_sink_free(&d);
        printf("%-*s  %-6s", width, b->input, b->ok ? "ok" : "failed");
        if (have && sc.fps > 0)
            printf("  %6d  %6.2f s", sc.nframes, sc.nframes / sc.fps);
        else
            printf("  %6s  %8s", "-", "-");
        printf("  %5.2f s\n", b->seconds);
        if (have) sidecar_free(&sc);
        failed += !b->ok;
    }
    printf("%zu plan%s: %zu ok, %d failed in %.2f s with -j%d\n", o->nplans, o->nplans == 1 ? "" : "s",
           o->nplans - (size_t)failed, failed, wall, o->parallel ? o->parallel : 1);
    fflush(stdout);
}

static int compile_batch(const options *o, const compile_env *env)
{
    batch_job *jobs = calloc(o->nplans, sizeof *jobs);
    int rc = jobs ? CLI_OK : cli_usage_error(compile_usage, "out of memory");
    for (size_t i = 0; rc == CLI_OK && i < o->nplans; i++) {
        jobs[i].input = o->plans[i];
        jobs[i].outputs[0] = batch_output(o->out_dir, o->plans[i], emit_modes[o->mode].ext);
        if (jobs[i].outputs[0] && emit_modes[o->mode].sidecar) jobs[i].outputs[1] = cli_sidecar_path(jobs[i].outputs[0]);
        if (!jobs[i].outputs[0] || (emit_modes[o->mode].sidecar && !jobs[i].outputs[1]))
            rc = cli_usage_error(compile_usage, "out of memory");
        for (size_t k = 0; rc == CLI_OK && k < i; k++)
            if (strcmp(jobs[k].outputs[0], jobs[i].outputs[0]) == 0)
                rc = cli_usage_error(compile_usage, "plans %s and %s would both write %s", o->plans[k], o->plans[i],
                                     jobs[i].outputs[0]);
    }
    if (rc == CLI_OK && mkdir(o->out_dir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "%s: error: cannot create the output directory: %s\n", o->out_dir, strerror(errno));
        rc = CLI_INPUT_ERROR;
    }
    if (rc == CLI_OK) {
        diag_sink d;
        diag_sink_init(&d);
        batch_ctx ctx = {o, env};
        double t0 = now_s();
        if (batch_run(o->out_dir, jobs, o->nplans, o->parallel, compile_worker, &ctx, &d) == 0) {
            print_summary(o, jobs, now_s() - t0);
            for (size_t i = 0; i < o->nplans; i++)
                if (!jobs[i].ok) rc = CLI_INPUT_ERROR;
        }
        if (cli_report(&d) != CLI_OK) rc = CLI_INPUT_ERROR;
        diag_sink_free(&d);
    }
    for (size_t i = 0; jobs && i < o->nplans; i++)
        for (int k = 0; k < BATCH_MAX_OUTPUTS; k++) free(jobs[i].outputs[k]);
    free(jobs);
    return rc;
}

int cmd_compile(int argc, char **argv)
{
    if (cli_print_help(argc, argv, compile_usage)) return CLI_OK;
    options o;
    compile_env env;
    int rc = parse_args(argc, argv, compile_usage, 1, &o, &env);
    model_init(&env.model);
    if (rc == CLI_OK && emit_modes[o.mode].needs_model) {
        /* once for every plan: a bad model is one error, not one per plan */
        diag_sink d;
        diag_sink_init(&d);
        if (model_load(env.model_path, &env.model, &d)) rc = CLI_INPUT_ERROR;
        cli_report(&d);
        diag_sink_free(&d);
    }
    if (rc == CLI_OK && o.out_dir) {
        rc = compile_batch(&o, &env);
    } else if (rc == CLI_OK) {
        diag_sink d;
        diag_sink_init(&d);
        job j = {o.plans[0], o.out_path, &env, &d};
        emit_modes[o.mode].run(&j);
        rc = cli_report(&d);
        diag_sink_free(&d);
    }
    model_free(&env.model);
    free(o.plans);
    return rc;
}
