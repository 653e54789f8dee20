// solver_shim.cc — the C API of solver.h over the Ceres 2.1 C++ API.
//
// The only translation unit that includes Ceres.  Ceres' own C API prints to
// stdout and takes no options, hence this wrapper.  Every entry point catches
// all exceptions (allocation failures) so none crosses into C, and validates
// its arguments before Ceres sees them: Ceres reports misuse with glog
// CHECK failures, which abort.

#include "runtime/synth/solver.h"

#include <ceres/ceres.h>
#include <ceres/tiny_solver.h>
#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

struct solver_problem {
    struct block {
        double *values;
        int size;
        std::vector<double> lower, upper; // -inf / +inf where unbounded
        bool constant;
    };
    diag_sink *diag;
    ceres::Problem problem;
    std::vector<block> blocks;
    int nresiduals = 0;
    bool bounded = false; // some coordinate has a finite bound
    // Manifolds holding active bounds during a solve; owned here, not by the
    // problem, so replacing them does not accumulate.
    std::vector<std::unique_ptr<ceres::Manifold>> active_sets;

    explicit solver_problem(diag_sink *d) : diag(d), problem(problem_options()) {}

    static ceres::Problem::Options problem_options()
    {
        ceres::Problem::Options o;
        o.cost_function_ownership = ceres::TAKE_OWNERSHIP;
        o.loss_function_ownership = ceres::TAKE_OWNERSHIP;
        o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        return o;
    }
};

namespace {

// glog is initialised once, with everything below FATAL discarded and nothing
// written to files or stderr, so solving stays silent whoever calls first.  If
// the host program initialised glog itself, its settings are left alone apart
// from the severity threshold.
extern "C" void openblas_set_num_threads(int);

void silence_glog()
{
    static std::once_flag once;
    std::call_once(once, [] {
        // Ceres' dense solvers call LAPACK through OpenBLAS, whose worker
        // threads spin between the tiny calls of these problems: one thread
        // is several times faster here, and the caller parallelises by plan.
        openblas_set_num_threads(1);
        FLAGS_logtostderr = false;
        FLAGS_alsologtostderr = false;
        FLAGS_stderrthreshold = google::GLOG_FATAL;
        FLAGS_minloglevel = google::GLOG_FATAL;
        FLAGS_v = -1;
        if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("motionc");
    });
}

int fail(diag_sink *d, const char *msg)
{
    if (d) return diag_error(d, nullptr, 0, 0, "solver: %s", msg);
    return -1;
}

// One residual block: the C callback behind Ceres' analytic interface.
class callback_cost final : public ceres::CostFunction {
public:
    callback_cost(const solver_residual &r, const std::vector<int> &sizes) : fn_(r.fn), user_(r.user)
    {
        set_num_residuals(r.nresiduals);
        *mutable_parameter_block_sizes() = sizes;
    }
    bool Evaluate(double const *const *params, double *residuals, double **jacobians) const override
    {
        return fn_(user_, params, residuals, jacobians) == 0;
    }

private:
    solver_residual_fn fn_;
    void *user_;
};

// The same callback asked for values only, for numeric differentiation.
struct callback_functor {
    solver_residual_fn fn;
    void *user;
    bool operator()(double const *const *params, double *residuals) const
    {
        return fn(user, params, residuals, nullptr) == 0;
    }
};

ceres::LossFunction *make_loss(solver_loss loss, double scale)
{
    switch (loss) {
    case SOLVER_LOSS_HUBER: return new ceres::HuberLoss(scale);
    case SOLVER_LOSS_CAUCHY: return new ceres::CauchyLoss(scale);
    case SOLVER_LOSS_NONE: break;
    }
    return nullptr;
}

solver_termination map_termination(ceres::TerminationType t)
{
    switch (t) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: return SOLVER_CONVERGED;
    case ceres::NO_CONVERGENCE: return SOLVER_NO_CONVERGENCE;
    case ceres::FAILURE:
    case ceres::USER_FAILURE: return SOLVER_FAILED;
    }
    return SOLVER_FAILED;
}

