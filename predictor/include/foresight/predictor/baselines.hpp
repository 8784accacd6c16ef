// Closed-form kinematic baselines of the paper's comparison: constant speed (CS) and constant
// acceleration (CA), both moving along the last observed heading.
#pragma once

#include "foresight/predictor/kinematic_predictor.hpp"

namespace foresight::predictor {

/// x(t) = x0 + v0 cos(psi0) (t - t0), likewise y with sin; v and psi held.
class ConstantSpeedPredictor : public KinematicPredictor {
 public:
  const char* name() const override { return "cs"; }
  Track predict(const Track& track, const std::vector<double>& times) override;
};

/// a = (v0 - v_-1) / (t0 - t_-1) from the last two samples; s(tau) = v0 tau + a tau^2 / 2 along
/// psi0 and v = v0 + a tau, except that the speed never changes sign: a braking vehicle stops.
class ConstantAccelerationPredictor : public KinematicPredictor {
 public:
  const char* name() const override { return "ca"; }
  Track predict(const Track& track, const std::vector<double>& times) override;
};

}  // namespace foresight::predictor
