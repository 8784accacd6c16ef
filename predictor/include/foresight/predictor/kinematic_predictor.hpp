// The family of kinematic predictors (one vehicle's future t, x, y, v, psi from its observed
// track) behind one interface, and the factory keyed by the method names the paper's comparison
// uses: cs, ca, gp-direct, gp-indirect (here) and lstm-direct, lstm-indirect, ae-direct,
// ae-indirect (libtorch, trained models: sequence_predictors.hpp, whose make_any_kinematic_predictor
// makes all eight).
#pragma once

#include "foresight/predictor/gp_fit.hpp"
#include "foresight/predictor/track.hpp"

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

/// A method that exists in the comparison but cannot be made here (the libtorch ones need a model).
class NotImplementedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class KinematicPredictor {
 public:
  virtual ~KinematicPredictor() = default;
  virtual const char* name() const = 0;
  /// Predicts the state at each of `times` [s] (increasing, after track.back().t) from `track`
  /// (increasing times, at least 2 samples). Returns one row per time. Non-const because
  /// predictors keep workspaces; use one object per thread.
  virtual Track predict(const Track& track, const std::vector<double>& times) = 0;
};

/// The GP predictors' window when PredictorOptions::history is 0: the exact GP costs O(n^3) in
/// the samples it conditions on, so an unbounded default made a long track take seconds.
inline constexpr int kDefaultGpHistory = 200;

struct PredictorOptions {
  GpOptions gp;
  FitOptions fit;
  /// Use only the last `history` samples of a track (0: the last kDefaultGpHistory) [-]. The
  /// paper's window is 2 s (20 samples at 10 Hz).
  int history = 0;
  /// Online mode: when set, the GP predictors condition on these fitted hyperparameters instead
  /// of fitting per vehicle. Indirect uses speed [m/s] and heading [rad] series, direct x and y [m].
  std::optional<GpHyperparameters> speed, heading, x, y;
};

/// The method names, in the paper's order.
const std::vector<std::string>& kinematic_method_names();

/// cs, ca, gp-direct, gp-indirect. Throws NotImplementedError for the libtorch methods (they need
/// a trained model: make_any_kinematic_predictor in sequence_predictors.hpp makes all eight) and
/// std::invalid_argument for an unknown name (the message lists the known ones).
std::unique_ptr<KinematicPredictor> make_kinematic_predictor(const std::string& method,
                                                             const PredictorOptions& options = {});

}  // namespace foresight::predictor
