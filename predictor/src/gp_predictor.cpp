#include "foresight/predictor/gp_predictor.hpp"

#include "predict_common.hpp"

#include <array>
#include <cmath>

namespace foresight::predictor {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Copies the used part of the track (the last `history` samples) into t and two columns.
template <typename Pick>
void extract(const Track& track, int history, Eigen::VectorXd& t, Eigen::VectorXd& a, Eigen::VectorXd& b, Pick pick) {
  // history 0: the newest kDefaultGpHistory samples (an exact GP is O(n^3): a 1,000-sample track
  // took 21 s per prediction; issue 12, item 10)
  const size_t window = history > 0 ? static_cast<size_t>(history) : static_cast<size_t>(kDefaultGpHistory);
  const size_t n = std::min(track.size(), window);
  const size_t first = track.size() - n;
  t.resize(static_cast<Eigen::Index>(n));
  a.resize(t.size());
  b.resize(t.size());
  for (size_t i = 0; i < n; ++i) {
    const KinematicState& s = track[first + i];
    t[static_cast<Eigen::Index>(i)] = s.t;
    pick(s, a[static_cast<Eigen::Index>(i)], b[static_cast<Eigen::Index>(i)]);
  }
}

/// Fits (or, with fixed hyperparameters, only conditions) one series' GP.
FitResult fit_or_condition(GaussianProcess& gp, const std::optional<GpHyperparameters>& fixed, const FitOptions& fit,
                           const char* method, const char* series) {
  if (fixed) {
    if (!std::isfinite(gp.condition(*fixed))) {
      throw GpError(std::string(method) + ": the " + series + " kernel matrix is not positive definite");
    }
    return {*fixed, gp.log_marginal_likelihood(), 1, 1, true, LbfgsStatus::kConverged};
  }
  return fit_series(gp, fit);
}

/// Shared by GP-indirect (v, psi) and GP-direct (x, y): sets both series on `t`, fits or
/// conditions each, and predicts both means at `times`.
void fit_and_predict_pair(GaussianProcess& ga, GaussianProcess& gb, const Eigen::VectorXd& t, const Eigen::VectorXd& a,
                          const Eigen::VectorXd& b, const std::optional<GpHyperparameters>& fixed_a,
                          const std::optional<GpHyperparameters>& fixed_b, const FitOptions& fit, const char* method,
                          const char* series_a, const char* series_b, const std::vector<double>& times,
                          std::array<FitResult, 2>* fits, Eigen::VectorXd* ts, Eigen::VectorXd* mean_a,
                          Eigen::VectorXd* mean_b) {
  ga.set_data(t, a);
  gb.set_data(t, b);
  (*fits)[0] = fit_or_condition(ga, fixed_a, fit, method, series_a);
  (*fits)[1] = fit_or_condition(gb, fixed_b, fit, method, series_b);
  *ts = Eigen::Map<const Eigen::VectorXd>(times.data(), static_cast<Eigen::Index>(times.size()));
  mean_a->resize(ts->size());
  mean_b->resize(ts->size());
  ga.predict(*ts, *mean_a);
  gb.predict(*ts, *mean_b);
}

}  // namespace

void unwrap_angles(Eigen::Ref<Eigen::VectorXd> psi) {
  for (Eigen::Index i = 1; i < psi.size(); ++i) {
    const double d = psi[i] - psi[i - 1];
    psi[i] -= 2.0 * kPi * std::round(d / (2.0 * kPi));
  }
}

GpIndirectPredictor::GpIndirectPredictor(const PredictorOptions& options)
    : options_(options), gp_v_(options.gp), gp_psi_(options.gp) {}

Track GpIndirectPredictor::predict(const Track& track, const std::vector<double>& times) {
  check_predict_inputs(name(), track, times);
  extract(track, options_.history, t_, a_, b_, [](const KinematicState& s, double& v, double& psi) {
    v = s.v;
    psi = s.psi;
  });
  unwrap_angles(b_);
  // Continue on the branch of the last observed heading.
  b_.array() += track.back().psi - b_[b_.size() - 1];
  fit_and_predict_pair(gp_v_, gp_psi_, t_, a_, b_, options_.speed, options_.heading, options_.fit, name(), "speed",
                       "heading", times, &fits_, &ts_, &mean_a_, &mean_b_);

  return integrate_forward_euler(track.back(), times, mean_a_.data(), mean_b_.data());
}

GpDirectPredictor::GpDirectPredictor(const PredictorOptions& options)
    : options_(options), gp_x_(options.gp), gp_y_(options.gp) {}

Track GpDirectPredictor::predict(const Track& track, const std::vector<double>& times) {
  check_predict_inputs(name(), track, times);
  extract(track, options_.history, t_, a_, b_, [](const KinematicState& s, double& x, double& y) {
    x = s.x;
    y = s.y;
  });
  fit_and_predict_pair(gp_x_, gp_y_, t_, a_, b_, options_.x, options_.y, options_.fit, name(), "x", "y", times,
                       &fits_, &ts_, &mean_a_, &mean_b_);

  // v and psi from the displacement since the previous point (the last observation for k = 0);
  // a standing vehicle keeps its heading.
  return rows_from_positions(track.back(), times, mean_a_.data(), mean_b_.data());
}

}  // namespace foresight::predictor
