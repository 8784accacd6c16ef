// The safety prioritizer's kinematic look-ahead (paper Algorithm 2, "get kinematic predictions
// for all vehicles c in C"): the predicted world-frame states of the vehicles an agent perceives
// (its current K rows after the ego: HVs and other AVs alike) at requested future times. One
// interface, several methods: constant speed ("cs", the Safe DQN baseline), GP-indirect
// ("gp-indirect", VFN) and the HPN chain's GP-corrected K' ("hpn-gp", VFN+P: it reads the chain's
// output, made by env_chain.hpp, instead of predicting by itself). Library foresight_predict_data
// (it reads a MultiAgentEnv).
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/predictor/k_correction.hpp"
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

/// The HPN prediction chain's output for one agent at one observation (paper Algorithm 1; filled
/// by EnvChain, env_chain.hpp).
struct ChainPrediction {
  double time = -1;       ///< simulation time of the observation [s]; -1: never predicted
  int steps = 0;          ///< M
  double interval = 1;    ///< [s] between chain steps (1 / policy frequency)
  std::vector<float> vm;  ///< o'_{t+1..t+M}: M x [C][H][W]
  std::vector<float> k;   ///< K': M x rows x 5 (the GP-corrected rows where the correction had them)
  std::vector<RowFuture> rows;  ///< the kinematic futures of the current K's rows (row 0 the ego) the correction came from
  int64_t hpn_version = -1;     ///< the HPN weights; -1: none (persistence frames)
};

/// "hpn-gp": each perceived vehicle (row r of the current K) is where the chain's corrected K' puts
/// it at t + m * interval, m = 1..M: the row's kinematic future where the GP correction replaced
/// the row (K' equals it there). A row without one (its track has fewer than 2 samples: just after
/// a reset, when the HPN's input window is the reset frame repeated) moves at constant speed, as in
/// every look-ahead, not where the HPN's own row puts it (that made a trained HPN's first
/// decisions of an episode unsafe: test ChainLookAhead.rowsWithoutAGpFutureMoveAtConstantSpeed...).
/// Between the chain's instants the state is interpolated linearly from the current one; after the
/// last it moves at constant velocity. `predictions` (indexed by agent)
/// must hold agent k's chain made at the current simulation time: predict() throws
/// std::logic_error otherwise (the chain must run before the prioritizer).
std::unique_ptr<LookAhead> make_chain_look_ahead(const std::vector<ChainPrediction>* predictions);

/// The look-ahead method names: "cs", "gp-indirect", "hpn-gp", "hpn-gp+gp-indirect" (both: every
/// vehicle as each predicts it, so a time to collision is the smaller of the two).
const std::vector<std::string>& look_ahead_names();

/// Whether look-ahead `method` reads the HPN chain's predictions ("hpn-gp", alone or in a union):
/// it needs the chain (the config's prediction section enabled) to be made.
bool look_ahead_reads_chain(const std::string& method);

/// GP-indirect's defaults for the look-ahead: the GpOptions and FitOptions defaults with fixed,
/// shared hyperparameters for speed and heading (online conditioning, no per-vehicle fit), fitted
/// with `foresight-predict fit-gp` on recorded tracks of all five scenarios
/// (predictor/config/look_ahead_gp.json; docs/safety.md says how).
PredictorOptions default_look_ahead_options();

/// The one factory of look-aheads: "cs", "gp-indirect" (`options` only matter for the GP; without
/// fixed hyperparameters it fits each vehicle's series per call, ~100x slower) or "hpn-gp" (reads
/// `chain`, the predictions of the HPN chain that runs before the prioritizer: the actor's and the
/// evaluator's EnvChain), or two of them joined by "+" ("hpn-gp+gp-indirect": each vehicle as
/// both predict it, side by side, so that the prioritizer's time to collision is the smaller).
/// Throws std::invalid_argument for another name (the message lists the known ones) and for
/// "hpn-gp" without a chain.
std::unique_ptr<LookAhead> make_look_ahead(const std::string& method,
                                           const PredictorOptions& options = default_look_ahead_options(),
                                           const std::vector<ChainPrediction>* chain = nullptr);

}  // namespace foresight::predictor
