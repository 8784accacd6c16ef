// The summed LML of independent series as one block-diagonal sparse system factorised by CHOLMOD
// (simplicial LL^T, natural ordering: a block-diagonal matrix has no fill to avoid). The symbolic
// analysis is done once; every evaluation refills the numeric values, refactorises and solves for
// alpha. For the gradient only the entries of K^{-1} on the pattern of L are needed (dK has K's
// pattern); they come from Takahashi's recurrence on the factor, which works for any sparsity
// (a sparse solve against the identity, cholmod_spsolve, was ~200x slower here).
#include "cholmod_lml.hpp"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace foresight::predictor {

namespace {

constexpr double kLog2Pi = 1.8378770664093454836;

class CholmodLml : public MultiSeriesLml {
 public:
  CholmodLml(const std::vector<Series>& series, const GpOptions& options) : options_(options) {
    cholmod_start(&c_);
    c_.print = 0;  // errors are reported through our return values, not printed
    c_.nmethods = 1;
    c_.method[0].ordering = CHOLMOD_NATURAL;
    c_.postorder = false;
    c_.supernodal = CHOLMOD_SIMPLICIAL;
    c_.final_ll = true;

    GaussianProcess normaliser(options);
    std::vector<int> start;
    for (const Series& s : series) {
      normaliser.set_data(s.t, s.y);
      start.push_back(static_cast<int>(t_.size()));
      t_.insert(t_.end(), normaliser.centered_times().data(),
                normaliser.centered_times().data() + normaliser.centered_times().size());
      y_.insert(y_.end(), normaliser.normalized_targets().data(),
                normaliser.normalized_targets().data() + normaliser.normalized_targets().size());
      for (Eigen::Index i = 0; i < s.t.size(); ++i) block_.push_back(static_cast<int>(start.size()) - 1);
    }
    series_ = static_cast<int>(series.size());
    n_ = static_cast<int>(t_.size());
    start.push_back(n_);

    size_t nnz = 0;
    for (int b = 0; b < series_; ++b) {
      const size_t m = static_cast<size_t>(start[static_cast<size_t>(b) + 1] - start[static_cast<size_t>(b)]);
      nnz += m * (m + 1) / 2;
    }
    a_ = cholmod_allocate_sparse(static_cast<size_t>(n_), static_cast<size_t>(n_), nnz, /*sorted=*/true,
                                 /*packed=*/true, /*stype=*/-1, CHOLMOD_REAL, &c_);
    if (a_ == nullptr) throw GpError("CHOLMOD: cannot allocate the kernel matrix");
    int* ap = static_cast<int*>(a_->p);
    int* ai = static_cast<int*>(a_->i);
    int k = 0;
    for (int j = 0; j < n_; ++j) {
      ap[j] = k;
      const int end = start[static_cast<size_t>(block_[static_cast<size_t>(j)]) + 1];
      for (int i = j; i < end; ++i) ai[k++] = i;  // lower triangle of j's block
    }
    ap[n_] = k;
    factor_ = cholmod_analyze(a_, &c_);
    if (factor_ == nullptr) throw GpError("CHOLMOD: symbolic analysis failed");
    b_ = cholmod_zeros(static_cast<size_t>(n_), 1, CHOLMOD_REAL, &c_);
    std::copy(y_.begin(), y_.end(), static_cast<double*>(b_->x));
  }

  ~CholmodLml() override {
    cholmod_free_dense(&x_, &c_);
    cholmod_free_dense(&work_y_, &c_);
    cholmod_free_dense(&work_e_, &c_);
    cholmod_free_dense(&b_, &c_);
    cholmod_free_factor(&factor_, &c_);
    cholmod_free_sparse(&a_, &c_);
    cholmod_finish(&c_);
  }
  CholmodLml(const CholmodLml&) = delete;
  CholmodLml& operator=(const CholmodLml&) = delete;

