#include "foresight/predictor/gp_fit.hpp"

#include "foresight/common/random.hpp"

#include "cholmod_lml.hpp"

#include <cmath>
#include <limits>

namespace foresight::predictor {

namespace {

/// Runs the bounded L-BFGS from every start on -LML and keeps the best optimum.
template <typename Lml>
FitResult maximise(Lml&& lml, const FitOptions& options) {
  const LogParameters lo = options.bounds.lower.to_log();
  const LogParameters hi = options.bounds.upper.to_log();
  const Eigen::VectorXd lower = lo, upper = hi;
  LogParameters g;
  const Objective objective = [&](const Eigen::VectorXd& x, Eigen::VectorXd& gradient) {
    const double value = lml(GpHyperparameters::from_log(x), &g);
    if (!std::isfinite(value)) return std::numeric_limits<double>::infinity();
    gradient = -g;
    return -value;
  };
  FitResult best;
  best.log_marginal_likelihood = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_x;
  for (const LogParameters& start : start_points(options)) {
    const LbfgsResult r = minimize_bounded_lbfgs(objective, start, lower, upper, options.lbfgs);
    best.evaluations += r.evaluations;
    if (!std::isfinite(r.value)) continue;
    ++best.starts;
    if (-r.value > best.log_marginal_likelihood) {
      best.log_marginal_likelihood = -r.value;
      best.converged = r.converged;
      best.status = r.status;
      best_x = r.x;
    }
  }
  if (best.starts == 0) throw GpError("GP fit: no start point gave a finite log-marginal likelihood");
  best.hyperparameters = GpHyperparameters::from_log(best_x);
  return best;
}

class DenseBlocksLml : public MultiSeriesLml {
 public:
  DenseBlocksLml(const std::vector<Series>& series, const GpOptions& options) {
    blocks_.reserve(series.size());
    for (const Series& s : series) {
      blocks_.emplace_back(options);
      blocks_.back().set_data(s.t, s.y);
      samples_ += static_cast<int>(s.t.size());
    }
  }
  double evaluate(const GpHyperparameters& h, LogParameters* gradient) override {
    double total = 0.0;
    LogParameters g = LogParameters::Zero(), gi;
    for (GaussianProcess& gp : blocks_) {
      const double lml = gp.condition(h, gradient != nullptr ? &gi : nullptr);
      if (!std::isfinite(lml)) return -std::numeric_limits<double>::infinity();
      total += lml;
      if (gradient != nullptr) g += gi;
    }
    if (gradient != nullptr) *gradient = g;
    return total;
  }
  int series_count() const override { return static_cast<int>(blocks_.size()); }
  int sample_count() const override { return samples_; }

 private:
  std::vector<GaussianProcess> blocks_;
  int samples_ = 0;
};

}  // namespace

std::vector<LogParameters> start_points(const FitOptions& options) {
  std::vector<LogParameters> points{options.initial.to_log()};
  const LogParameters lo = options.restart_box.lower.to_log().cwiseMax(options.bounds.lower.to_log());
  const LogParameters hi = options.restart_box.upper.to_log().cwiseMin(options.bounds.upper.to_log());
  RandomStream rng(options.seed, /*stream=*/0x6770);
  for (int r = 0; r < options.restarts; ++r) {
    LogParameters p;
    for (int i = 0; i < GpHyperparameters::kCount; ++i) p[i] = lo[i] <= hi[i] ? rng.uniform(lo[i], hi[i]) : lo[i];
    points.push_back(p);
  }
  return points;
}

FitResult fit_series(GaussianProcess& gp, const FitOptions& options) {
  FitResult r = maximise([&gp](const GpHyperparameters& h, LogParameters* g) { return gp.condition(h, g); }, options);
  r.log_marginal_likelihood = gp.condition(r.hyperparameters);  // leave gp conditioned on the optimum
  return r;
}

const char* backend_name(LmlBackend backend) {
  return backend == LmlBackend::kDenseBlocks ? "dense-blocks" : "cholmod";
}

std::unique_ptr<MultiSeriesLml> make_multi_series_lml(const std::vector<Series>& series, LmlBackend backend,
                                                      const GpOptions& options) {
  if (series.empty()) throw GpError("multi-series LML: no series");
  for (size_t i = 0; i < series.size(); ++i) {
    if (series[i].t.size() != series[i].y.size() || series[i].t.size() == 0) {
      throw GpError("multi-series LML: series " + std::to_string(i) + " has " + std::to_string(series[i].t.size()) +
                    " times and " + std::to_string(series[i].y.size()) + " values");
    }
  }
  if (backend == LmlBackend::kDenseBlocks) return std::make_unique<DenseBlocksLml>(series, options);
  return make_cholmod_lml(series, options);
}

FitResult fit_shared(MultiSeriesLml& objective, const FitOptions& options) {
  return maximise([&objective](const GpHyperparameters& h, LogParameters* g) { return objective.evaluate(h, g); },
                  options);
}

}  // namespace foresight::predictor
