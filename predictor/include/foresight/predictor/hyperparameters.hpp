// Hyperparameters of the GP's compound kernel (paper: "a compound kernel of linear and RBF"):
//   k(t, t') = sigma_l^2 t t' + sigma_f^2 exp(-(t - t')^2 / (2 l^2)) + sigma_n^2 delta(t, t').
// The optimiser works on their natural logarithms, so this header also holds the conversion to and
// from log-space and the box bounds (scikit-learn's defaults, 1e-5 .. 1e5 for every parameter).
// Variances are in units of the regressed series after normalisation (see GpOptions).
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace foresight::predictor {

/// Log-parameters in a fixed order: log sigma_l^2, log sigma_f^2, log l, log sigma_n^2.
using LogParameters = Eigen::Matrix<double, 4, 1>;

struct GpHyperparameters {
  static constexpr int kCount = 4;
  double linear_variance = 1.0;  ///< sigma_l^2, slope variance [y^2 / s^2]
  double signal_variance = 1.0;  ///< sigma_f^2, RBF amplitude [y^2]
  double length_scale = 1.0;     ///< l, RBF length scale [s]
  double noise_variance = 1.0;   ///< sigma_n^2, white noise [y^2]

  LogParameters to_log() const;
  static GpHyperparameters from_log(const LogParameters& log_parameters);
};

/// Box bounds on each hyperparameter (natural units, not logs); lower must be > 0.
struct GpBounds {
  GpHyperparameters lower{1e-5, 1e-5, 1e-5, 1e-5};
  GpHyperparameters upper{1e5, 1e5, 1e5, 1e5};
};

/// The kernel without the white-noise term (what a test point shares with a training point) [y^2].
inline double kernel_value(const GpHyperparameters& h, double t, double t2) {
  const double d = t - t2;
  return h.linear_variance * t * t2 + h.signal_variance * std::exp(-0.5 * d * d / (h.length_scale * h.length_scale));
}

}  // namespace foresight::predictor
