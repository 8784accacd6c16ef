// Hyperparameter fits by maximising the log-marginal likelihood (LML) over log-parameters with the
// bounded L-BFGS of lbfgs.hpp and a few restarts from seeded points. The first start is `initial`;
// restarts are drawn uniformly in log-space inside `restart_box`, a plausible region for
// normalised targets sampled over seconds. (scikit-learn draws them in the whole bounds, where
// most starts with a large noise variance stall on the all-noise plateau.)
//   - fit_series: one series (the per-vehicle fit of the paper's GP, scikit-learn's fit()).
//   - fit_shared: one hyperparameter set for many independent series (offline, over tracks): the
//     summed LML is that of the block-diagonal system, evaluated either block by block with dense
//     Eigen Cholesky or as one sparse matrix with CHOLMOD (see MultiSeriesLml).
#pragma once

#include "foresight/predictor/gaussian_process.hpp"
#include "foresight/predictor/lbfgs.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace foresight::predictor {

struct FitOptions {
  GpHyperparameters initial;  ///< first start (scikit-learn's kernel defaults: all 1)
  GpBounds bounds;
  /// Region the restart points are drawn from (inside `bounds`).
  GpBounds restart_box{{1e-2, 1e-2, 0.1, 1e-4}, {1e2, 1e1, 10.0, 1e-1}};
  int restarts = 0;           ///< extra starts after `initial` [-] (scikit-learn's default)
  uint64_t seed = 0;          ///< stream seed of the restart points
  LbfgsOptions lbfgs;
};

struct FitResult {
  GpHyperparameters hyperparameters;
  double log_marginal_likelihood = 0.0;  ///< at the optimum, of the normalised targets [nats]
  int starts = 0;                        ///< starts that produced a finite LML
  int evaluations = 0;                   ///< LML + gradient evaluations over all starts
  bool converged = false;                ///< the best start met a tolerance
  LbfgsStatus status = LbfgsStatus::kNonFiniteStart;  ///< how the best start's optimisation ended
};

/// The log-space starting points a fit uses: `initial`, then `restarts` seeded draws.
std::vector<LogParameters> start_points(const FitOptions& options);

/// Fits the hyperparameters of `gp` (set_data already called) and leaves it conditioned on the
/// optimum. Throws GpError if no start gives a finite LML.
FitResult fit_series(GaussianProcess& gp, const FitOptions& options = {});

/// One series: times [s], values [y].
struct Series {
  Eigen::VectorXd t;
  Eigen::VectorXd y;
};

enum class LmlBackend { kDenseBlocks, kCholmod };
const char* backend_name(LmlBackend backend);

/// Summed LML (and gradient) of independent series sharing hyperparameters. Each series is
/// normalised and time-centred on its own, as a per-series fit would. Construction does the
/// one-off work (normalisation, CHOLMOD's symbolic analysis); evaluate() is the per-iteration cost.
class MultiSeriesLml {
 public:
  virtual ~MultiSeriesLml() = default;
  /// Summed LML [nats], -infinity if some block stays indefinite; writes dLML/d(log-parameters).
  virtual double evaluate(const GpHyperparameters& h, LogParameters* gradient) = 0;
  virtual int series_count() const = 0;
  virtual int sample_count() const = 0;
};

/// Throws GpError for empty input or a series with mismatched sizes.
std::unique_ptr<MultiSeriesLml> make_multi_series_lml(const std::vector<Series>& series, LmlBackend backend,
                                                      const GpOptions& options = {});

/// Offline fit of one shared hyperparameter set over all series.
FitResult fit_shared(MultiSeriesLml& objective, const FitOptions& options = {});

}  // namespace foresight::predictor
