// Bounded L-BFGS for the GP hyperparameter fit: LBFGS++'s L-BFGS-B (`LBFGSpp::LBFGSBSolver`,
// Debian's liblbfgspp-dev: generalized Cauchy point, subspace minimisation, More-Thuente line
// search) behind one function, with scipy's L-BFGS-B stopping rules (projected-gradient and
// relative-decrease tolerances). The adapter makes it safe for an objective that is undefined in
// places and for LBFGS++'s exceptions:
//   - a non-finite value (or gradient) at a trial point is +infinity to the solver; each line
//     search first halves its trial step until the objective is finite there and then runs
//     More-Thuente with that step as its cap (it cannot interpolate through infinities);
//   - LBFGS++ throws std::runtime_error / std::logic_error when a line search fails (step below
//     its minimum, too many trials, not a descent direction); that ends the run with status
//     kLineSearchFailed, not an exception;
//   - the result is always the best finite point evaluated, whatever point the solver ended on.
#pragma once

#include <Eigen/Core>

#include <functional>
#include <string>

namespace foresight::predictor {

struct LbfgsOptions {
  int memory = 4;                     ///< (s, y) pairs kept (scipy: maxcor 10; LBFGS++ costs O(m^2) per iteration) [-]
  int max_iterations = 200;           ///< outer iterations per start [-]
  int max_line_search_steps = 30;     ///< trial steps per line search before it fails [-]
  double gradient_tolerance = 1e-5;   ///< stop when max |projected gradient| <= this (scipy's gtol)
  double function_tolerance = 2.220446049250313e-09;  ///< stop when the relative decrease <= this (ftol); 0: off
  double armijo = 1e-4;               ///< sufficient-decrease constant c1 of the line search [-]
  double wolfe = 0.9;                 ///< curvature constant c2 of the line search [-]
};

enum class LbfgsStatus {
  kConverged,         ///< the gradient or the function tolerance was met
  kMaxIterations,     ///< max_iterations reached first
  kLineSearchFailed,  ///< LBFGS++ gave up in a line search (its exception's message in `message`)
  kNonFiniteStart,    ///< f is not finite at the (projected) start: nothing was optimised
};
const char* status_name(LbfgsStatus status);

struct LbfgsResult {
  Eigen::VectorXd x;       ///< best finite point evaluated (the projected start if none)
  double value = 0.0;      ///< f(x); +infinity with kNonFiniteStart
  int iterations = 0;      ///< outer iterations LBFGS++ reported (0 if it threw)
  int evaluations = 0;     ///< calls of f
  LbfgsStatus status = LbfgsStatus::kNonFiniteStart;
  bool converged = false;  ///< status == kConverged
  std::string message;     ///< LBFGS++'s exception text with kLineSearchFailed
};

/// Returns f(x) and writes its gradient; may return +infinity (or NaN) where f is undefined.
using Objective = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd& gradient)>;

/// Minimises f on the box [lower, upper] starting from x0 (projected into the box). Throws
/// std::invalid_argument for mismatched sizes or options LBFGS++ rejects; never for what happens
/// during the optimisation.
LbfgsResult minimize_bounded_lbfgs(const Objective& f, const Eigen::VectorXd& x0, const Eigen::VectorXd& lower,
                                   const Eigen::VectorXd& upper, const LbfgsOptions& options = {});

}  // namespace foresight::predictor
