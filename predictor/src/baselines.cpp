#include "foresight/predictor/baselines.hpp"

#include "predict_common.hpp"

#include <cmath>

namespace foresight::predictor {

Track ConstantSpeedPredictor::predict(const Track& track, const std::vector<double>& times) {
  check_predict_inputs(name(), track, times);
  const KinematicState& last = track.back();
  const double c = std::cos(last.psi), s = std::sin(last.psi);
  Track out;
  out.reserve(times.size());
  for (double t : times) {
    const double d = last.v * (t - last.t);
    out.push_back({t, last.x + d * c, last.y + d * s, last.v, last.psi});
  }
  return out;
}

Track ConstantAccelerationPredictor::predict(const Track& track, const std::vector<double>& times) {
  check_predict_inputs(name(), track, times);
  const KinematicState& last = track.back();
  const KinematicState& before = track[track.size() - 2];
  const double a = (last.v - before.v) / (last.t - before.t);
  // A speed that would change sign stops at zero instead (braking does not turn into reversing).
  const double stop_after = (a != 0.0 && last.v * a < 0.0) ? -last.v / a : INFINITY;
  const double c = std::cos(last.psi), s = std::sin(last.psi);
  Track out;
  out.reserve(times.size());
  for (double t : times) {
    const double tau = std::min(t - last.t, stop_after);
    const double d = last.v * tau + 0.5 * a * tau * tau;
    out.push_back({t, last.x + d * c, last.y + d * s, last.v + a * tau, last.psi});
  }
  return out;
}

}  // namespace foresight::predictor
