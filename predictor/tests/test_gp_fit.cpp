// Hyperparameter fits, the offline multi-series LML (dense blocks vs CHOLMOD) and online
// conditioning with fixed hyperparameters.
#include "foresight/predictor/gp_fit.hpp"
#include "foresight/predictor/gp_predictor.hpp"

#include "track_builders.hpp"

#include "foresight/common/random.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace foresight;
using namespace foresight::predictor;
using namespace foresight::predictor::testing;

namespace {

/// Speed-like series: a ramp, a wave and noise, `n` samples every 0.1 s from t0.
Series noisy_series(RandomStream& rng, int n, double t0) {
  Series s;
  s.t = Eigen::VectorXd::LinSpaced(n, t0, t0 + 0.1 * (n - 1));
  s.y.resize(n);
  const double slope = rng.uniform(-1.0, 1.0), amp = rng.uniform(0.0, 0.5), freq = rng.uniform(0.5, 3.0);
  for (int i = 0; i < n; ++i) {
    s.y[i] = 20.0 + slope * s.t[i] + amp * std::sin(freq * s.t[i]) + 0.02 * rng.normal();
  }
  return s;
}

std::vector<Series> many_series(int count, uint64_t seed) {
  RandomStream rng(seed);
  std::vector<Series> out;
  for (int i = 0; i < count; ++i) out.push_back(noisy_series(rng, 10 + i % 15, rng.uniform(0.0, 50.0)));
  return out;
}

}  // namespace

TEST(GpFit, startPointsAreDeterministicAndInsideTheLogBounds) {
  FitOptions o;
  o.restarts = 5;
  o.seed = 7;
  const auto a = start_points(o), b = start_points(o);
  ASSERT_EQ(a.size(), 6u);
  EXPECT_EQ(a[0], o.initial.to_log());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i], b[i]);
    for (int j = 0; j < 4; ++j) {
      EXPECT_GE(a[i][j], std::log(1e-5));
      EXPECT_LE(a[i][j], std::log(1e5));
    }
  }
  o.seed = 8;
  EXPECT_NE(start_points(o)[1], a[1]);
}

TEST(GpFit, defaultFitIsNoWorseThanOneStartAndMostlyReachesAThirtyStartOptimum) {
  // The LML of such short series is multi-modal (RBF vs noise, two length scales), so a few
  // starts cannot always find the best of thirty; they must never be worse than the single start
  // scikit-learn makes by default.
  RandomStream rng(3);
  int within = 0;
  for (int k = 0; k < 10; ++k) {
    const Series s = noisy_series(rng, 20, 0.0);
    GaussianProcess gp;
    gp.set_data(s.t, s.y);
    const FitResult fast = fit_series(gp);
    FitOptions one;
    one.restarts = 0;
    GaussianProcess single;
    single.set_data(s.t, s.y);
    const FitResult first = fit_series(single, one);
    FitOptions thorough;
    thorough.restarts = 29;
    thorough.lbfgs.gradient_tolerance = 1e-9;
    thorough.lbfgs.function_tolerance = 0.0;
    GaussianProcess reference;
    reference.set_data(s.t, s.y);
    const FitResult best = fit_series(reference, thorough);
    EXPECT_GE(fast.log_marginal_likelihood, first.log_marginal_likelihood - 1e-12) << "series " << k;
    EXPECT_GT(fast.log_marginal_likelihood, best.log_marginal_likelihood - 0.2) << "series " << k;
    EXPECT_LT(fast.log_marginal_likelihood, best.log_marginal_likelihood + 1e-6) << "series " << k;
    within += fast.log_marginal_likelihood > best.log_marginal_likelihood - 1e-3 ? 1 : 0;
    // The fitted object is left conditioned on the optimum it reports.
    EXPECT_TRUE(gp.conditioned());
    EXPECT_DOUBLE_EQ(gp.log_marginal_likelihood(), fast.log_marginal_likelihood);
  }
  EXPECT_GE(within, 9);
}

