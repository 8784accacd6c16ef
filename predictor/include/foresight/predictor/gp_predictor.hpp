// The paper's GP kinematic predictors.
//   GP-indirect (the paper's choice, eqs. gp_v, gp_h, xy): speed v(t) and heading psi(t) are
//   regressed by two independent GPs, then the position is integrated forward from the last
//   observed one: x_{k+1} = x_k + v_k cos(psi_k) dt, y_{k+1} = y_k + v_k sin(psi_k) dt (forward
//   Euler, the update highway-env's vehicles use), with v_0, psi_0 the last observation.
//   GP-direct: x(t) and y(t) regressed independently; v and psi from the predicted displacements.
// Each series is fitted per call (FitOptions) unless PredictorOptions holds fixed hyperparameters
// for it (online conditioning: one Cholesky per series, no optimisation).
#pragma once

#include "foresight/predictor/kinematic_predictor.hpp"

#include <array>

namespace foresight::predictor {

class GpIndirectPredictor : public KinematicPredictor {
 public:
  explicit GpIndirectPredictor(const PredictorOptions& options = {});
  const char* name() const override { return "gp-indirect"; }
  Track predict(const Track& track, const std::vector<double>& times) override;
  /// Fits of the last predict() (speed, heading); empty results in online mode.
  const std::array<FitResult, 2>& last_fits() const { return fits_; }
  const GaussianProcess& speed_gp() const { return gp_v_; }
  const GaussianProcess& heading_gp() const { return gp_psi_; }

 private:
  PredictorOptions options_;
  GaussianProcess gp_v_, gp_psi_;
  std::array<FitResult, 2> fits_;
  Eigen::VectorXd t_, a_, b_, ts_, mean_a_, mean_b_;
};

class GpDirectPredictor : public KinematicPredictor {
 public:
  explicit GpDirectPredictor(const PredictorOptions& options = {});
  const char* name() const override { return "gp-direct"; }
  Track predict(const Track& track, const std::vector<double>& times) override;
  /// Fits of the last predict() (x, y); empty results in online mode.
  const std::array<FitResult, 2>& last_fits() const { return fits_; }

 private:
  PredictorOptions options_;
  GaussianProcess gp_x_, gp_y_;
  std::array<FitResult, 2> fits_;
  Eigen::VectorXd t_, a_, b_, ts_, mean_a_, mean_b_;
};

/// Unwraps a heading series in place so consecutive samples differ by less than pi [rad].
void unwrap_angles(Eigen::Ref<Eigen::VectorXd> psi);

}  // namespace foresight::predictor