void set_message(solver_result *r, const std::string &text)
{
    std::snprintf(r->message, sizeof r->message, "%s", text.c_str());
}

bool valid_block(const solver_problem *p, int block)
{
    return block >= 0 && static_cast<size_t>(block) < p->blocks.size();
}

bool at_bound(double v, double bound)
{
    return std::isfinite(bound) && std::fabs(v - bound) <= 1e-9 * std::max(1.0, std::fabs(bound));
}

// Ceres keeps bounds by projecting each step onto the box, which stalls when
// the optimum lies on a bound and the variables are coupled (the projected
// Gauss-Newton step keeps aiming through the bound).  So between rounds of a
// solve, the coordinates on a bound whose gradient points out of the box are
// held there (flags in held_flags, per free coordinate) and the rest is solved
// on, until the active set no longer changes.  Returns the number of
// coordinates held, or -1 when the gradient cannot be evaluated.
int hold_active_bounds(solver_problem *p, std::vector<char> &held_flags)
{
    held_flags.clear();
    std::vector<double *> free_blocks;
    for (const auto &b : p->blocks)
        if (!b.constant) free_blocks.push_back(b.values);
    if (free_blocks.empty()) return 0;
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = free_blocks;
    eo.num_threads = 1;
    double cost;
    std::vector<double> gradient;
    if (!p->problem.Evaluate(eo, &cost, nullptr, &gradient, nullptr)) return -1;
    int held = 0;
    size_t g = 0;
    for (auto &b : p->blocks) {
        if (b.constant) continue;
        std::vector<int> active;
        for (int i = 0; i < b.size; i++, g++) {
            bool out_low = at_bound(b.values[i], b.lower[i]) && gradient[g] > 0;
            bool out_high = at_bound(b.values[i], b.upper[i]) && gradient[g] < 0;
            if (out_low || out_high) active.push_back(i);
            held_flags.push_back(out_low || out_high);
        }
        held += static_cast<int>(active.size());
        if (active.empty()) continue;
        if (static_cast<int>(active.size()) == b.size) {
            p->problem.SetParameterBlockConstant(b.values);
        } else {
            p->active_sets.emplace_back(new ceres::SubsetManifold(b.size, active));
            p->problem.SetManifold(b.values, p->active_sets.back().get());
        }
    }
    return held;
}

void release_active_bounds(solver_problem *p)
{
    for (auto &b : p->blocks) {
        if (b.constant) continue;
        p->problem.SetParameterBlockVariable(b.values);
        if (p->problem.HasManifold(b.values)) p->problem.SetManifold(b.values, nullptr);
    }
    p->active_sets.clear();
}

} // namespace

// The solve runs in rounds of a few iterations; between rounds the active
// bounds are re-determined (hold_active_bounds).  The last round gets what is
// left of the iteration budget.
constexpr int max_active_set_rounds = 6;
constexpr int round_iterations = 10;

