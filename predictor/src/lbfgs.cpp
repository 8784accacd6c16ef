#include "foresight/predictor/lbfgs.hpp"

#include <LBFGSB.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace foresight::predictor {

namespace {

/// The objective as LBFGS++ sees it: counts calls, keeps the best finite point, answers a repeated
/// point from a one-entry cache (the line search below probes the point More-Thuente evaluates
/// first), and turns a non-finite value or gradient into +infinity with a zero gradient.
class GuardedObjective {
 public:
  GuardedObjective(const Objective& f, LbfgsResult& best) : f_(f), best_(best) {}

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& gradient) {
    if (cached_ && x == last_x_) {
      gradient = last_gradient_;
      return last_value_;
    }
    ++best_.evaluations;
    double value = std::numeric_limits<double>::infinity();
    gradient.setZero(x.size());
    if (x.allFinite()) value = f_(x, gradient);
    if (!std::isfinite(value) || !gradient.allFinite()) {
      value = std::numeric_limits<double>::infinity();
      gradient.setZero(x.size());
    } else if (value < best_.value) {
      best_.value = value;
      best_.x = x;
    }
    last_x_ = x;
    last_gradient_ = gradient;
    last_value_ = value;
    cached_ = true;
    return value;
  }

 private:
  const Objective& f_;
  LbfgsResult& best_;
  Eigen::VectorXd last_x_, last_gradient_;
  double last_value_ = 0.0;
  bool cached_ = false;
};

/// LBFGS++'s More-Thuente line search, preceded by halving the first trial step until the
/// objective is finite there; that step then caps the search, so it does not extrapolate into the
/// undefined region (More-Thuente's interpolation cannot handle infinite values).
template <typename Scalar>
class GuardedLineSearch {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  template <typename Foo>
  static void LineSearch(Foo& f, Scalar& fx, Vector& x, Vector& grad, Scalar& step, const Scalar& step_max,
                         const Vector& drt, const Vector& xp, const LBFGSpp::LBFGSBParam<Scalar>& param) {
    Vector g(grad.size());
    Scalar cap = step_max;
    for (int i = 0;; ++i) {
      x.noalias() = xp + step * drt;
      if (std::isfinite(f(x, g))) break;
      if (i >= param.max_linesearch) throw std::runtime_error("no finite objective value along the search direction");
      step *= Scalar(0.5);
      cap = step;
    }
    LBFGSpp::LineSearchMoreThuente<Scalar>::LineSearch(f, fx, x, grad, step, cap, drt, xp, param);
  }
};

}  // namespace

const char* status_name(LbfgsStatus status) {
  switch (status) {
    case LbfgsStatus::kConverged: return "converged";
    case LbfgsStatus::kMaxIterations: return "max-iterations";
    case LbfgsStatus::kLineSearchFailed: return "line-search-failed";
    case LbfgsStatus::kNonFiniteStart: return "non-finite-start";
  }
  return "?";
}

LbfgsResult minimize_bounded_lbfgs(const Objective& f, const Eigen::VectorXd& x0, const Eigen::VectorXd& lower,
                                   const Eigen::VectorXd& upper, const LbfgsOptions& options) {
  if (lower.size() != x0.size() || upper.size() != x0.size()) {
    throw std::invalid_argument("minimize_bounded_lbfgs: x0, lower and upper differ in size");
  }
  LBFGSpp::LBFGSBParam<double> param;
  param.m = options.memory;
  param.epsilon = options.gradient_tolerance;
  param.epsilon_rel = 0.0;  // scipy's pgtol is absolute
  param.past = options.function_tolerance > 0.0 ? 1 : 0;
  param.delta = options.function_tolerance;
  param.max_iterations = options.max_iterations;
  param.max_linesearch = options.max_line_search_steps;
  param.ftol = options.armijo;
  param.wolfe = options.wolfe;
  LBFGSpp::LBFGSBSolver<double, GuardedLineSearch> solver(param);  // throws std::invalid_argument on bad options

  LbfgsResult r;
  r.x = x0.cwiseMax(lower).cwiseMin(upper);
  r.value = std::numeric_limits<double>::infinity();
  GuardedObjective guarded(f, r);
  {
    Eigen::VectorXd g(x0.size());
    guarded(r.x, g);  // the start: is there anything to optimise?
  }
  if (!std::isfinite(r.value)) return r;

  Eigen::VectorXd x = r.x;
  double fx = 0.0;
  try {
    r.iterations = solver.minimize(guarded, x, fx, lower, upper);
    if (!std::isfinite(fx)) {  // ended on an undefined point (zero gradient there looks converged)
      r.status = LbfgsStatus::kLineSearchFailed;
      r.message = "the line search ended where the objective is not finite";
    } else {
      r.status = r.iterations < options.max_iterations ? LbfgsStatus::kConverged : LbfgsStatus::kMaxIterations;
    }
  } catch (const std::logic_error& e) {  // "the moving direction does not decrease the objective"
    r.status = LbfgsStatus::kLineSearchFailed;
    r.message = e.what();
  } catch (const std::runtime_error& e) {  // line-search step limits, too many trials
    r.status = LbfgsStatus::kLineSearchFailed;
    r.message = e.what();
  }
  r.converged = r.status == LbfgsStatus::kConverged;
  return r;
}

}  // namespace foresight::predictor
