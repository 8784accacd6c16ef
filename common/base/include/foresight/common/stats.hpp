// 95 % confidence intervals for the evaluation's two figures: a share of episodes (C %: Wilson's
// score interval, which stays inside [0, 100] and is not empty at 0 or 100 %) and a mean (DT: the
// normal approximation, mean ± z s / sqrt(n)). foresight-eval writes them into its JSON and
// foresight-report computes them again from the cells' per-episode results, with these functions.
#pragma once

#include <vector>

namespace foresight::stats {

/// z of a two-sided 95 % interval.
constexpr double kZ95 = 1.959963984540054;

struct Interval {
  double lo = 0, hi = 0;
};

/// Wilson score interval of `successes` in `n` trials, as a share in [0, 1]; {0, 0} for n = 0.
Interval wilson(long successes, long n, double z = kZ95);

struct MeanSd {
  long n = 0;
  double mean = 0, sd = 0;  ///< sd: the sample standard deviation (n - 1); 0 for n < 2
};
MeanSd mean_sd(const std::vector<double>& values);
/// From a count, a sum and a sum of squares (what an aggregator keeps).
MeanSd mean_sd(long n, double sum, double sum_sq);

/// mean ± z sd / sqrt(n); {mean, mean} for n < 2.
Interval mean_interval(const MeanSd& m, double z = kZ95);

}  // namespace foresight::stats