extern "C" {

void solver_options_default(solver_options *o)
{
    o->max_iterations = 100;
    o->function_tolerance = 1e-10;
    o->gradient_tolerance = 1e-12;
    o->parameter_tolerance = 1e-10;
    o->initial_trust_region_radius = 1e4;
    o->max_time_s = 0;
    o->linear_solver = SOLVER_LINEAR_DENSE_QR;
}

const char *solver_termination_name(solver_termination t)
{
    switch (t) {
    case SOLVER_CONVERGED: return "converged";
    case SOLVER_NO_CONVERGENCE: return "no convergence";
    case SOLVER_FAILED: return "failed";
    case SOLVER_INVALID: return "invalid";
    }
    return "unknown";
}

solver_problem *solver_problem_new(diag_sink *d)
{
    try {
        silence_glog();
        return new solver_problem(d);
    } catch (...) {
        fail(d, "out of memory creating a problem");
        return nullptr;
    }
}

void solver_problem_free(solver_problem *p)
{
    delete p;
}

int solver_add_block(solver_problem *p, double *values, int size)
{
    if (!p) return -1;
    if (!values || size < 1) return fail(p->diag, "parameter block needs values and a size >= 1");
    for (const auto &b : p->blocks)
        if (values < b.values + b.size && b.values < values + size)
            return fail(p->diag, "parameter block overlaps one already added");
    try {
        solver_problem::block b;
        b.values = values;
        b.size = size;
        b.lower.assign(size, -HUGE_VAL);
        b.upper.assign(size, HUGE_VAL);
        b.constant = false;
        p->blocks.push_back(std::move(b));
        p->problem.AddParameterBlock(values, size);
        return static_cast<int>(p->blocks.size() - 1);
    } catch (...) {
        return fail(p->diag, "out of memory adding a parameter block");
    }
}

int solver_set_bound(solver_problem *p, int block, int index, double lower, double upper)
{
    if (!p) return -1;
    if (!valid_block(p, block)) return fail(p->diag, "bound on an unknown parameter block");
    solver_problem::block &b = p->blocks[block];
    if (index < 0 || index >= b.size) return fail(p->diag, "bound index outside the parameter block");
    if (std::isnan(lower) || std::isnan(upper) || lower > upper)
        return fail(p->diag, "bound needs lower <= upper (and no NaN)");
    b.lower[index] = lower;
    b.upper[index] = upper;
    if (std::isfinite(lower) || std::isfinite(upper)) p->bounded = true;
    // Ceres' "no bound" is +-max double; infinite values are simply not set.
    if (std::isfinite(lower)) p->problem.SetParameterLowerBound(b.values, index, lower);
    else p->problem.SetParameterLowerBound(b.values, index, -std::numeric_limits<double>::max());
    if (std::isfinite(upper)) p->problem.SetParameterUpperBound(b.values, index, upper);
    else p->problem.SetParameterUpperBound(b.values, index, std::numeric_limits<double>::max());
    return 0;
}

int solver_set_block_bounds(solver_problem *p, int block, const double *lower, const double *upper)
{
    if (!p) return -1;
    if (!valid_block(p, block)) return fail(p->diag, "bounds on an unknown parameter block");
    for (int i = 0; i < p->blocks[block].size; i++)
        if (solver_set_bound(p, block, i, lower ? lower[i] : -HUGE_VAL, upper ? upper[i] : HUGE_VAL) != 0)
            return -1;
    return 0;
}

int solver_set_constant(solver_problem *p, int block, int constant)
{
    if (!p) return -1;
    if (!valid_block(p, block)) return fail(p->diag, "unknown parameter block");
    solver_problem::block &b = p->blocks[block];
    b.constant = constant != 0;
    if (b.constant) p->problem.SetParameterBlockConstant(b.values);
    else p->problem.SetParameterBlockVariable(b.values);
    return 0;
}

int solver_add_residual(solver_problem *p, const solver_residual *r)
{
    if (!p) return -1;
    if (!r || !r->fn) return fail(p->diag, "residual block needs a callback");
    if (r->nresiduals < 1) return fail(p->diag, "residual block needs at least one residual");
    if (r->nblocks < 1 || r->nblocks > SOLVER_MAX_BLOCKS_PER_RESIDUAL || !r->blocks)
        return fail(p->diag, "residual block needs 1..SOLVER_MAX_BLOCKS_PER_RESIDUAL parameter blocks");
    if (r->loss != SOLVER_LOSS_NONE && r->loss != SOLVER_LOSS_HUBER && r->loss != SOLVER_LOSS_CAUCHY)
        return fail(p->diag, "unknown loss function");
    if (r->loss != SOLVER_LOSS_NONE && !(r->loss_scale > 0 && std::isfinite(r->loss_scale)))
        return fail(p->diag, "robust loss needs a finite scale > 0");
    for (int k = 0; k < r->nblocks; k++) {
        if (!valid_block(p, r->blocks[k])) return fail(p->diag, "residual block uses an unknown parameter block");
        for (int j = 0; j < k; j++)
            if (r->blocks[j] == r->blocks[k]) return fail(p->diag, "residual block names a parameter block twice");
    }
    try {
        std::vector<int> sizes;
        std::vector<double *> values;
        for (int k = 0; k < r->nblocks; k++) {
            sizes.push_back(p->blocks[r->blocks[k]].size);
            values.push_back(p->blocks[r->blocks[k]].values);
        }
        std::unique_ptr<ceres::CostFunction> cost;
        if (r->analytic_jacobian) {
            cost.reset(new callback_cost(*r, sizes));
        } else {
            auto *numeric = new ceres::DynamicNumericDiffCostFunction<callback_functor, ceres::CENTRAL>(
                new callback_functor{r->fn, r->user});
            cost.reset(numeric);
            for (int s : sizes) numeric->AddParameterBlock(s);
            numeric->SetNumResiduals(r->nresiduals);
        }
        std::unique_ptr<ceres::LossFunction> loss(make_loss(r->loss, r->loss_scale));
        p->problem.AddResidualBlock(cost.get(), loss.get(), values);
        cost.release();
        loss.release();
        return p->nresiduals++;
    } catch (...) {
        return fail(p->diag, "out of memory adding a residual block");
    }
}

int solver_solve(solver_problem *p, const solver_options *o, solver_result *result)
{
    if (!p || !o || !result) return -1;
    std::memset(result, 0, sizeof *result);
    result->termination = SOLVER_INVALID;
    try {
        ceres::Solver::Options opt;
        opt.minimizer_type = ceres::TRUST_REGION;
        opt.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
        opt.linear_solver_type =
            o->linear_solver == SOLVER_LINEAR_DENSE_NORMAL_CHOLESKY ? ceres::DENSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
        opt.max_num_iterations = o->max_iterations;
        opt.function_tolerance = o->function_tolerance;
        opt.gradient_tolerance = o->gradient_tolerance;
        opt.parameter_tolerance = o->parameter_tolerance;
        opt.initial_trust_region_radius = o->initial_trust_region_radius;
        if (o->max_time_s > 0) opt.max_solver_time_in_seconds = o->max_time_s;
        opt.num_threads = 1;
        opt.logging_type = ceres::SILENT;
        opt.minimizer_progress_to_stdout = false;
        std::string why;
        if (o->max_iterations < 0 || !opt.IsValid(&why)) {
            set_message(result, why.empty() ? "invalid solver options" : why);
            return fail(p->diag, result->message);
        }
        if (p->nresiduals == 0) { // Ceres rejects empty problems; nothing to minimise
            result->termination = SOLVER_CONVERGED;
            set_message(result, "no residual blocks");
            return 0;
        }
        // Ceres requires a feasible start.
        for (auto &b : p->blocks)
            for (int i = 0; i < b.size; i++) b.values[i] = std::min(std::max(b.values[i], b.lower[i]), b.upper[i]);

        ceres::Solver::Summary summary, usable;
        std::vector<char> held, previous;
        std::vector<double> snapshot; // the values after the last usable round
        int iterations = 0;
        for (int round = 0;; round++) {
            int remaining = o->max_iterations - iterations;
            bool last = !p->bounded || round == max_active_set_rounds || remaining <= round_iterations;
            opt.max_num_iterations = last ? remaining : round_iterations;
            ceres::Solve(opt, &p->problem, &summary);
            release_active_bounds(p);
            if (round == 0) result->initial_cost = summary.initial_cost;
            iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
            if (!summary.IsSolutionUsable() && round > 0) { // keep what the earlier rounds reached
                size_t k = 0;
                for (auto &b : p->blocks)
                    for (int i = 0; i < b.size; i++) b.values[i] = snapshot[k++];
                summary = usable;
                summary.termination_type = ceres::NO_CONVERGENCE;
                break;
            }
            if (last || !summary.IsSolutionUsable()) break;
            usable = summary;
            snapshot.clear();
            for (const auto &b : p->blocks) snapshot.insert(snapshot.end(), b.values, b.values + b.size);
            if (hold_active_bounds(p, held) < 0) {
                release_active_bounds(p);
                set_message(result, "the gradient could not be evaluated at the solution");
                result->termination = SOLVER_FAILED;
                return fail(p->diag, result->message);
            }
            bool none_held = std::find(held.begin(), held.end(), 1) == held.end();
            if (summary.termination_type == ceres::CONVERGENCE && (none_held || held == previous)) {
                release_active_bounds(p); // a KKT point: converged with this active set
                break;
            }
            previous = held;
        }
        result->final_cost = summary.final_cost;
        result->iterations = iterations;
        result->termination = map_termination(summary.termination_type);
        set_message(result, summary.message);
        if (summary.termination_type == ceres::FAILURE && summary.initial_cost == -1) {
            result->termination = SOLVER_INVALID; // rejected before the first iteration
        }
        if (!summary.IsSolutionUsable()) return fail(p->diag, result->message);
        return 0;
    } catch (...) {
        set_message(result, "out of memory while solving");
        result->termination = SOLVER_FAILED;
        return fail(p->diag, result->message);
    }
}

int solver_evaluate_cost(solver_problem *p, double *cost)
{
    if (!p || !cost) return -1;
    try {
        if (p->nresiduals == 0) {
            *cost = 0;
            return 0;
        }
        ceres::Problem::EvaluateOptions eo;
        eo.num_threads = 1;
        return p->problem.Evaluate(eo, cost, nullptr, nullptr, nullptr) ? 0 : -1;
    } catch (...) {
        return fail(p->diag, "out of memory evaluating the cost");
    }
}

} // extern "C"

