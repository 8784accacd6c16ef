// Which AV acts how (paper Algorithm 4, the actor's side): the slot in training acts with the
// online weights w+, every other slot with the frozen copy w- (with w+ until a frozen copy has
// arrived); each acts epsilon-greedily, uniformly at random until it has weights at all. With a
// safety prioritizer (paper Algorithm 3, training mode) the epsilon-greedy policy proposes the
// actions in turn (safety::exploration_order) and the first safe one is taken; the masked ones
// are returned for the replay (Algorithm 4: stored with r_unsafe and no next state). An
// actor-critic network (A2C) acts on-policy instead: actions drawn from softmax(logits), epsilon
// unused; with a prioritizer, its proposals in the order sampled (safety::sampled_order).
#pragma once

#include "weights_inbox.hpp"

#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <cstdint>
#include <memory>
#include <vector>

namespace foresight::actor {

/// True when AV `slot` of an environment with `agents` AVs acts with w+.
bool acts_online(int slot, uint32_t training_slot, int agents, bool have_frozen);

class PolicyRunner {
 public:
  PolicyRunner(const nets::NetworkShape& shape, const std::string& device, uint32_t actor_id);
  ~PolicyRunner();
  /// VFN+P: before choosing, the prediction chain runs for every AV still driving (with `hpn`
  /// once model 0 has arrived, persistence frames before) and each VFN input is the history
  /// followed by the chain's frames (shape.frames = history + chain steps).
  void enable_prediction(std::unique_ptr<predictor::HybridPredictiveNetwork> hpn,
                         std::unique_ptr<predictor::EnvChain> chain);
  /// The chain's output of the last choose() (nullptr without prediction): the step recorder
  /// sends it, the "hpn-gp" look-ahead reads it.
  const predictor::EnvChain* chain() const { return chain_.get(); }
  std::vector<predictor::ChainPrediction>* chain_predictions();
  int64_t hpn_version() const { return hpn_version_; }
  /// Loads whatever new weights the inbox holds (a bad blob is logged and the old weights kept).
  void load_new_weights(WeightsInbox& inbox);
  /// Fills actions[k] and online[k] (1: acted with w+) for every AV of `env`. With a
  /// `prioritizer`, choices[k] is what it decided for AV k (masked actions, fallback); without
  /// one, choices is left empty (it may be nullptr then).
  void choose(env::MultiAgentEnv& env, uint32_t training_slot, double epsilon, RandomStream& rng,
              std::vector<sim::MetaAction>* actions, std::vector<int>* online,
              safety::SafetyPrioritizer* prioritizer = nullptr, std::vector<safety::SafeChoice>* choices = nullptr);

  int64_t online_version() const { return online_version_; }
  /// Parameters of the value network (w+ and w- have the same).
  int64_t parameter_count() const { return online_.parameter_count(); }
  int64_t frozen_version() const { return frozen_version_; }

 private:
  void act(nets::QPolicy& policy, int64_t version, const std::vector<int>& slots, env::MultiAgentEnv& env,
           double epsilon, RandomStream& rng, std::vector<sim::MetaAction>* actions,
           safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices);

  nets::NetworkShape shape_;
  uint32_t actor_id_;
  nets::QPolicy online_, frozen_;
  int64_t online_version_ = -1, frozen_version_ = -1;
  std::unique_ptr<predictor::HybridPredictiveNetwork> hpn_;
  std::unique_ptr<predictor::EnvChain> chain_;
  int64_t hpn_version_ = -1;
  std::vector<float> stacks_, q_;
  std::vector<uint8_t> blob_;
};

}  // namespace foresight::actor
