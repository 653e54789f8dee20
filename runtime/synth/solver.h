/* solver.h — bounded nonlinear least squares (Ceres 2.1 behind a C API).
 *
 * The one door to Ceres: solver_shim.cc is the only file that includes it.
 * A problem is a set of parameter blocks (caller-owned arrays of doubles,
 * optimised in place) with optional per-coordinate lower/upper bounds, and
 * residual blocks evaluated by C callbacks.  A callback computes the residuals
 * and, when it declares an analytic Jacobian, the Jacobian blocks; otherwise
 * the shim differentiates it numerically (central differences).
 *
 * Minimises 1/2 * sum_i rho_i(|r_i|^2) over the blocks (rho = identity unless
 * a robust loss is given).  Solving is silent (no output on stdout/stderr, no
 * glog files) and deterministic (one thread).  No C++ exception crosses this
 * API; invalid arguments are reported through the diag_sink given to
 * solver_problem_new and return -1. */
#ifndef MC_SOLVER_H
#define MC_SOLVER_H

#ifdef __cplusplus
extern "C" {
#endif

#include "runtime/core/diag.h" /* a C header without its own extern "C" */

#define SOLVER_MAX_BLOCKS_PER_RESIDUAL 16

/* Residual callback.  params[k] is the current value of the k-th block the
 * residual was added with; residuals has the declared count.  jacobians is
 * NULL when only values are wanted; otherwise jacobians[k] is NULL (block
 * constant) or a row-major nresiduals x block_size[k] array to fill with
 * d residual / d params[k].  Return 0 on success, non-zero when the point
 * cannot be evaluated (the solver then rejects the step). */
typedef int (*solver_residual_fn)(void *user, const double *const *params, double *residuals,
                                  double **jacobians);

typedef enum { SOLVER_LOSS_NONE, SOLVER_LOSS_HUBER, SOLVER_LOSS_CAUCHY } solver_loss;

typedef struct {
    int nresiduals;                   /* >= 1 */
    int nblocks;                      /* 1..SOLVER_MAX_BLOCKS_PER_RESIDUAL */
    const int *blocks;                /* block indices from solver_add_block, distinct */
    solver_residual_fn fn;
    void *user;                       /* passed to fn; must outlive the problem */
    int analytic_jacobian;            /* 1: fn fills jacobians; 0: numeric differentiation */
    solver_loss loss;
    double loss_scale;                /* Huber/Cauchy scale (residual norm where it bends) */
} solver_residual;

typedef enum { SOLVER_LINEAR_DENSE_QR, SOLVER_LINEAR_DENSE_NORMAL_CHOLESKY } solver_linear;

typedef struct {
    int max_iterations;                 /* default 100 */
    double function_tolerance;          /* default 1e-10 (relative cost change) */
    double gradient_tolerance;          /* default 1e-12 */
    double parameter_tolerance;         /* default 1e-10 (relative step) */
    double initial_trust_region_radius; /* Levenberg-Marquardt, default 1e4 */
    double max_time_s;                  /* wall-clock budget, default 0 = unlimited */
    solver_linear linear_solver;        /* default DENSE_QR */
} solver_options;

typedef enum {
    SOLVER_CONVERGED,      /* a tolerance was met */
    SOLVER_NO_CONVERGENCE, /* iteration or time limit reached; parameters hold the best point */
    SOLVER_FAILED,         /* numerical failure or a callback kept failing; parameters unusable */
    SOLVER_INVALID         /* the problem or the options were rejected before solving */
} solver_termination;

typedef struct {
    double initial_cost, final_cost; /* 1/2 sum of squared (robustified) residuals */
    int iterations;                  /* successful + unsuccessful steps */
    solver_termination termination;
    char message[256];               /* Ceres' reason, e.g. "Function tolerance reached. ..." */
} solver_result;

typedef struct solver_problem solver_problem;

void solver_options_default(solver_options *o);
/* Human-readable name of a termination value ("converged", ...). */
const char *solver_termination_name(solver_termination t);

/* NULL on allocation failure (reported to d).  d must outlive the problem. */
solver_problem *solver_problem_new(diag_sink *d);
void solver_problem_free(solver_problem *p); /* NULL is fine */

/* Registers values[0..size) as a parameter block; returns its index (>= 0) or -1.
 * The array must outlive the problem; solving writes the optimum into it. */
int solver_add_block(solver_problem *p, double *values, int size);
/* Bounds of one coordinate (use -HUGE_VAL / HUGE_VAL for none); lower <= upper.
 * Before solving, values outside their bounds are clamped into them.  Bounded
 * problems are solved in rounds of a few iterations; between rounds the
 * coordinates on a bound whose gradient points outwards are held there (an
 * active set), because Ceres' projected steps alone crawl along an active
 * bound when the variables are coupled. */
int solver_set_bound(solver_problem *p, int block, int index, double lower, double upper);
/* Bounds of a whole block from arrays of its size (either may be NULL = none). */
int solver_set_block_bounds(solver_problem *p, int block, const double *lower, const double *upper);
/* Holds a block fixed (constant = 1) or frees it again (0). */
int solver_set_constant(solver_problem *p, int block, int constant);
/* Adds a residual block; returns its index or -1. */
int solver_add_residual(solver_problem *p, const solver_residual *r);

/* Solves in place.  Returns 0 when the parameters hold a usable point
 * (CONVERGED or NO_CONVERGENCE), -1 otherwise (reason in result->message and d).
 * The problem may be solved again (e.g. after changing its values). */
int solver_solve(solver_problem *p, const solver_options *o, solver_result *result);
/* The cost 1/2 sum rho(|r|^2) at the current values; -1 when a callback fails. */
int solver_evaluate_cost(solver_problem *p, double *cost);

/* One small dense problem: x[0..n) (n <= SOLVER_SMALL_MAX) within [lo, hi]
 * (either may be NULL = unbounded; x is clamped into the box first), one
 * residual callback of nres residuals with an analytic Jacobian (as above,
 * one block).  Solved by Ceres' TinySolver, Levenberg-Marquardt without the
 * general solver's set-up per solve (which costs more than the iterations of
 * a problem this size), projected onto the box: the callback sees the
 * parameters clamped into their bounds and a coordinate beyond its bound gets
 * a zero Jacobian column, so the steps stop pushing it out; a few rounds
 * restart from the clamped point, where such coordinates whose gradient
 * points inwards move in again.  Options as for solver_solve (linear_solver
 * and max_time_s are not used; function_tolerance is relative to the initial
 * cost).  Returns 0 with x holding a usable point, -1 when the callback fails
 * or the arguments are invalid (reported to d). */
#define SOLVER_SMALL_MAX 256
int solver_solve_small(double *x, int n, const double *lo, const double *hi, int nres, solver_residual_fn fn,
                       void *user, const solver_options *o, solver_result *result, diag_sink *d);

#ifdef __cplusplus
}
#endif

#endif