// ---------------------------------------------------------------- small problems

namespace {

// A small problem as TinySolver's function, projected onto the box: the
// callback sees the parameters clamped into their bounds, and a coordinate
// beyond its bound has no effect (a zero Jacobian column), so the
// Levenberg-Marquardt steps stop pushing it out.  The callback's Jacobian is
// row-major; TinySolver's column-major.  N parameters fixed at compile time
// (or Eigen::Dynamic): IK's chains have a few sizes, and fixed-size normal
// equations and LDLT run several times faster than dynamic ones.
template <int N>
struct small_function {
    using Scalar = double;
    enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = N };
    solver_residual_fn fn;
    void *user;
    int n, nres;
    const double *lower, *upper;
    std::vector<double> *full, *jac;
    mutable bool failed = false;

    int NumResiduals() const { return nres; }
    int NumParameters() const { return n; }
    bool operator()(const double *parameters, double *residuals, double *jacobian) const
    {
        for (int i = 0; i < n; i++) (*full)[i] = std::min(std::max(parameters[i], lower[i]), upper[i]);
        const double *params[1] = {full->data()};
        double *jacs[1] = {jacobian ? jac->data() : nullptr};
        if (fn(user, params, residuals, jacobian ? jacs : nullptr) != 0) {
            failed = true;
            return false;
        }
        for (int r = 0; r < nres; r++)
            if (!std::isfinite(residuals[r])) {
                failed = true;
                return false;
            }
        if (jacobian)
            for (int i = 0; i < n; i++) {
                bool beyond = parameters[i] < lower[i] || parameters[i] > upper[i];
                for (int r = 0; r < nres; r++) jacobian[i * nres + r] = beyond ? 0.0 : (*jac)[(size_t)r * n + i];
            }
        return true;
    }
};

