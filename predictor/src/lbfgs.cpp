#include "foresight/predictor/lbfgs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace foresight::predictor {

namespace {

Eigen::VectorXd project(const Eigen::VectorXd& x, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  return x.cwiseMax(lo).cwiseMin(hi);
}

/// A variable is held when it sits on a bound and the gradient pushes it outwards.
void free_mask(const Eigen::VectorXd& x, const Eigen::VectorXd& g, const Eigen::VectorXd& lo,
               const Eigen::VectorXd& hi, Eigen::VectorXd& mask) {
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const bool held = (x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0);
    mask[i] = held ? 0.0 : 1.0;
  }
}

}  // namespace

LbfgsResult minimize_bounded_lbfgs(const Objective& f, const Eigen::VectorXd& x0, const Eigen::VectorXd& lower,
                                   const Eigen::VectorXd& upper, const LbfgsOptions& options) {
  const Eigen::Index n = x0.size();
  LbfgsResult r;
  r.x = project(x0, lower, upper);
  Eigen::VectorXd g(n), g_new(n), x_new(n), d(n), mask(n), q(n);
  r.value = f(r.x, g);
  r.evaluations = 1;
  if (!std::isfinite(r.value)) return r;

  const int m = std::max(1, options.memory);
  std::vector<Eigen::VectorXd> s_hist, y_hist;
  std::vector<double> rho;
  std::vector<double> a(static_cast<size_t>(m));

  for (r.iterations = 0; r.iterations < options.max_iterations; ++r.iterations) {
    free_mask(r.x, g, lower, upper, mask);
    const Eigen::VectorXd pg = g.cwiseProduct(mask);
    if (pg.lpNorm<Eigen::Infinity>() <= options.gradient_tolerance) {
      r.converged = true;
      return r;
    }
    // Two-loop recursion on the free subspace; pairs without positive curvature there are skipped.
    q = pg;
    const int k = static_cast<int>(s_hist.size());
    int newest = -1;
    for (int i = k - 1; i >= 0; --i) {
      const size_t u = static_cast<size_t>(i);
      const double sy = s_hist[u].cwiseProduct(mask).dot(y_hist[u]);
      rho[u] = sy > 1e-10 * y_hist[u].cwiseProduct(mask).squaredNorm() && sy > 0.0 ? 1.0 / sy : 0.0;
      if (rho[u] == 0.0) continue;
      if (newest < 0) newest = i;
      a[u] = rho[u] * s_hist[u].cwiseProduct(mask).dot(q);
      q -= a[u] * y_hist[u].cwiseProduct(mask);
    }
    if (newest >= 0) {
      const size_t u = static_cast<size_t>(newest);
      q *= 1.0 / (rho[u] * y_hist[u].cwiseProduct(mask).squaredNorm());
    }
    for (int i = 0; i < k; ++i) {
      const size_t u = static_cast<size_t>(i);
      if (rho[u] == 0.0) continue;
      const double b = rho[u] * y_hist[u].cwiseProduct(mask).dot(q);
      q += (a[u] - b) * s_hist[u].cwiseProduct(mask);
    }
    d = -q.cwiseProduct(mask);
    if (!(d.dot(g) < 0.0) || !d.allFinite()) {  // not a descent direction: forget the curvature
      s_hist.clear();
      y_hist.clear();
      rho.clear();
      d = -pg;
    }
    double step = 1.0;
    if (s_hist.empty()) {
      const double dmax = d.lpNorm<Eigen::Infinity>();
      if (dmax > options.max_first_step) step = options.max_first_step / dmax;
    }

    // Armijo backtracking along the projected path P(x + step d).
    bool accepted = false;
    double f_new = 0.0;
    for (int ls = 0; ls < options.max_line_search_steps; ++ls, step *= 0.5) {
      x_new = project(r.x + step * d, lower, upper);
      const double decrease = g.dot(x_new - r.x);
      if (!(decrease < 0.0)) break;  // the projection killed the step
      f_new = f(x_new, g_new);
      ++r.evaluations;
      if (std::isfinite(f_new) && f_new <= r.value + options.armijo * decrease) {
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      if (!s_hist.empty()) {  // retry once along the steepest descent before giving up
        s_hist.clear();
        y_hist.clear();
        rho.clear();
        continue;
      }
      return r;
    }

    Eigen::VectorXd s = x_new - r.x;
    Eigen::VectorXd y = g_new - g;
    const double sy = s.dot(y);
    if (sy > 1e-10 * y.squaredNorm()) {
      if (static_cast<int>(s_hist.size()) == m) {
        s_hist.erase(s_hist.begin());
        y_hist.erase(y_hist.begin());
        rho.erase(rho.begin());
      }
      s_hist.push_back(std::move(s));
      y_hist.push_back(std::move(y));
      rho.push_back(0.0);
    }
    const double f_old = r.value;
    r.x = x_new;
    r.value = f_new;
    g = g_new;
    const double scale = std::max({std::abs(f_old), std::abs(f_new), 1.0});
    if ((f_old - f_new) / scale <= options.function_tolerance) {
      r.converged = true;
      ++r.iterations;
      return r;
    }
  }
  return r;
}

}  // namespace foresight::predictor
