// The bounded L-BFGS (LBFGS++ behind minimize_bounded_lbfgs) on textbook problems: unconstrained
// Rosenbrock and a bound-active quadratic; and its adapter: undefined regions, a failing line
// search (LBFGS++ throws) and an undefined start end with a status and the best point, not a throw.
#include "foresight/predictor/lbfgs.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace foresight::predictor;

namespace {
// Rosenbrock's valley: minimum 0 at (1, 1).
const Objective rosenbrock = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
  const double a = 1.0 - x[0], b = x[1] - x[0] * x[0];
  g.resize(2);
  g[0] = -2.0 * a - 400.0 * x[0] * b;
  g[1] = 200.0 * b;
  return a * a + 100.0 * b * b;
};
}  // namespace

TEST(BoundedLbfgs, minimizesRosenbrockInsideWideBounds) {
  LbfgsOptions o;
  o.function_tolerance = 0.0;
  o.gradient_tolerance = 1e-8;
  const LbfgsResult r = minimize_bounded_lbfgs(rosenbrock, Eigen::Vector2d(-1.2, 1.0), Eigen::Vector2d(-5, -5),
                                               Eigen::Vector2d(5, 5), o);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.x[0], 1.0, 1e-6);
  EXPECT_NEAR(r.x[1], 1.0, 1e-6);
  EXPECT_LT(r.iterations, 100);
}

TEST(BoundedLbfgs, stopsOnTheActiveBound) {
  // Minimum at (3, -2); the box [-1, 1]^2 holds it at (1, -1).
  const Objective quadratic = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g.resize(2);
    g[0] = 2.0 * (x[0] - 3.0) + 0.5 * (x[1] + 2.0);
    g[1] = 4.0 * (x[1] + 2.0) + 0.5 * (x[0] - 3.0);
    return (x[0] - 3.0) * (x[0] - 3.0) + 2.0 * (x[1] + 2.0) * (x[1] + 2.0) + 0.5 * (x[0] - 3.0) * (x[1] + 2.0);
  };
  const LbfgsResult r = minimize_bounded_lbfgs(quadratic, Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(-1, -1),
                                               Eigen::Vector2d(1, 1));
  EXPECT_TRUE(r.converged);
  EXPECT_DOUBLE_EQ(r.x[0], 1.0);
  EXPECT_DOUBLE_EQ(r.x[1], -1.0);
}

TEST(BoundedLbfgs, projectsTheStartIntoTheBoxAndSurvivesUndefinedRegions) {
  // f is undefined (infinite) for x > 0.5; the minimum of (x - 2)^2 on [-3, 0.5] is 0.5.
  const Objective f = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g.resize(1);
    g[0] = 2.0 * (x[0] - 2.0);
    return x[0] > 0.5 ? INFINITY : (x[0] - 2.0) * (x[0] - 2.0);
  };
  Eigen::VectorXd x0(1), lo(1), hi(1);
  x0 << -10.0;
  lo << -3.0;
  hi << 3.0;
  const LbfgsResult r = minimize_bounded_lbfgs(f, x0, lo, hi);
  EXPECT_GE(r.x[0], -3.0);
  EXPECT_LE(r.x[0], 0.5);
  EXPECT_GT(r.x[0], 0.4);
}

TEST(BoundedLbfgs, aFailingLineSearchReturnsTheBestPointWithAStatus) {
  // The reported gradient has the wrong sign: every "descent" direction goes uphill, so LBFGS++'s
  // line search throws; the adapter returns the start, the best point it evaluated.
  int calls = 0;
  const Objective f = [&calls](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    ++calls;
    g.resize(2);
    g = -2.0 * x;
    return x.squaredNorm();
  };
  const Eigen::Vector2d x0(1.0, -0.5);
  LbfgsResult r;
  ASSERT_NO_THROW(r = minimize_bounded_lbfgs(f, x0, Eigen::Vector2d(-5, -5), Eigen::Vector2d(5, 5)));
  EXPECT_EQ(r.status, LbfgsStatus::kLineSearchFailed) << status_name(r.status);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.message.empty());
  EXPECT_EQ(r.x, Eigen::VectorXd(x0));
  EXPECT_DOUBLE_EQ(r.value, 1.25);
  EXPECT_EQ(r.evaluations, calls);
}

TEST(BoundedLbfgs, anUndefinedStartIsReportedNotOptimised) {
  const Objective f = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g.setZero(x.size());
    return std::nan("");
  };
  const LbfgsResult r = minimize_bounded_lbfgs(f, Eigen::Vector2d(7.0, 0.0), Eigen::Vector2d(-1, -1),
                                               Eigen::Vector2d(1, 1));
  EXPECT_EQ(r.status, LbfgsStatus::kNonFiniteStart);
  EXPECT_FALSE(std::isfinite(r.value));
  EXPECT_EQ(r.x, Eigen::VectorXd(Eigen::Vector2d(1.0, 0.0)));  // the projected start
  EXPECT_EQ(r.evaluations, 1);
}

TEST(BoundedLbfgs, theIterationLimitIsAStatusToo) {
  LbfgsOptions o;
  o.max_iterations = 3;
  o.function_tolerance = 0.0;
  const LbfgsResult r = minimize_bounded_lbfgs(rosenbrock, Eigen::Vector2d(-1.2, 1.0), Eigen::Vector2d(-5, -5),
                                               Eigen::Vector2d(5, 5), o);
  EXPECT_EQ(r.status, LbfgsStatus::kMaxIterations);
  EXPECT_LT(r.value, 24.2);  // below the start's value
}
