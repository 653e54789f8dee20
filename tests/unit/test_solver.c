/* The Ceres shim: bounded Rosenbrock (analytic and numeric Jacobians) with the
 * bound active at the optimum, silence on stdout/stderr, argument checking and
 * failing callbacks. */
#include "tests/support/testutil.h"

#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "runtime/synth/solver.h"

/* r = (1 - x, 10 (y - x^2)): cost 1/2 |r|^2 is Rosenbrock / 2, minimum (1, 1). */
static int rosenbrock(void *user, const double *const *params, double *r, double **jac)
{
    int *calls = user;
    (*calls)++;
    double x = params[0][0], y = params[0][1];
    r[0] = 1 - x;
    r[1] = 10 * (y - x * x);
    if (jac && jac[0]) {
        jac[0][0] = -1;
        jac[0][1] = 0;
        jac[0][2] = -20 * x;
        jac[0][3] = 10;
    }
    return 0;
}

/* Runs fn with stdout and stderr redirected to files; returns the bytes written to both. */
static long run_captured(void (*fn)(void *), void *arg)
{
    fflush(stdout);
    fflush(stderr);
    int saved_out = dup(1), saved_err = dup(2);
    const char *path = test_tmp_path("solver_capture.txt");
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    assert_true(fd >= 0 && saved_out >= 0 && saved_err >= 0);
    dup2(fd, 1);
    dup2(fd, 2);
    fn(arg);
    fflush(stdout);
    fflush(stderr);
    dup2(saved_out, 1);
    dup2(saved_err, 2);
    close(saved_out);
    close(saved_err);
    close(fd);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    return (long)st.st_size;
}

typedef struct {
    int analytic, small; /* small: solver_solve_small (always analytic) */
    double xy[2];
    int calls, rc;
    solver_result result;
    size_t errors;
} bounded_run;

static void solve_bounded_rosenbrock(void *arg)
{
    bounded_run *run = arg;
    diag_sink d;
    diag_sink_init(&d);
    run->xy[0] = -1.2; /* the classic start */
    run->xy[1] = 1.0;
    solver_options o;
    solver_options_default(&o);
    o.max_iterations = 200;
    if (run->small) {
        const double lo[2] = {-HUGE_VAL, -HUGE_VAL}, hi[2] = {0.5, HUGE_VAL};
        o.function_tolerance = 1e-14;
        run->rc = solver_solve_small(run->xy, 2, lo, hi, 2, rosenbrock, &run->calls, &o, &run->result, &d);
        run->errors = d.errors;
        diag_sink_free(&d);
        return;
    }
    solver_problem *p = solver_problem_new(&d);
    int b = solver_add_block(p, run->xy, 2);
    solver_set_bound(p, b, 0, -HUGE_VAL, 0.5); /* x <= 0.5: the optimum moves to (0.5, 0.25) */
    int blocks[1] = {b};
    solver_residual res = {.nresiduals = 2, .nblocks = 1, .blocks = blocks, .fn = rosenbrock,
                           .user = &run->calls, .analytic_jacobian = run->analytic};
    solver_add_residual(p, &res);
    run->rc = solver_solve(p, &o, &run->result);
    run->errors = d.errors;
    solver_problem_free(p);
    diag_sink_free(&d);
}

static void check_bounded(int analytic, int small)
{
    bounded_run run = {.analytic = analytic, .small = small};
    long printed = run_captured(solve_bounded_rosenbrock, &run);
    assert_int_equal(printed, 0);
    assert_int_equal(run.rc, 0);
    assert_int_equal(run.errors, 0);
    assert_int_equal(run.result.termination, SOLVER_CONVERGED);
    assert_true(run.calls > 0);
    assert_true(fabs(run.xy[0] - 0.5) < 1e-6);
    assert_true(fabs(run.xy[1] - 0.25) < 1e-5);
    assert_true(fabs(run.result.final_cost - 0.125) < 1e-8); /* 1/2 (1 - 0.5)^2 */
    assert_true(fabs(run.result.initial_cost - 12.1) < 1e-9); /* 1/2 (2.2^2 + 4.4^2) at (-1.2, 1) */
    assert_true(run.result.iterations > 1);
    assert_true(strlen(run.result.message) > 0);
}

static void test_bounded_rosenbrock_analytic(void **state)
{
    (void)state;
    check_bounded(1, 0);
}

static void test_bounded_rosenbrock_numeric(void **state)
{
    (void)state;
    check_bounded(0, 0);
}

/* Unbounded, the same problem reaches (1, 1); two parameter blocks of size 1
 * check the Jacobian block layout. */
