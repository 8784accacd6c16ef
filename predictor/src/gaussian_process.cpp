#include "foresight/predictor/gaussian_process.hpp"

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>

namespace foresight::predictor {

namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
constexpr double kLatticeTolerance = 1e-9;  // relative to dt: inputs this close to a grid use lag tables

/// Lower triangle of K^{-1} from the Cholesky factor L (lower triangle of `l`), in `inv`:
/// first L^{-1} by column-oriented forward substitution, then (L^{-1})^T L^{-1} in place
/// (LAPACK's trtri + lauum, n^3/3 multiply-adds instead of a general n^3 solve).
void cholesky_inverse(const Eigen::MatrixXd& l, Eigen::VectorXd& inv_diag, Eigen::MatrixXd& inv) {
  const Eigen::Index n = l.rows();
  for (Eigen::Index k = 0; k < n; ++k) inv_diag[k] = 1.0 / l(k, k);
  for (Eigen::Index j = 0; j < n; ++j) {
    double* x = inv.col(j).data();
    x[j] = inv_diag[j];
    const double* lj = l.col(j).data();
    for (Eigen::Index i = j + 1; i < n; ++i) x[i] = -x[j] * lj[i];
    for (Eigen::Index k = j + 1; k < n; ++k) {
      const double xk = x[k] * inv_diag[k];
      x[k] = xk;
      const double* lk = l.col(k).data();
      for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= xk * lk[i];
    }
  }
  // (L^{-1})^T L^{-1}: entry (i, j), i >= j, needs columns i and j from row i down; going down
  // column j overwrites only entries no later dot product of that column reads.
  for (Eigen::Index j = 0; j < n; ++j) {
    double* cj = inv.col(j).data();
    for (Eigen::Index i = j; i < n; ++i) {
      const double* ci = inv.col(i).data();
      double s = 0.0;
      for (Eigen::Index k = i; k < n; ++k) s += ci[k] * cj[k];
      cj[i] = s;
    }
  }
}

}  // namespace

LogParameters GpHyperparameters::to_log() const {
  LogParameters p;
  p << std::log(linear_variance), std::log(signal_variance), std::log(length_scale), std::log(noise_variance);
  return p;
}

GpHyperparameters GpHyperparameters::from_log(const LogParameters& p) {
  return {std::exp(p[0]), std::exp(p[1]), std::exp(p[2]), std::exp(p[3])};
}

GaussianProcess::GaussianProcess(const GpOptions& options) : options_(options) {}

void GaussianProcess::set_data(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::Ref<const Eigen::VectorXd>& y) {
  if (t.size() != y.size()) throw GpError("GaussianProcess: " + std::to_string(t.size()) + " times but " +
                                          std::to_string(y.size()) + " values");
  if (t.size() == 0) throw GpError("GaussianProcess: no training samples");
  if (!t.allFinite() || !y.allFinite()) throw GpError("GaussianProcess: non-finite training sample");
  const Eigen::Index n = t.size();
  t_offset_ = options_.time_origin == TimeOrigin::kFirst  ? t.minCoeff()
              : options_.time_origin == TimeOrigin::kMean ? t.mean()
                                                          : 0.0;
  t_ = t.array() - t_offset_;
  y_mean_ = options_.normalization == Normalization::kNone ? 0.0 : y.mean();
  y_scale_ = 1.0;
  if (options_.normalization == Normalization::kMeanStd) {
    const double sd = std::sqrt((y.array() - y_mean_).square().mean());
    // scikit-learn's _handle_zeros_in_scale: a constant series keeps scale 1.
    y_scale_ = sd < 10.0 * std::numeric_limits<double>::epsilon() ? 1.0 : sd;
  }
  y_ = (y.array() - y_mean_) / y_scale_;

  dt_ = n > 1 ? (t[n - 1] - t[0]) / static_cast<double>(n - 1) : 0.0;
  uniform_ = n > 1 && dt_ > 0.0;
  for (Eigen::Index i = 1; uniform_ && i < n; ++i) {
    uniform_ = std::abs(t[i] - t[0] - static_cast<double>(i) * dt_) <= kLatticeTolerance * dt_;
  }
  if (!uniform_) {
    d2_.resize(n, n);
    for (Eigen::Index j = 0; j < n; ++j) d2_.col(j) = (t_.array() - t_[j]).square();
  }
  rbf_.resize(n, n);
  l_.resize(n, n);
  alpha_.resize(n);
  inv_.resize(n, n);
  inv_diag_.resize(n);
  conditioned_ = false;
}

