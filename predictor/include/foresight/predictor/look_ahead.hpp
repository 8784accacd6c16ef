// The safety prioritizer's kinematic look-ahead (paper Algorithm 2, "get kinematic predictions
// for all vehicles c in C"): the predicted world-frame states of the vehicles an agent perceives
// (its current K rows after the ego: HVs and other AVs alike) at requested future times. One
// interface, several methods: constant speed ("cs", the Safe DQN baseline) and GP-indirect
// ("gp-indirect", VFN) here; the HPN chain's GP-corrected K' is the next one. Library
// foresight_predict_data (it reads a MultiAgentEnv).
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/track.hpp"

#include <memory>
#include <string>
#include <vector>

namespace foresight::predictor {

/// One perceived vehicle's footprint and its predicted states, one per requested time (world frame).
struct PerceivedFuture {
  int vehicle_id = -1;
  double length = 5, width = 2;  ///< [m]
  Track states;
};

class LookAhead {
 public:
  virtual ~LookAhead();
  virtual const char* name() const = 0;
  /// Predicts the vehicles of agent `agent`'s current K rows (rows 1.., not the ego, not padding),
  /// in row order, at `times` [s, absolute simulation time, increasing, after now]. A vehicle with
  /// fewer than 2 track samples (just after reset) moves at constant speed along its heading from
  /// its current state. `out` is resized to the vehicles found; its buffers are reused.
  /// Throws std::invalid_argument for a bad agent or times not after now.
  virtual void predict(const env::MultiAgentEnv& env, int agent, const std::vector<double>& times,
                       std::vector<PerceivedFuture>* out) = 0;
};

/// The look-ahead method names: "cs", "gp-indirect".
const std::vector<std::string>& look_ahead_names();

/// GP-indirect's defaults for the look-ahead: the GpOptions and FitOptions defaults with fixed,
/// shared hyperparameters for speed and heading (online conditioning, no per-vehicle fit), fitted
/// with `foresight-predict fit-gp` on recorded tracks of all five scenarios
/// (predictor/config/look_ahead_gp.json; docs/safety.md says how).
PredictorOptions default_look_ahead_options();

/// "cs" or "gp-indirect" (`options` only matter for the GP; without fixed hyperparameters it
/// fits each vehicle's series per call, ~100x slower). Throws std::invalid_argument for another
/// name (the message lists the known ones).
std::unique_ptr<LookAhead> make_look_ahead(const std::string& method,
                                           const PredictorOptions& options = default_look_ahead_options());

}  // namespace foresight::predictor
