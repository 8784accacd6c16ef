// GaussianProcess: LML against a hand computation, analytic gradient against central differences,
// jitter, variance clipping and normalisation.
#include "foresight/predictor/gaussian_process.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace foresight::predictor;

namespace {

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd r(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) r[i++] = x;
  return r;
}

double lml_at(GaussianProcess& gp, const LogParameters& p) { return gp.condition(GpHyperparameters::from_log(p)); }

void expect_gradient_matches(GaussianProcess& gp, const GpHyperparameters& h) {
  LogParameters g;
  gp.condition(h, &g);
  const LogParameters p = h.to_log();
  const double eps = 1e-4;
  for (int j = 0; j < GpHyperparameters::kCount; ++j) {
    LogParameters up = p, down = p;
    up[j] += eps;
    down[j] -= eps;
    const double numeric = (lml_at(gp, up) - lml_at(gp, down)) / (2.0 * eps);
    EXPECT_NEAR(g[j], numeric, 1e-5 * std::max(1.0, std::abs(numeric))) << "parameter " << j;
  }
}

}  // namespace

TEST(GaussianProcess, lmlMatchesHandComputedTwoPointCase) {
  // Generate: t = {0, 2} (centred to {-1, 1}), y = {1, 3}, no normalisation or alpha.
  GpOptions o;
  o.time_origin = TimeOrigin::kMean;
  o.normalization = Normalization::kNone;
  o.alpha = 0.0;
  GaussianProcess gp(o);
  gp.set_data(vec({0.0, 2.0}), vec({1.0, 3.0}));
  const GpHyperparameters h{0.5, 2.0, 1.5, 0.1};
  const double lml = gp.condition(h);

  // Check: K = [[a, b], [b, a]] with a = 0.5*1 + 2 + 0.1 = 2.6, b = 0.5*(-1)(1) + 2 exp(-4/4.5).
  const double a = 0.5 + 2.0 + 0.1;
  const double b = -0.5 + 2.0 * std::exp(-4.0 / (2.0 * 1.5 * 1.5));
  const double det = a * a - b * b;
  // y^T K^{-1} y with K^{-1} = [[a, -b], [-b, a]] / det.
  const double quad = (a * 1.0 + a * 9.0 - 2.0 * b * 3.0) / det;
  const double expected = -0.5 * quad - 0.5 * std::log(det) - std::log(2.0 * 3.14159265358979323846);
  EXPECT_NEAR(lml, expected, 1e-12);
}

TEST(GaussianProcess, lmlGradientMatchesCentralDifferencesForAllHyperparameters) {
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(20, 0.0, 1.9);
  Eigen::VectorXd y(20);
  for (int i = 0; i < 20; ++i) y[i] = 25.0 + 0.8 * t[i] + 0.3 * std::sin(3.0 * t[i]) + 0.01 * std::cos(17.0 * i);
  for (TimeOrigin origin : {TimeOrigin::kFirst, TimeOrigin::kMean, TimeOrigin::kAbsolute}) {
    for (Normalization n : {Normalization::kNone, Normalization::kMean, Normalization::kMeanStd}) {
      GpOptions o;
      o.normalization = n;
      o.time_origin = origin;
      SCOPED_TRACE("time origin " + std::to_string(static_cast<int>(origin)) + ", normalisation " +
                   std::to_string(static_cast<int>(n)));
      GaussianProcess gp(o);
      gp.set_data(t.array() - 0.5, y);  // t0 = -0.5, 0.45 and 0: the three origins differ
      expect_gradient_matches(gp, {1.0, 1.0, 1.0, 1.0});
      expect_gradient_matches(gp, {0.3, 2.5, 0.4, 0.02});
      expect_gradient_matches(gp, {5.0, 0.1, 3.0, 1e-3});
    }
  }
}

