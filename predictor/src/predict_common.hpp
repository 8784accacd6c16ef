// Internal: argument checks shared by the kinematic predictors.
#pragma once

#include "foresight/predictor/track.hpp"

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

}  // namespace foresight::predictor
