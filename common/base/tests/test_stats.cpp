// The evaluation's 95 % intervals (foresight/common/stats.hpp) against values computed by hand
// (Wilson's formula; mean ± 1.96 s / sqrt(n)).
#include "foresight/common/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace foresight::stats;

TEST(Stats, WilsonIntervalOfAShare) {
  // 0 of 10: not empty, [0, z^2 / (n + z^2)] = [0, 0.2775]
  const Interval none = wilson(0, 10);
  EXPECT_DOUBLE_EQ(none.lo, 0.0);
  EXPECT_NEAR(none.hi, 0.27753, 1e-5);
  // 5 of 10: symmetric around 0.5
  const Interval half = wilson(5, 10);
  EXPECT_NEAR(half.lo, 0.23659, 1e-5);
  EXPECT_NEAR(half.hi, 0.76341, 1e-5);
  // 10 of 10 mirrors 0 of 10
  const Interval all = wilson(10, 10);
  EXPECT_NEAR(all.lo, 1 - none.hi, 1e-12);
  EXPECT_DOUBLE_EQ(all.hi, 1.0);
  // 20 of 200 (a 200-episode cell with C = 10 %)
  const Interval cell = wilson(20, 200);
  EXPECT_NEAR(cell.lo, 0.06567, 1e-5);
  EXPECT_NEAR(cell.hi, 0.14941, 1e-5);
  EXPECT_DOUBLE_EQ(wilson(0, 0).hi, 0.0);
}

TEST(Stats, MeanAndItsIntervalFromValuesOrSums) {
  const std::vector<double> v{400, 410, 420, 430, 440};
  const MeanSd a = mean_sd(v);
  EXPECT_EQ(a.n, 5);
  EXPECT_DOUBLE_EQ(a.mean, 420);
  EXPECT_NEAR(a.sd, 15.8113883, 1e-6);  // sqrt(250)
  double sum = 0, sq = 0;
  for (double x : v) sum += x, sq += x * x;
  const MeanSd b = mean_sd(5, sum, sq);
  EXPECT_NEAR(b.mean, a.mean, 1e-9);
  EXPECT_NEAR(b.sd, a.sd, 1e-6);
  const Interval i = mean_interval(a);
  EXPECT_NEAR(i.lo, 420 - kZ95 * 15.8113883 / std::sqrt(5.0), 1e-6);
  EXPECT_NEAR(i.hi, 420 + kZ95 * 15.8113883 / std::sqrt(5.0), 1e-6);
  const Interval one = mean_interval(mean_sd(std::vector<double>{7}));
  EXPECT_DOUBLE_EQ(one.lo, 7);
  EXPECT_DOUBLE_EQ(one.hi, 7);
}
