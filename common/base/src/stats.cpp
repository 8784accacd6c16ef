#include "foresight/common/stats.hpp"

#include <algorithm>
#include <cmath>

namespace foresight::stats {

Interval wilson(long successes, long n, double z) {
  if (n <= 0) return {};
  const double p = static_cast<double>(successes) / static_cast<double>(n), nn = static_cast<double>(n);
  const double z2 = z * z, centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / (1 + z2 / nn);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

MeanSd mean_sd(long n, double sum, double sum_sq) {
  MeanSd m;
  m.n = n;
  if (n <= 0) return m;
  m.mean = sum / static_cast<double>(n);
  if (n >= 2) m.sd = std::sqrt(std::max(0.0, (sum_sq - sum * m.mean) / static_cast<double>(n - 1)));
  return m;
}

MeanSd mean_sd(const std::vector<double>& values) {
  MeanSd m;
  m.n = static_cast<long>(values.size());
  if (values.empty()) return m;
  double sum = 0;
  for (double v : values) sum += v;
  m.mean = sum / static_cast<double>(m.n);
  if (m.n >= 2) {
    double ss = 0;
    for (double v : values) ss += (v - m.mean) * (v - m.mean);  // two passes: no cancellation
    m.sd = std::sqrt(ss / static_cast<double>(m.n - 1));
  }
  return m;
}

Interval mean_interval(const MeanSd& m, double z) {
  if (m.n < 2) return {m.mean, m.mean};
  const double half = z * m.sd / std::sqrt(static_cast<double>(m.n));
  return {m.mean - half, m.mean + half};
}

}  // namespace foresight::stats