void GaussianProcess::fill_lag_table(double inv_2l2, Eigen::Index count) const {
  lag_rbf_.resize(count);
  for (Eigen::Index k = 0; k < count; ++k) {
    const double d = static_cast<double>(k) * dt_;
    lag_rbf_[k] = std::exp(-d * d * inv_2l2);
  }
}

double GaussianProcess::condition(const GpHyperparameters& h, LogParameters* gradient) {
  if (t_.size() == 0) throw GpError("GaussianProcess::condition before set_data");
  h_ = h;
  conditioned_ = false;
  const Eigen::Index n = t_.size();
  const double inv_l2 = 1.0 / (h.length_scale * h.length_scale);
  const double inv_2l2 = 0.5 * inv_l2;
  if (uniform_) {
    fill_lag_table(inv_2l2, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = j; i < n; ++i) rbf_(i, j) = lag_rbf_[i - j];
    }
  } else {
    for (Eigen::Index j = 0; j < n; ++j) {
      rbf_.col(j).tail(n - j) = (d2_.col(j).tail(n - j).array() * -inv_2l2).exp();
    }
  }
  const double mean_diag =
      h.signal_variance + h.noise_variance + options_.alpha + h.linear_variance * t_.squaredNorm() / static_cast<double>(n);

  double jitter = 0.0;
  for (;;) {
    for (Eigen::Index j = 0; j < n; ++j) {  // lower triangle only: that is all LLT reads
      l_.col(j).tail(n - j) = h.signal_variance * rbf_.col(j).tail(n - j) + (h.linear_variance * t_[j]) * t_.tail(n - j);
    }
    l_.diagonal().array() += h.noise_variance + options_.alpha + jitter;
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(l_);
    if (llt.info() == Eigen::Success) break;
    jitter = jitter == 0.0 ? options_.jitter_initial * mean_diag : jitter * 10.0;
    if (jitter > options_.jitter_max * mean_diag * (1.0 + 1e-9) || !std::isfinite(jitter)) {
      lml_ = -std::numeric_limits<double>::infinity();
      return lml_;
    }
  }
  jitter_ = jitter;
  const auto lower = l_.triangularView<Eigen::Lower>();
  alpha_ = lower.solve(y_);
  const double quad = alpha_.squaredNorm();  // y^T K^{-1} y = |L^{-1} y|^2
  lower.adjoint().solveInPlace(alpha_);
  const double log_det_half = l_.diagonal().array().log().sum();
  lml_ = -0.5 * quad - log_det_half - 0.5 * static_cast<double>(n) * kLog2Pi;
  if (!std::isfinite(lml_)) {
    lml_ = -std::numeric_limits<double>::infinity();
    return lml_;
  }
  conditioned_ = true;
  if (gradient != nullptr) lml_gradient(h, inv_l2, gradient);
  return lml_;
}

