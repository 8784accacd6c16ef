// A small bounded L-BFGS minimiser (projected, L-BFGS-B-like) for the GP hyperparameter fit: the
// two-loop recursion restricted to the variables not held at a bound, an Armijo backtracking line
// search along the projected path, and scipy's L-BFGS-B stopping rules (projected-gradient and
// relative-decrease tolerances). Written here so the predictor needs no optimiser library.
#pragma once

#include <Eigen/Core>

#include <functional>

namespace foresight::predictor {

struct LbfgsOptions {
  int memory = 10;                    ///< (s, y) pairs kept (scipy's maxcor)
  int max_iterations = 200;           ///< outer iterations per start
  int max_line_search_steps = 30;     ///< halvings before the search gives up
  double gradient_tolerance = 1e-5;   ///< stop when max |projected gradient| <= this (scipy's gtol)
  double function_tolerance = 2.220446049250313e-09;  ///< stop when the relative decrease <= this (ftol)
  double armijo = 1e-4;               ///< sufficient-decrease constant c1
  double max_first_step = 1.0;        ///< first step's largest coordinate change [units of x]
};

struct LbfgsResult {
  Eigen::VectorXd x;
  double value = 0.0;
  int iterations = 0;
  int evaluations = 0;
  bool converged = false;  ///< a tolerance was met (not the iteration or line-search limit)
};

/// Returns f(x) and writes its gradient; may return +infinity (or NaN) where f is undefined, which
/// the line search treats as "step too long".
using Objective = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd& gradient)>;

/// Minimises f on the box [lower, upper] starting from x0 (projected into the box).
LbfgsResult minimize_bounded_lbfgs(const Objective& f, const Eigen::VectorXd& x0, const Eigen::VectorXd& lower,
                                   const Eigen::VectorXd& upper, const LbfgsOptions& options = {});

}  // namespace foresight::predictor