TEST(GpFit, convergedOptimumHasAZeroProjectedGradient) {
  RandomStream rng(9);
  const Series s = noisy_series(rng, 20, 0.0);
  GaussianProcess gp;
  gp.set_data(s.t, s.y);
  FitOptions o;
  o.lbfgs.gradient_tolerance = 1e-6;
  o.lbfgs.function_tolerance = 0.0;
  const FitResult r = fit_series(gp, o);
  EXPECT_TRUE(r.converged);
  LogParameters g;
  gp.condition(r.hyperparameters, &g);
  const LogParameters p = r.hyperparameters.to_log(), lo = o.bounds.lower.to_log(), hi = o.bounds.upper.to_log();
  for (int j = 0; j < 4; ++j) {
    const bool held = (p[j] <= lo[j] + 1e-12 && g[j] < 0.0) || (p[j] >= hi[j] - 1e-12 && g[j] > 0.0);
    if (!held) {
      EXPECT_NEAR(g[j], 0.0, 1e-5) << "parameter " << j;
    }
  }
}

TEST(MultiSeriesLml, denseBlocksAndCholmodAgreeOnValueAndGradient) {
  const std::vector<Series> series = many_series(60, 11);
  auto dense = make_multi_series_lml(series, LmlBackend::kDenseBlocks);
  auto sparse = make_multi_series_lml(series, LmlBackend::kCholmod);
  EXPECT_EQ(dense->sample_count(), sparse->sample_count());
  for (const GpHyperparameters& h : {GpHyperparameters{1.0, 1.0, 1.0, 1.0}, GpHyperparameters{0.3, 2.0, 0.5, 0.01},
                                     GpHyperparameters{1e-3, 10.0, 2.0, 1e-4}}) {
    LogParameters gd, gs;
    const double ld = dense->evaluate(h, &gd);
    const double ls = sparse->evaluate(h, &gs);
    EXPECT_NEAR(ld, ls, 1e-8 * std::abs(ld));
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(gd[j], gs[j], 1e-7 * std::max(1.0, std::abs(gd[j]))) << "parameter " << j;
  }
}

TEST(MultiSeriesLml, equalsTheSumOfPerSeriesLmlAndHasACorrectGradient) {
  const std::vector<Series> series = many_series(8, 5);
  const GpHyperparameters h{0.5, 1.5, 0.7, 0.05};
  double sum = 0.0;
  for (const Series& s : series) {
    GaussianProcess gp;
    gp.set_data(s.t, s.y);
    sum += gp.condition(h);
  }
  auto sparse = make_multi_series_lml(series, LmlBackend::kCholmod);
  LogParameters g;
  EXPECT_NEAR(sparse->evaluate(h, &g), sum, 1e-9 * std::abs(sum));
  const double eps = 1e-4;
  for (int j = 0; j < 4; ++j) {
    LogParameters up = h.to_log(), down = h.to_log();
    up[j] += eps;
    down[j] -= eps;
    const double numeric = (sparse->evaluate(GpHyperparameters::from_log(up), nullptr) -
                            sparse->evaluate(GpHyperparameters::from_log(down), nullptr)) / (2.0 * eps);
    EXPECT_NEAR(g[j], numeric, 1e-5 * std::max(1.0, std::abs(numeric))) << "parameter " << j;
  }
}

TEST(MultiSeriesLml, sharedFitIsTheSameWithBothBackends) {
  const std::vector<Series> series = many_series(40, 21);
  auto dense = make_multi_series_lml(series, LmlBackend::kDenseBlocks);
  auto sparse = make_multi_series_lml(series, LmlBackend::kCholmod);
  FitOptions o;
  o.restarts = 1;
  const FitResult a = fit_shared(*dense, o);
  const FitResult b = fit_shared(*sparse, o);
  EXPECT_NEAR(a.log_marginal_likelihood, b.log_marginal_likelihood, 1e-6 * std::abs(a.log_marginal_likelihood));
  EXPECT_NEAR(std::log(a.hyperparameters.length_scale), std::log(b.hyperparameters.length_scale), 1e-3);
  EXPECT_NEAR(std::log(a.hyperparameters.noise_variance), std::log(b.hyperparameters.noise_variance), 1e-3);
}