TEST(GaussianProcess, posteriorInterpolatesTrainingPointsWithSmallNoise) {
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(10, 0.0, 0.9);
  const Eigen::VectorXd y = (t.array() * 2.0).sin();
  GpOptions o;
  o.time_origin = TimeOrigin::kMean;  // the set-up this test had before the default origin changed
  GaussianProcess gp(o);
  gp.set_data(t, y);
  gp.condition({0.1, 1.0, 0.5, 1e-8});
  const GpPrediction p = gp.predict(t);
  for (int i = 0; i < 10; ++i) {
    EXPECT_NEAR(p.mean[i], y[i], 1e-5);
    EXPECT_GE(p.variance[i], 0.0);
    EXPECT_LT(p.variance[i], 1e-6);
  }
}

TEST(GaussianProcess, negativePredictiveVariancesAreClippedToZero) {
  // Noise-free and duplicated inputs: prior - |L^{-1} k_*|^2 is 0 up to round-off, often negative.
  GpOptions o;
  o.alpha = 0.0;
  GaussianProcess gp(o);
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(15, 0.0, 1.4);
  gp.set_data(t, (t.array() * 1.3).cos());
  gp.condition({1e5, 1e5, 10.0, 1e-5});
  Eigen::VectorXd mean(15), var;
  gp.predict(t, mean, &var);
  EXPECT_GE(var.minCoeff(), 0.0);
}

TEST(GaussianProcess, jitterEscalatesOnSingularKernelMatrix) {
  // Generate: duplicated times and zero noise make K exactly singular.
  GpOptions o;
  o.alpha = 0.0;
  GaussianProcess gp(o);
  gp.set_data(vec({0.0, 0.0, 1.0, 1.0}), vec({1.0, 1.0, 2.0, 2.0}));
  const double lml = gp.condition({1.0, 1.0, 1.0, 0.0});
  // Check: a finite LML with a positive jitter, and a usable posterior.
  EXPECT_TRUE(std::isfinite(lml));
  EXPECT_GT(gp.jitter(), 0.0);
  EXPECT_TRUE(gp.conditioned());
  EXPECT_NEAR(gp.predict(vec({1.0})).mean[0], 2.0, 1e-3);
}

TEST(GaussianProcess, normalizeYEqualsManualScaling) {
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(12, 3.0, 4.1);
  const Eigen::VectorXd y = 30.0 + 2.0 * (t.array() * 4.0).sin();
  const GpHyperparameters h{0.2, 1.3, 0.3, 0.01};
  GaussianProcess normalised;  // kMeanStd
  normalised.set_data(t, y);
  normalised.condition(h);
  GpOptions raw_options;
  raw_options.normalization = Normalization::kNone;
  GaussianProcess raw(raw_options);
  const double mean = y.mean(), sd = std::sqrt((y.array() - mean).square().mean());
  raw.set_data(t, (y.array() - mean) / sd);
  raw.condition(h);
  const Eigen::VectorXd ts = Eigen::VectorXd::LinSpaced(5, 4.2, 5.0);
  const GpPrediction a = normalised.predict(ts), b = raw.predict(ts);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(a.mean[i], mean + sd * b.mean[i], 1e-10);
    EXPECT_NEAR(a.variance[i], sd * sd * b.variance[i], 1e-10);
  }
  EXPECT_NEAR(normalised.log_marginal_likelihood(), raw.log_marginal_likelihood(), 1e-10);
}

TEST(GaussianProcess, constantSeriesIsPredictedExactly) {
  GaussianProcess gp;
  const Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(20, 0.0, 1.9);
  gp.set_data(t, Eigen::VectorXd::Constant(20, 0.25));
  ASSERT_TRUE(std::isfinite(gp.condition({1e-5, 1e-5, 1.0, 1e-5})));
  EXPECT_DOUBLE_EQ(gp.predict(Eigen::VectorXd::Constant(1, 6.0)).mean[0], 0.25);
}

TEST(GaussianProcess, rejectsMismatchedOrNonFiniteData) {
  GaussianProcess gp;
  EXPECT_THROW(gp.set_data(vec({0.0, 1.0}), vec({1.0})), GpError);
  EXPECT_THROW(gp.set_data(vec({0.0, 1.0}), vec({1.0, NAN})), GpError);
  EXPECT_THROW(gp.predict(vec({1.0})), GpError);
}