void GaussianProcess::lml_gradient(const GpHyperparameters& h, double inv_l2, LogParameters* gradient) {
  const Eigen::Index n = t_.size();
  // dLML/dtheta_j = 1/2 tr(W dK/dtheta_j) with W = alpha alpha^T - K^{-1} symmetric, summed over
  // the lower triangle (off-diagonal entries twice). K^{-1} is needed only for these traces.
  cholesky_inverse(l_, inv_diag_, inv_);
  double tr_lin = 0.0, tr_rbf = 0.0, tr_len = 0.0, tr_noise = 0.0;
  if (uniform_) {
    // Toeplitz RBF part: sum W along each sub-diagonal once, then weight by the lag's value.
    for (Eigen::Index k = 0; k < n; ++k) {
      double s = 0.0;
      for (Eigen::Index i = k; i < n; ++i) s += alpha_[i] * alpha_[i - k] - inv_(i, i - k);
      const double weight = k == 0 ? 1.0 : 2.0;
      const double d = static_cast<double>(k) * dt_;
      tr_rbf += weight * s * lag_rbf_[k];
      tr_len += weight * s * lag_rbf_[k] * d * d;
      if (k == 0) tr_noise = s;
    }
  } else {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double wjj = alpha_[j] * alpha_[j] - inv_(j, j);
      tr_rbf += wjj;
      tr_noise += wjj;
      for (Eigen::Index i = j + 1; i < n; ++i) {
        const double w = 2.0 * (alpha_[i] * alpha_[j] - inv_(i, j));
        tr_rbf += w * rbf_(i, j);
        tr_len += w * rbf_(i, j) * d2_(i, j);
      }
    }
  }
  double t_inv_t = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    double s = 0.0;
    for (Eigen::Index i = j + 1; i < n; ++i) s += inv_(i, j) * t_[i];
    t_inv_t += t_[j] * (inv_(j, j) * t_[j] + 2.0 * s);
  }
  const double at = alpha_.dot(t_);
  tr_lin = at * at - t_inv_t;
  (*gradient)[0] = 0.5 * h.linear_variance * tr_lin;
  (*gradient)[1] = 0.5 * h.signal_variance * tr_rbf;
  (*gradient)[2] = 0.5 * h.signal_variance * tr_len * inv_l2;
  (*gradient)[3] = 0.5 * h.noise_variance * tr_noise;
}

void GaussianProcess::predict(const Eigen::Ref<const Eigen::VectorXd>& t_star, Eigen::Ref<Eigen::VectorXd> mean,
                              Eigen::VectorXd* variance, bool with_noise) const {
  if (!conditioned_) throw GpError("GaussianProcess::predict without a successful condition()");
  if (mean.size() != t_star.size()) throw GpError("GaussianProcess::predict: output size mismatch");
  const Eigen::Index n = t_.size();
  const Eigen::Index m = t_star.size();
  const double inv_2l2 = 0.5 / (h_.length_scale * h_.length_scale);
  k_star_.resize(n, m);
  // Test points on the training grid (the usual horizon) need one exp per lag, not per pair.
  bool lattice = uniform_;
  Eigen::Index max_lag = 0;
  for (Eigen::Index j = 0; lattice && j < m; ++j) {
    const double u = (t_star[j] - t_offset_ - t_[0]) / dt_;
    const double r = std::round(u);
    lattice = std::abs(u - r) <= kLatticeTolerance * std::max(1.0, std::abs(u)) && std::abs(r) < 1e6;
    if (lattice) max_lag = std::max(max_lag, static_cast<Eigen::Index>(std::abs(r)) + n);
  }
  if (lattice) {
    fill_lag_table(inv_2l2, max_lag + 1);
    for (Eigen::Index j = 0; j < m; ++j) {
      const double s = t_star[j] - t_offset_;
      const long base = std::lround((s - t_[0]) / dt_);
      for (Eigen::Index i = 0; i < n; ++i) {
        k_star_(i, j) = h_.signal_variance * lag_rbf_[std::labs(base - static_cast<long>(i))] + h_.linear_variance * s * t_[i];
      }
    }
  } else {
    for (Eigen::Index j = 0; j < m; ++j) {
      const double s = t_star[j] - t_offset_;
      k_star_.col(j) =
          h_.signal_variance * ((t_.array() - s).square() * -inv_2l2).exp() + h_.linear_variance * s * t_.array();
    }
  }
  mean.noalias() = k_star_.transpose() * alpha_;
  mean.array() = mean.array() * y_scale_ + y_mean_;
  if (variance == nullptr) return;
  l_.triangularView<Eigen::Lower>().solveInPlace(k_star_);  // v = L^{-1} k_*
  variance->resize(m);
  for (Eigen::Index j = 0; j < m; ++j) {
    const double s = t_star[j] - t_offset_;
    const double prior = h_.signal_variance + h_.linear_variance * s * s + (with_noise ? h_.noise_variance : 0.0);
    (*variance)[j] = std::max(0.0, prior - k_star_.col(j).squaredNorm()) * y_scale_ * y_scale_;
  }
}

GpPrediction GaussianProcess::predict(const Eigen::Ref<const Eigen::VectorXd>& t_star, bool with_noise) const {
  GpPrediction p;
  p.mean.resize(t_star.size());
  predict(t_star, p.mean, &p.variance, with_noise);
  return p;
}

}  // namespace foresight::predictor