// Rounds of TinySolver: each restarts from its predecessor's point clamped
// into the box, where the coordinates a bound stopped get their Jacobian
// columns back (so those whose gradient points inwards move in again).
constexpr int small_rounds = 4;

int callback_failed(solver_result *result, diag_sink *d)
{
    set_message(result, "the residual callback failed");
    result->termination = SOLVER_FAILED;
    return fail(d, result->message);
}

template <int N>
int solve_small(double *x, int n, const double *lo, const double *hi, int nres, solver_residual_fn fn, void *user,
                const solver_options *o, solver_result *result, diag_sink *d)
{
    std::vector<double> lower(n, -HUGE_VAL), upper(n, HUGE_VAL), full(n), jac((size_t)nres * n), res(nres);
    Eigen::Matrix<double, N, 1> v(n);
    for (int i = 0; i < n; i++) {
        if (lo) lower[i] = lo[i];
        if (hi) upper[i] = hi[i];
        if (std::isnan(lower[i]) || std::isnan(upper[i]) || lower[i] > upper[i])
            return fail(d, "bound needs lower <= upper (and no NaN)");
        v[i] = std::min(std::max(x[i], lower[i]), upper[i]);
    }
    small_function<N> f{fn, user, n, nres, lower.data(), upper.data(), &full, &jac};
    if (!f(v.data(), res.data(), nullptr)) return callback_failed(result, d);
    double cost = 0;
    for (double r : res) cost += 0.5 * r * r;
    result->initial_cost = cost;
    ceres::TinySolver<small_function<N>> solver;
    solver.options.gradient_tolerance = o->gradient_tolerance;
    solver.options.parameter_tolerance = o->parameter_tolerance;
    solver.options.function_tolerance = o->function_tolerance * std::max(cost, 1e-300); // TinySolver's is absolute
    solver.options.initial_trust_region_radius = o->initial_trust_region_radius;
    int iterations = 0;
    bool converged = false, outside = false;
    for (int round = 0; round < small_rounds && iterations < o->max_iterations; round++) {
        solver.options.max_num_iterations = o->max_iterations - iterations;
        const auto &summary = solver.Solve(f, &v);
        if (f.failed) return callback_failed(result, d);
        iterations += std::max(summary.iterations, 0);
        cost = summary.final_cost;
        outside = false;
        for (int i = 0; i < n; i++) {
            double c = std::min(std::max(v[i], lower[i]), upper[i]);
            outside |= c != v[i];
            v[i] = c;
        }
        converged = summary.status != ceres::TinySolver<small_function<N>>::HIT_MAX_ITERATIONS;
        if (!outside) break;
    }
    if (outside) { /* the rounds ran out beyond a bound: the cost at the clamped point */
        if (!f(v.data(), res.data(), nullptr)) return callback_failed(result, d);
        cost = 0;
        for (double r : res) cost += 0.5 * r * r;
    }
    for (int i = 0; i < n; i++) x[i] = v[i];
    result->final_cost = cost;
    result->iterations = iterations;
    result->termination = converged ? SOLVER_CONVERGED : SOLVER_NO_CONVERGENCE;
    set_message(result, converged ? "converged" : "iteration limit reached");
    return 0;
}

} // namespace