  double evaluate(const GpHyperparameters& h, LogParameters* gradient) override {
    const double inv_2l2 = 0.5 / (h.length_scale * h.length_scale);
    double mean_diag = 0.0;
    for (double t : t_) mean_diag += h.signal_variance + h.noise_variance + options_.alpha + h.linear_variance * t * t;
    mean_diag /= n_;
    double jitter = 0.0;
    const int* ap = static_cast<const int*>(a_->p);
    const int* ai = static_cast<const int*>(a_->i);
    double* ax = static_cast<double*>(a_->x);
    for (;;) {
      for (int j = 0; j < n_; ++j) {
        for (int k = ap[j]; k < ap[j + 1]; ++k) {
          const int i = ai[k];
          const double d = t_[static_cast<size_t>(i)] - t_[static_cast<size_t>(j)];
          ax[k] = h.signal_variance * std::exp(-d * d * inv_2l2) +
                  h.linear_variance * t_[static_cast<size_t>(i)] * t_[static_cast<size_t>(j)];
          if (i == j) ax[k] += h.noise_variance + options_.alpha + jitter;
        }
      }
      if (cholmod_factorize(a_, factor_, &c_) && c_.status == CHOLMOD_OK && factor_->minor == factor_->n) break;
      jitter = jitter == 0.0 ? options_.jitter_initial * mean_diag : jitter * 10.0;
      if (jitter > options_.jitter_max * mean_diag * (1.0 + 1e-9)) return -std::numeric_limits<double>::infinity();
    }

    // log|K| from the factor's diagonal (LL^T: 2 sum log L_jj; LDL^T: sum log D_j).
    const int* lp = static_cast<const int*>(factor_->p);
    const double* lx = static_cast<const double*>(factor_->x);
    double log_det = 0.0;
    for (int j = 0; j < n_; ++j) log_det += std::log(lx[lp[j]]);
    if (factor_->is_ll) log_det *= 2.0;

    if (!cholmod_solve2(CHOLMOD_A, factor_, b_, nullptr, &x_, nullptr, &work_y_, &work_e_, &c_)) {
      return -std::numeric_limits<double>::infinity();
    }
    const double* alpha = static_cast<const double*>(x_->x);
    double quad = 0.0;
    for (int i = 0; i < n_; ++i) quad += y_[static_cast<size_t>(i)] * alpha[i];
    const double lml = -0.5 * quad - 0.5 * log_det - 0.5 * n_ * kLog2Pi;
    if (!std::isfinite(lml)) return -std::numeric_limits<double>::infinity();

    if (gradient != nullptr) {
      if (!factor_->is_ll || factor_->is_super) throw GpError("CHOLMOD: expected a simplicial LL' factor");
      takahashi_inverse();
      const int* li = static_cast<const int*>(factor_->i);
      const int* lnz = static_cast<const int*>(factor_->nz);
      double tr_lin = 0.0, tr_rbf = 0.0, tr_len = 0.0, tr_noise = 0.0;
      for (int j = 0; j < n_; ++j) {
        const double tj = t_[static_cast<size_t>(j)];
        for (int q = lp[j]; q < lp[j] + lnz[j]; ++q) {
          const int i = li[q];
          const double ti = t_[static_cast<size_t>(i)];
          const double w = (i == j ? 1.0 : 2.0) * (alpha[i] * alpha[j] - z_[static_cast<size_t>(q)]);
          const double d2 = (ti - tj) * (ti - tj);
          const double r = std::exp(-d2 * inv_2l2);
          tr_lin += w * ti * tj;
          tr_rbf += w * r;
          tr_len += w * r * d2;
          if (i == j) tr_noise += w;
        }
      }
      (*gradient)[0] = 0.5 * h.linear_variance * tr_lin;
      (*gradient)[1] = 0.5 * h.signal_variance * tr_rbf;
      (*gradient)[2] = 0.5 * h.signal_variance * tr_len / (h.length_scale * h.length_scale);
      (*gradient)[3] = 0.5 * h.noise_variance * tr_noise;
    }
    return lml;
  }
  int series_count() const override { return series_; }

  /// Takahashi: Z = K^{-1} on the pattern of L, from the last column back:
  ///   Z_ij = -(1/L_jj) sum_{k > j} L_kj Z_ik (i > j),  Z_jj = 1/L_jj^2 - (1/L_jj) sum_{k > j} L_kj Z_kj,
  /// with k over column j's pattern; the pattern of a Cholesky factor is closed under this, so
  /// every Z_ik needed is stored (found by binary search in column min(i, k)).
  void takahashi_inverse() {
    const int* lp = static_cast<const int*>(factor_->p);
    const int* li = static_cast<const int*>(factor_->i);
    const int* lnz = static_cast<const int*>(factor_->nz);
    const double* lx = static_cast<const double*>(factor_->x);
    z_.resize(static_cast<size_t>(lp[n_]));
    auto z_at = [&](int row, int col) {  // row >= col
      const int* begin = li + lp[col];
      const int* hit = std::lower_bound(begin, begin + lnz[col], row);
      return z_[static_cast<size_t>(hit - li)];
    };
    for (int j = n_ - 1; j >= 0; --j) {
      const int p0 = lp[j], p1 = lp[j] + lnz[j];
      const double inv_d = 1.0 / lx[p0];
      for (int q = p1 - 1; q > p0; --q) {
        const int i = li[q];
        double s = 0.0;
        for (int r = p0 + 1; r < p1; ++r) {
          const int k = li[r];
          s += lx[r] * (i >= k ? z_at(i, k) : z_at(k, i));
        }
        z_[static_cast<size_t>(q)] = -s * inv_d;
      }
      double s = 0.0;
      for (int r = p0 + 1; r < p1; ++r) s += lx[r] * z_[static_cast<size_t>(r)];
      z_[static_cast<size_t>(p0)] = inv_d * inv_d - s * inv_d;
    }
  }
  int sample_count() const override { return n_; }

 private:
  GpOptions options_;
  cholmod_common c_{};
  cholmod_sparse* a_ = nullptr;
  cholmod_factor* factor_ = nullptr;
  cholmod_dense* b_ = nullptr;
  cholmod_dense* x_ = nullptr;
  cholmod_dense* work_y_ = nullptr;
  cholmod_dense* work_e_ = nullptr;
  std::vector<double> t_, y_, z_;
  std::vector<int> block_;
  int series_ = 0, n_ = 0;
};

}  // namespace

std::unique_ptr<MultiSeriesLml> make_cholmod_lml(const std::vector<Series>& series, const GpOptions& options) {
  return std::make_unique<CholmodLml>(series, options);
}

}  // namespace foresight::predictor
