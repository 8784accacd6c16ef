// The HPN prediction chain (paper Algorithm 1) run on a live MultiAgentEnv for the AVs of a scene,
// batched: each AV's window of VM and K frames (its observation history), the GP-indirect
// correction of K (k_correction.hpp), one batched HPN call per chain step. What VFN+P's actors run
// every policy step: the predicted frames extend the VFN's input, K' feeds the safety
// prioritizer's "hpn-gp" look-ahead (look_ahead.hpp). Library foresight_env_chain (the HPN's
// libtorch stays private).
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/look_ahead.hpp"

#include <memory>
#include <vector>

namespace foresight::predictor {

/// The HPN shape an environment's observations need: its layers, raster and K rows, a window of
/// `window` frames (its history length), `latent` and `maps` (HpnShape).
HpnShape hpn_shape_for(const env::ObservationConfig& observation, int window, int latent, int maps = 32);

/// VFN+P's input for one agent (paper: s_t = [o_{t-N..t}, o'_{t+1..t+M}]): the history stack
/// oldest first (MultiAgentEnv::copy_vm_stack), then the chain's predicted frames in time order,
/// (history_length() + prediction.steps) x [C][H][W] floats into `out`. Throws
/// std::invalid_argument when `prediction` is not of this observation's frame size.
void write_vfn_input(const env::MultiAgentEnv& env, int agent, const ChainPrediction& prediction, float* out);

/// The decision network's whole input for one agent, as every process builds it (the actor's
/// policy runner, the evaluator): `frames` history frames (MultiAgentEnv::copy_vm_stack), or with
/// `prediction` VFN+P's stack (write_vfn_input); then, with `k_floats` > 0 (the kinematic input,
/// nets::NetworkShape::k_floats), K of each history frame oldest first and the chain's K' of each
/// predicted frame. Throws std::invalid_argument when k_floats is not the stack's frames x K rows x 5.
void write_network_input(const env::MultiAgentEnv& env, int agent, int frames, int k_floats,
                         const ChainPrediction* prediction, float* out);

class EnvChain {
 public:
  /// `steps` M chain steps `interval` [s] apart (1 / policy frequency); `gp` the GP-indirect
  /// options of the K correction. Throws std::invalid_argument for steps < 1 or interval <= 0.
  EnvChain(int steps, double interval, const PredictorOptions& gp);
  ~EnvChain();

  /// Predicts for `agents` of `env`: every listed agent's ChainPrediction is replaced (time = now).
  /// With `hpn` nullptr (no HPN weights yet) the frames are persistence (each o' = the current
  /// frame) and K' is the GP correction over the current K. Throws std::invalid_argument when the
  /// HPN's shape does not match the environment's observation (layers, raster, K rows, window =
  /// history length).
  void run(const env::MultiAgentEnv& env, HybridPredictiveNetwork* hpn, const std::vector<int>& agents,
           int64_t hpn_version = -1);
  /// The same for every agent still driving (the actors', the evaluator's call each policy step).
  void run(const env::MultiAgentEnv& env, HybridPredictiveNetwork* hpn, int64_t hpn_version = -1);
  /// Indexed by agent (sized to the environment's agent count at the last run).
  const std::vector<ChainPrediction>& predictions() const { return predictions_; }
  std::vector<ChainPrediction>* mutable_predictions() { return &predictions_; }
  int steps() const { return steps_; }

 private:
  int steps_;
  double interval_;
  std::unique_ptr<KinematicPredictor> gp_;
  std::vector<ChainPrediction> predictions_;
  std::vector<float> vm_windows_, k_windows_;
  std::vector<KCorrection> corrections_;
  std::vector<const KCorrection*> correction_ptrs_;
  std::vector<int> driving_;
  std::vector<ChainResult> results_;
};

}  // namespace foresight::predictor