extern "C" int solver_solve_small(double *x, int n, const double *lo, const double *hi, int nres,
                                  solver_residual_fn fn, void *user, const solver_options *o, solver_result *result,
                                  diag_sink *d)
{
    if (!result) return -1;
    std::memset(result, 0, sizeof *result);
    result->termination = SOLVER_INVALID;
    if (!x || !fn || !o || n < 1 || n > SOLVER_SMALL_MAX || nres < 1 || o->max_iterations < 0)
        return fail(d, "small problem needs 1..SOLVER_SMALL_MAX parameters, residuals, a callback and options");
    try {
        switch (n) { /* the IK's chains: head or a leg (2 joints), both legs, an arm with the spine, both */
        case 6: return solve_small<6>(x, n, lo, hi, nres, fn, user, o, result, d);
        case 9: return solve_small<9>(x, n, lo, hi, nres, fn, user, o, result, d);
        case 12: return solve_small<12>(x, n, lo, hi, nres, fn, user, o, result, d);
        case 18: return solve_small<18>(x, n, lo, hi, nres, fn, user, o, result, d);
        case 30: return solve_small<30>(x, n, lo, hi, nres, fn, user, o, result, d);
        default: return solve_small<Eigen::Dynamic>(x, n, lo, hi, nres, fn, user, o, result, d);
        }
    } catch (...) {
        set_message(result, "out of memory while solving");
        result->termination = SOLVER_FAILED;
        return fail(d, result->message);
    }
}
