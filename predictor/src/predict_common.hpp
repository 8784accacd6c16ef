// Internal: argument checks and the two ways of turning predicted series into rows, shared by the
// kinematic predictors (GP and libtorch ones).
#pragma once

#include "foresight/predictor/track.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

inline void check_predict_inputs(const char* method, const Track& track, const std::vector<double>& times) {
  if (track.size() < 2) {
    throw std::invalid_argument(std::string(method) + ": a track needs at least 2 samples, got " +
                                std::to_string(track.size()));
  }
  double previous = track.back().t;
  for (double t : times) {
    if (!(t > previous)) {
      throw std::invalid_argument(std::string(method) + ": prediction times must increase after the last sample");
    }
    previous = t;
  }
}

// integrate_forward_euler (indirect rows) is public: track.hpp.

/// Direct rows: positions x[k], y[k] [m] at times[k] as given; v and psi from the displacement
/// since the previous row (`last`, the last observation, for k = 0); a standing vehicle keeps its
/// heading.
inline Track rows_from_positions(const KinematicState& last, const std::vector<double>& times, const double* x,
                                 const double* y) {
  Track out;
  out.reserve(times.size());
  KinematicState prev = last;
  for (size_t k = 0; k < times.size(); ++k) {
    KinematicState s;
    s.t = times[k];
    s.x = x[k];
    s.y = y[k];
    const double dx = s.x - prev.x, dy = s.y - prev.y;
    const double dist = std::hypot(dx, dy);
    s.v = dist / (s.t - prev.t);
    s.psi = dist > 1e-9 ? std::atan2(dy, dx) : prev.psi;
    out.push_back(s);
    prev = s;
  }
  return out;
}

}  // namespace foresight::predictor