TEST(MultiSeriesLml, rejectsEmptyAndMismatchedSeries) {
  EXPECT_THROW(make_multi_series_lml({}, LmlBackend::kCholmod), GpError);
  Series bad;
  bad.t = Eigen::VectorXd::Zero(3);
  bad.y = Eigen::VectorXd::Zero(2);
  EXPECT_THROW(make_multi_series_lml({bad}, LmlBackend::kDenseBlocks), GpError);
}

TEST(OnlineConditioning, equalsAFreshPosteriorWithTheSameHyperparameters) {
  // Generate: one predictor reused over a scene of vehicles with different window lengths.
  PredictorOptions o;
  o.speed = GpHyperparameters{0.05, 0.4, 0.8, 0.01};
  o.heading = GpHyperparameters{0.01, 0.2, 1.2, 0.001};
  GpIndirectPredictor online(o);
  for (int vehicle = 0; vehicle < 12; ++vehicle) {
    const Track track = lane_change_track(12 + vehicle % 9, 0.1, 18.0 + vehicle, 0.3 * (vehicle % 3 - 1),
                                          0.05 * (vehicle % 4), 0.2 * vehicle, 2.0);
    const std::vector<double> times = horizon_times(track, 4.0);
    const Track p = online.predict(track, times);

    // Check: a fresh GP per series with the same hyperparameters gives the same posterior.
    Eigen::VectorXd t(static_cast<Eigen::Index>(track.size())), v(t.size()), psi(t.size());
    for (size_t i = 0; i < track.size(); ++i) {
      t[static_cast<Eigen::Index>(i)] = track[i].t;
      v[static_cast<Eigen::Index>(i)] = track[i].v;
      psi[static_cast<Eigen::Index>(i)] = track[i].psi;
    }
    GaussianProcess fresh_v, fresh_psi;
    fresh_v.set_data(t, v);
    fresh_psi.set_data(t, psi);
    fresh_v.condition(*o.speed);
    fresh_psi.condition(*o.heading);
    const Eigen::Map<const Eigen::VectorXd> ts(times.data(), static_cast<Eigen::Index>(times.size()));
    const GpPrediction pv = fresh_v.predict(ts), ppsi = fresh_psi.predict(ts);
    ASSERT_EQ(p.size(), times.size());
    for (size_t k = 0; k < p.size(); ++k) {
      EXPECT_NEAR(p[k].v, pv.mean[static_cast<Eigen::Index>(k)], 1e-12);
      EXPECT_NEAR(p[k].psi, ppsi.mean[static_cast<Eigen::Index>(k)], 1e-12);
    }
    EXPECT_NEAR(online.speed_gp().log_marginal_likelihood(), fresh_v.log_marginal_likelihood(), 1e-12);
  }
}

TEST(OnlineConditioning, withTheFittedHyperparametersReproducesThePerVehicleFit) {
  const Track track = lane_change_track(20, 0.1, 20.0, 0.5, 0.04, 0.5, 2.0);
  const std::vector<double> times = horizon_times(track, 4.0);
  GpIndirectPredictor fitted;
  const Track a = fitted.predict(track, times);
  PredictorOptions o;
  o.speed = fitted.last_fits()[0].hyperparameters;
  o.heading = fitted.last_fits()[1].hyperparameters;
  GpIndirectPredictor online(o);
  const Track b = online.predict(track, times);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(a[k].x, b[k].x, 1e-9);
    EXPECT_NEAR(a[k].y, b[k].y, 1e-9);
  }
}