static int rosenbrock_split(void *user, const double *const *params, double *r, double **jac)
{
    (void)user;
    double x = params[0][0], y = params[1][0];
    r[0] = 1 - x;
    r[1] = 10 * (y - x * x);
    if (jac) {
        if (jac[0]) { jac[0][0] = -1; jac[0][1] = -20 * x; }
        if (jac[1]) { jac[1][0] = 0; jac[1][1] = 10; }
    }
    return 0;
}

static void test_two_blocks_and_constant(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    solver_problem *p = solver_problem_new(&d);
    double x = -1.2, y = 1.0;
    int bx = solver_add_block(p, &x, 1), by = solver_add_block(p, &y, 1);
    int blocks[2] = {bx, by};
    solver_residual res = {.nresiduals = 2, .nblocks = 2, .blocks = blocks, .fn = rosenbrock_split,
                           .analytic_jacobian = 1};
    assert_int_equal(solver_add_residual(p, &res), 0);
    solver_options o;
    solver_options_default(&o);
    o.max_iterations = 200;
    o.linear_solver = SOLVER_LINEAR_DENSE_NORMAL_CHOLESKY;
    solver_result r;
    assert_int_equal(solver_solve(p, &o, &r), 0);
    assert_true(fabs(x - 1) < 1e-6 && fabs(y - 1) < 1e-6);
    double cost = -1;
    assert_int_equal(solver_evaluate_cost(p, &cost), 0);
    assert_true(cost < 1e-12);

    /* y held at 4: the best x is where 1-x and 10(4-x^2) balance, near 2 */
    y = 4;
    assert_int_equal(solver_set_constant(p, by, 1), 0);
    assert_int_equal(solver_solve(p, &o, &r), 0);
    assert_true(y == 4);
    assert_true(fabs(x - 2) < 0.01);
    double grad = -(1 - x) - 200 * x * (4 - x * x); /* d/dx of 1/2 |r|^2 */
    assert_true(fabs(grad) < 1e-6);
    solver_problem_free(p);
    assert_int_equal(d.errors, 0);
    diag_sink_free(&d);
}

static void test_rejects_bad_arguments(void **state)
{
    (void)state;
    diag_sink d;
    diag_sink_init(&d);
    solver_problem *p = solver_problem_new(&d);
    double v[2] = {0, 0}, w = 0;
    assert_int_equal(solver_add_block(p, v, 0), -1);
    int b = solver_add_block(p, v, 2);
    assert_int_equal(b, 0);
    assert_int_equal(solver_add_block(p, v + 1, 1), -1); /* overlaps */
    assert_int_equal(solver_set_bound(p, b, 2, 0, 1), -1);
    assert_int_equal(solver_set_bound(p, b, 0, 1, 0), -1);
    assert_int_equal(solver_set_bound(p, b, 0, NAN, 0), -1);
    assert_int_equal(solver_set_bound(p, 7, 0, 0, 1), -1);
    int wb = solver_add_block(p, &w, 1);
    int twice[2] = {b, b}, unknown[1] = {5};
    int calls = 0;
    solver_residual res = {.nresiduals = 2, .nblocks = 2, .blocks = twice, .fn = rosenbrock, .user = &calls};
    assert_int_equal(solver_add_residual(p, &res), -1);
    res.nblocks = 1;
    res.blocks = unknown;
    assert_int_equal(solver_add_residual(p, &res), -1);
    res.blocks = &wb;
    res.nresiduals = 0;
    assert_int_equal(solver_add_residual(p, &res), -1);
    res.nresiduals = 2;
    res.loss = SOLVER_LOSS_HUBER;
    res.loss_scale = 0;
    assert_int_equal(solver_add_residual(p, &res), -1);
    assert_int_equal(d.errors, 10);
    char buf[256];
    assert_non_null(strstr(diag_first_error(&d, buf, sizeof buf), "solver: "));
    solver_options o;
    solver_options_default(&o);
    o.function_tolerance = -1;
    solver_result r;
    assert_int_equal(solver_solve(p, &o, &r), -1);
    assert_int_equal(r.termination, SOLVER_INVALID);
    assert_int_equal(calls, 0);
    solver_problem_free(p);
    diag_sink_free(&d);
}

/* Fails whenever x > 0.3: the solver must reject those steps, not use them. */
static int fails_right_of(void *user, const double *const *params, double *r, double **jac)
{
    (void)user;
    double x = params[0][0];
    if (x > 0.3) return 1;
    r[0] = x - 1;
    if (jac && jac[0]) jac[0][0] = 1;
    return 0;
}

