// The decision: how the AVs of an environment choose their actions, for the actor (training) and
// the evaluator alike (docs/architecture.md, "The walk of one decision").
//
// Network policies (paper Algorithm 4, the actor's side): the slot in training acts with the
// online weights w+, every other slot with the frozen copy w- (with w+ until a frozen copy has
// arrived); each acts epsilon-greedily, uniformly at random until it has weights at all. VFN+P
// runs the HPN chain for every AV still driving first (its frames extend the VFN's input). With a
// safety prioritizer (paper Algorithm 3) the policy proposes the actions in turn
// (safety::exploration_order) and the first safe one is taken; the masked ones are returned (the
// actor stores them with r_unsafe and no next state). An actor-critic network (A2C) acts
// on-policy: actions drawn from softmax(logits), epsilon unused; greedy (evaluation) takes the
// most probable. Baselines: always-IDLE (under a prioritizer IDLE first, then the careful
// actions) and uniformly random.
#pragma once

#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <cstdint>
#include <memory>
#include <vector>

namespace foresight::decision {

/// True when AV `slot` of an environment with `agents` AVs acts with w+.
bool acts_online(int slot, uint32_t training_slot, int agents, bool have_frozen);

enum class Kind {
  kNetwork,  ///< the value network (or actor-critic) of `shape`
  kIdle,     ///< always IDLE
  kRandom,   ///< uniformly random
};

class Policy {
 public:
  Policy(const nets::NetworkShape& shape, const std::string& device, Kind kind = Kind::kNetwork);
  virtual ~Policy();
  Policy(const Policy&) = delete;
  Policy& operator=(const Policy&) = delete;

  /// VFN+P: before choosing, the prediction chain runs for every AV still driving (with `hpn`
  /// once its weights are loaded, persistence frames before) and each VFN input is the history
  /// followed by the chain's frames (shape.frames = history + chain steps). Throws
  /// std::invalid_argument when they do not add up.
  void enable_prediction(std::unique_ptr<predictor::HybridPredictiveNetwork> hpn, std::unique_ptr<predictor::EnvChain> chain);
  /// The chain's output of the last choose() (nullptr without prediction): the actor's step
  /// recorder sends it, the "hpn-gp" look-ahead reads it.
  const predictor::EnvChain* chain() const { return chain_.get(); }
  std::vector<predictor::ChainPrediction>* chain_predictions();
  /// The safety prioritizer of `config` with its look-ahead made by the one factory
  /// (predictor::make_look_ahead; "hpn-gp" reads this policy's chain: enable_prediction first).
  std::unique_ptr<safety::SafetyPrioritizer> make_prioritizer(const safety::SafetyConfig& config);

  /// Loads a weights blob into w+ (`frozen`: w-), acting with it as `version` from now on.
  /// Throws (the weights before are kept) when the blob does not fit the network.
  void load_weights(bool frozen, const std::vector<uint8_t>& blob, int64_t version);
  /// Acts with w+ as it was initialised (the untrained network) as `version`.
  void use_initial_weights(int64_t version = 0) { online_version_ = version; }
  /// Loads HPN weights (VFN+P), predicting with them as `version`; throws when they do not fit.
  void load_hpn_weights(const std::vector<uint8_t>& blob, int64_t version);
  /// Evaluation: epsilon is ignored (0) and an actor-critic takes its most probable action.
  void set_greedy(bool greedy) { greedy_ = greedy; }

  /// Fills actions[k] and online[k] (1: acted with w+) for every AV of `env`. With a
  /// `prioritizer`, choices[k] is what it decided for AV k (masked actions, fallback); without
  /// one, choices is left empty (it may be nullptr then).
  void choose(env::MultiAgentEnv& env, uint32_t training_slot, double epsilon, RandomStream& rng,
              std::vector<sim::MetaAction>* actions, std::vector<int>* online,
              safety::SafetyPrioritizer* prioritizer = nullptr, std::vector<safety::SafeChoice>* choices = nullptr);

  /// The network's values of AV `agent`'s actions at the last choose(): shape.actions Q-values
  /// (an actor-critic's logits), or nullptr (a baseline, no weights yet, or an AV already done).
  /// What foresight-monitor's page shows of one AV (actor::AvWatch).
  const float* last_values(int agent) const;
  /// True when last_values() are an actor-critic's logits, not Q-values.
  bool values_are_logits() const { return shape_.head == nets::Head::kActorCritic; }

  Kind kind() const { return kind_; }
  int64_t online_version() const { return online_version_; }
  int64_t frozen_version() const { return frozen_version_; }
  int64_t hpn_version() const { return hpn_version_; }
  bool has_hpn() const { return hpn_ != nullptr; }
  /// Parameters of the value network (w+ and w- have the same).
  int64_t parameter_count() const { return online_.parameter_count(); }

 private:
  void act(nets::QPolicy& policy, int64_t version, const std::vector<int>& slots, env::MultiAgentEnv& env,
           double epsilon, RandomStream& rng, std::vector<sim::MetaAction>* actions,
           safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices);
  void act_baseline(env::MultiAgentEnv& env, RandomStream& rng, std::vector<sim::MetaAction>* actions,
                    safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices);

  nets::NetworkShape shape_;
  Kind kind_;
  nets::QPolicy online_, frozen_;
  int64_t online_version_ = -1, frozen_version_ = -1;
  std::unique_ptr<predictor::HybridPredictiveNetwork> hpn_;
  std::unique_ptr<predictor::EnvChain> chain_;
  int64_t hpn_version_ = -1;
  bool greedy_ = false;
  std::vector<float> stacks_, q_;
  std::vector<float> values_;      // per AV: shape.actions values of the last choose()
  std::vector<uint8_t> has_values_;  // per AV: 1 where values_ holds them
};

}  // namespace foresight::decision
