// Exact Gaussian-process regression of one scalar time series y(t) with the compound
// linear + RBF + white-noise kernel (hyperparameters.hpp). Cholesky (LLT) with escalating jitter,
// triangular solves only, log-determinant from the diagonal of L, negative predictive variances
// clipped to 0. The same object gives the log-marginal likelihood (LML) and its analytic gradient
// with respect to the log-parameters, which is what the hyperparameter fit (gp_fit.hpp) optimises.
//
// Workspaces are kept between calls: conditioning a new series of the same length allocates
// nothing, which is what the per-step scene conditioning relies on. Because of these workspaces an
// object (even its const predict) must not be shared between threads.
#pragma once

#include "foresight/predictor/hyperparameters.hpp"

#include <Eigen/Core>

#include <stdexcept>

namespace foresight::predictor {

class GpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How the targets are transformed before the zero-mean GP sees them.
enum class Normalization {
  kNone,     ///< zero prior mean
  kMean,     ///< constant prior mean = sample mean
  kMeanStd,  ///< scikit-learn's normalize_y: subtract the mean, divide by the (population) std
};

/// Where the linear term's origin t = 0 sits: sigma_l^2 (t - t0) (t' - t0). The term is a line
/// through the normalised mean at t0, so t0 decides how far the window's trend is extrapolated
/// (docs/predictor.md, "GP-indirect against scikit-learn").
enum class TimeOrigin {
  kFirst,     ///< t0 = the first (earliest) training time: a trend pinned to the window's start
  kMean,      ///< t0 = the mean training time: any straight line exactly representable
  kAbsolute,  ///< t0 = 0 of the caller's clock (scikit-learn's DotProduct on raw times)
};

struct GpOptions {
  Normalization normalization = Normalization::kMeanStd;
  TimeOrigin time_origin = TimeOrigin::kFirst;
  double alpha = 1e-10;          ///< always added to K's diagonal, as scikit-learn's alpha [y_n^2]
  double jitter_initial = 1e-12; ///< first extra diagonal on a failed Cholesky, x mean(diag K) [-]
  double jitter_max = 1e-4;      ///< last one tried (x10 each time) before giving up [-]
};

struct GpPrediction {
  Eigen::VectorXd mean;      ///< posterior mean [y]
  Eigen::VectorXd variance;  ///< posterior variance of the latent f, >= 0 [y^2]
};

class GaussianProcess {
 public:
  explicit GaussianProcess(const GpOptions& options = {});

  /// Stores the training series: times [s] (any order, any spacing) and values [y]. Normalises y
  /// and precomputes squared time differences; the previous factorisation is invalidated.
  void set_data(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::Ref<const Eigen::VectorXd>& y);

  /// Factorises K(h) and returns the LML of the normalised targets [nats], or -infinity if no
  /// jitter level up to jitter_max made K positive definite. With `gradient`, also writes
  /// dLML/d(log-parameters) in LogParameters order.
  double condition(const GpHyperparameters& h, LogParameters* gradient = nullptr);

  /// Posterior at `t_star` [s] in the units of y; throws GpError when not conditioned.
  /// `with_noise` adds sigma_n^2 to the variance (scikit-learn's predict does).
  void predict(const Eigen::Ref<const Eigen::VectorXd>& t_star, Eigen::Ref<Eigen::VectorXd> mean,
               Eigen::VectorXd* variance = nullptr, bool with_noise = false) const;
  GpPrediction predict(const Eigen::Ref<const Eigen::VectorXd>& t_star, bool with_noise = false) const;

  int size() const { return static_cast<int>(t_.size()); }
  bool conditioned() const { return conditioned_; }
  double log_marginal_likelihood() const { return lml_; }  ///< of the last condition() [nats]
  double jitter() const { return jitter_; }                ///< extra diagonal used last [y_n^2]
  double y_mean() const { return y_mean_; }                ///< normalisation offset [y]
  double y_scale() const { return y_scale_; }              ///< normalisation scale [y]
  double time_offset() const { return t_offset_; }         ///< t0, subtracted from inputs [s]
  const GpHyperparameters& hyperparameters() const { return h_; }
  const Eigen::VectorXd& centered_times() const { return t_; }       ///< inputs minus time_offset() [s]
  const Eigen::VectorXd& normalized_targets() const { return y_; }   ///< (y - y_mean) / y_scale [-]
  const GpOptions& options() const { return options_; }

 private:
  /// exp(-(k dt)^2 / (2 l^2)) for lags k = 0 .. count-1 into lag_rbf_ (uniform inputs only).
  void fill_lag_table(double inv_2l2, Eigen::Index count) const;
  /// dLML/d(log-parameters) after a successful condition() (K^{-1} from its Cholesky factor).
  void lml_gradient(const GpHyperparameters& h, double inv_l2, LogParameters* gradient);

  GpOptions options_;
  Eigen::VectorXd t_;       // inputs minus t0 [s]
  Eigen::VectorXd y_;       // normalised targets [-]
  Eigen::MatrixXd d2_;      // (t_i - t_j)^2 [s^2], only for non-uniform inputs
  Eigen::MatrixXd rbf_;     // RBF part of K without sigma_f^2, lower triangle [-]
  Eigen::MatrixXd l_;       // K, then its Cholesky factor in the lower triangle
  Eigen::VectorXd alpha_;   // K^{-1} y
  Eigen::MatrixXd inv_;     // lower triangle of K^{-1} (gradient only)
  Eigen::VectorXd inv_diag_;  // 1 / L_ii (gradient only)
  mutable Eigen::VectorXd lag_rbf_;  // RBF value per lag on a uniform grid
  mutable Eigen::MatrixXd k_star_;   // prediction workspace
  GpHyperparameters h_;
  double y_mean_ = 0.0, y_scale_ = 1.0, t_offset_ = 0.0;
  double dt_ = 0.0;          // sampling interval when the inputs are uniform [s]
  bool uniform_ = false;     // inputs are t_0 + i dt (up to 1e-9 dt), so K's RBF part is Toeplitz
  double lml_ = 0.0, jitter_ = 0.0;
  bool conditioned_ = false;
};

}  // namespace foresight::predictor