typedef struct {
    int rc, eval_rc;
    double x;
    solver_result r;
} failing_run;

static void solve_failing(void *arg)
{
    failing_run *run = arg;
    diag_sink d;
    diag_sink_init(&d);
    solver_problem *p = solver_problem_new(&d);
    run->x = 0;
    int b = solver_add_block(p, &run->x, 1);
    solver_residual res = {.nresiduals = 1, .nblocks = 1, .blocks = &b, .fn = fails_right_of,
                           .analytic_jacobian = 1, .loss = SOLVER_LOSS_CAUCHY, .loss_scale = 1};
    solver_add_residual(p, &res);
    solver_options o;
    solver_options_default(&o);
    o.max_iterations = 50;
    run->rc = solver_solve(p, &o, &run->r);
    double saved = run->x, cost;
    run->x = 0.5;
    run->eval_rc = solver_evaluate_cost(p, &cost);
    run->x = saved;
    solver_problem_free(p);
    diag_sink_free(&d);
}

static void test_failing_callback_rejects_steps(void **state)
{
    (void)state;
    failing_run run;
    assert_int_equal(run_captured(solve_failing, &run), 0); /* Ceres' warnings stay silent too */
    assert_true(run.x <= 0.3);
    if (run.rc == 0) assert_true(run.r.final_cost <= run.r.initial_cost);
    else assert_int_equal(run.r.termination, SOLVER_FAILED);
    assert_int_equal(run.eval_rc, -1);
}

/* The small-problem path (TinySolver): the same bounded Rosenbrock, then a
 * bound that holds the optimum, one the start presses on but the optimum lies
 * inside of, and bad arguments. */
static void small_solve(double x, double y, const double *lo, const double *hi, double *xy)
{
    diag_sink d;
    diag_sink_init(&d);
    solver_options o;
    solver_options_default(&o);
    o.max_iterations = 200;
    o.function_tolerance = 1e-14;
    solver_result r;
    int calls = 0;
    xy[0] = x;
    xy[1] = y;
    assert_int_equal(solver_solve_small(xy, 2, lo, hi, 2, rosenbrock, &calls, &o, &r, &d), 0);
    assert_int_equal(d.errors, 0);
    diag_sink_free(&d);
}

static void test_small_problem(void **state)
{
    (void)state;
    check_bounded(1, 1);
    double xy[2];
    /* y <= 0.9 holds the start (y = 1 is clamped onto it) and the optimum (1, 1) is beyond: y stays on it,
     * x goes to the best it can, about sqrt(0.9) */
    small_solve(-1.2, 1.0, (const double[]){-HUGE_VAL, -HUGE_VAL}, (const double[]){HUGE_VAL, 0.9}, xy);
    if (fabs(xy[1] - 0.9) > 1e-12 || fabs(xy[0] - 0.9487) > 2e-3)
        fail_msg("y on its bound 0.9 and x near 0.9487, got (%g, %g)", xy[0], xy[1]);
    /* x >= 0.3 with the start pressed against it from the left: the optimum is inside */
    small_solve(-1.2, 1.0, (const double[]){0.3, -HUGE_VAL}, (const double[]){HUGE_VAL, HUGE_VAL}, xy);
    if (fabs(xy[0] - 1) > 1e-5 || fabs(xy[1] - 1) > 1e-5)
        fail_msg("optimum (1, 1) inside the box, got (%g, %g)", xy[0], xy[1]);
    /* bad arguments and a failing callback are errors with a message */
    diag_sink d;
    diag_sink_init(&d);
    solver_options o;
    solver_options_default(&o);
    solver_result r;
    double lo[2] = {1, 0}, hi[2] = {0, 1};
    int calls = 0;
    assert_int_equal(solver_solve_small(xy, 0, NULL, NULL, 2, rosenbrock, &calls, &o, &r, &d), -1);
    assert_int_equal(solver_solve_small(xy, 2, lo, hi, 2, rosenbrock, &calls, &o, &r, &d), -1);
    assert_int_equal(d.errors, 2);
    double right[1] = {2};
    assert_int_equal(solver_solve_small(right, 1, NULL, NULL, 1, fails_right_of, &calls, &o, &r, &d), -1);
    assert_int_equal(r.termination, SOLVER_FAILED);
    diag_sink_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bounded_rosenbrock_analytic),
        cmocka_unit_test(test_bounded_rosenbrock_numeric),
        cmocka_unit_test(test_two_blocks_and_constant),
        cmocka_unit_test(test_rejects_bad_arguments),
        cmocka_unit_test(test_failing_callback_rejects_steps),
        cmocka_unit_test(test_small_problem),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
