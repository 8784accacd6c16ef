#include "foresight/safety/ttc.hpp"

#include <algorithm>
#include <cmath>

namespace foresight::safety {

double time_to_collision(const BoxState& a, const BoxState& b, double lateral_margin) {
  const double ca = std::cos(a.psi), sa = std::sin(a.psi);
  const double cb = std::cos(b.psi), sb = std::sin(b.psi);
  const double hla = 0.5 * a.length, hwa = 0.5 * (a.width + lateral_margin);
  const double hlb = 0.5 * b.length, hwb = 0.5 * (b.width + lateral_margin);
  const double dx = b.x - a.x, dy = b.y - a.y;                      // centre offset [m]
  const double ux = b.v * cb - a.v * ca, uy = b.v * sb - a.v * sa;  // relative velocity [m/s]
  // The four axes: a's heading and normal, b's heading and normal.
  const double axes[4][2] = {{ca, sa}, {-sa, ca}, {cb, sb}, {-sb, cb}};
  double entry = -std::numeric_limits<double>::infinity();
  double exit = std::numeric_limits<double>::infinity();
  for (const auto& n : axes) {
    const double r = hla * std::abs(ca * n[0] + sa * n[1]) + hwa * std::abs(-sa * n[0] + ca * n[1]) +
                     hlb * std::abs(cb * n[0] + sb * n[1]) + hwb * std::abs(-sb * n[0] + cb * n[1]);
    const double d = dx * n[0] + dy * n[1];
    const double s = ux * n[0] + uy * n[1];
    if (s == 0.0) {
      if (std::abs(d) >= r) return kNoCollision;  // separated on this axis for ever
      continue;
    }
    // |d + s tau| < r  <=>  tau in ((-r - d) / s, (r - d) / s), ordered by the sign of s
    double t0 = (-r - d) / s, t1 = (r - d) / s;
    if (t0 > t1) std::swap(t0, t1);
    entry = std::max(entry, t0);
    exit = std::min(exit, t1);
    if (entry > exit || exit < 0.0) return kNoCollision;
  }
  return std::max(entry, 0.0);
}

}  // namespace foresight::safety
