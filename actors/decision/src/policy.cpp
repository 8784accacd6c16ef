#include "foresight/decision/policy.hpp"

#include "foresight/nets/hpn_weights.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>

namespace foresight::decision {

bool acts_online(int slot, uint32_t training_slot, int agents, bool have_frozen) {
  return !have_frozen || static_cast<uint32_t>(slot) == training_slot % static_cast<uint32_t>(agents);
}

Policy::Policy(const nets::NetworkShape& shape, const std::string& device, Kind kind)
    : shape_(shape), kind_(kind), online_(shape, device), frozen_(shape, device) {}

Policy::~Policy() = default;

void Policy::enable_prediction(std::unique_ptr<predictor::HybridPredictiveNetwork> hpn,
                               std::unique_ptr<predictor::EnvChain> chain) {
  if (!hpn || !chain) throw std::invalid_argument("decision::Policy: prediction needs an HPN and a chain");
  if (hpn->shape().window + chain->steps() != shape_.frames) {
    throw std::invalid_argument("decision::Policy: " + std::to_string(hpn->shape().window) + " history + " +
                                std::to_string(chain->steps()) + " predicted frames, the VFN takes " +
                                std::to_string(shape_.frames));
  }
  hpn_ = std::move(hpn);
  chain_ = std::move(chain);
}

std::vector<predictor::ChainPrediction>* Policy::chain_predictions() { return chain_ ? chain_->mutable_predictions() : nullptr; }

std::unique_ptr<safety::SafetyPrioritizer> Policy::make_prioritizer(const safety::SafetyConfig& config) {
  return std::make_unique<safety::SafetyPrioritizer>(config, chain_predictions());
}

void Policy::load_weights(bool frozen, const std::vector<uint8_t>& blob, int64_t version) {
  (frozen ? frozen_ : online_).load_weights(blob);
  (frozen ? frozen_version_ : online_version_) = version;
}

void Policy::load_hpn_weights(const std::vector<uint8_t>& blob, int64_t version) {
  if (!hpn_) throw std::logic_error("decision::Policy: HPN weights without prediction enabled");
  nets::load_hpn_weights(*hpn_, blob);
  hpn_version_ = version;
}

void Policy::choose(env::MultiAgentEnv& env, uint32_t training_slot, double epsilon, RandomStream& rng,
                    std::vector<sim::MetaAction>* actions, std::vector<int>* online, safety::SafetyPrioritizer* prioritizer,
                    std::vector<safety::SafeChoice>* choices) {
  const int n = env.agent_count();
  actions->resize(n);
  online->assign(n, 0);
  has_values_.assign(static_cast<size_t>(n), 0);
  values_.resize(static_cast<size_t>(n) * static_cast<size_t>(shape_.actions));
  if (prioritizer != nullptr) {
    if (choices == nullptr) throw std::invalid_argument("decision::Policy::choose: a prioritizer needs a choices vector");
    choices->resize(n);  // entries keep their buffers from step to step
    for (safety::SafeChoice& c : *choices) {
      c.masked.clear();
      c.fallback = false;
    }
  } else if (choices != nullptr) {
    choices->clear();
  }
  // VFN+P: one batched chain for every AV still driving (also under a baseline: the "hpn-gp"
  // look-ahead reads it)
  if (chain_) chain_->run(env, hpn_version_ >= 0 ? hpn_.get() : nullptr, hpn_version_);
  if (kind_ != Kind::kNetwork) return act_baseline(env, rng, actions, prioritizer, choices);
  if (greedy_) epsilon = 0.0;
  std::vector<int> with_online, with_frozen;
  for (int k = 0; k < n; ++k) {
    (*online)[k] = acts_online(k, training_slot, n, frozen_version_ >= 0);
    ((*online)[k] ? with_online : with_frozen).push_back(k);
  }
  act(online_, online_version_, with_online, env, epsilon, rng, actions, prioritizer, choices);
  act(frozen_, frozen_version_, with_frozen, env, epsilon, rng, actions, prioritizer, choices);
}

const float* Policy::last_values(int agent) const {
  if (agent < 0 || static_cast<size_t>(agent) >= has_values_.size() || !has_values_[static_cast<size_t>(agent)]) return nullptr;
  return values_.data() + static_cast<size_t>(agent) * shape_.actions;
}

void Policy::act_baseline(env::MultiAgentEnv& env, RandomStream& rng, std::vector<sim::MetaAction>* actions,
                          safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices) {
  // Always-IDLE under the prioritizer: IDLE first, then the careful actions before the others.
  static constexpr std::array<sim::MetaAction, sim::kActionCount> kIdleOrder{
      sim::MetaAction::kIdle, sim::MetaAction::kSlower, sim::MetaAction::kLaneLeft, sim::MetaAction::kLaneRight,
      sim::MetaAction::kFaster};
  static const std::array<float, sim::kActionCount> kNoQ{};
  for (int k = 0; k < env.agent_count(); ++k) {
    if (env.agent(k).done) continue;  // the environment ignores its action
    if (prioritizer == nullptr) {     // (random: the draws of the runs before the prioritizer existed)
      (*actions)[k] = kind_ == Kind::kIdle ? sim::MetaAction::kIdle : static_cast<sim::MetaAction>(rng.integer(sim::kActionCount));
      continue;
    }
    const auto order = kind_ == Kind::kIdle ? kIdleOrder : safety::exploration_order(kNoQ.data(), 1.0, rng);
    prioritizer->choose(env, k, order, &(*choices)[k]);
    (*actions)[k] = (*choices)[k].action;
  }
}

void Policy::act(nets::QPolicy& policy, int64_t version, const std::vector<int>& slots, env::MultiAgentEnv& env,
                 double epsilon, RandomStream& rng, std::vector<sim::MetaAction>* actions,
                 safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices) {
  if (slots.empty()) return;
  const size_t stack = static_cast<size_t>(shape_.stack_floats());
  stacks_.resize(stack * slots.size());
  q_.resize(static_cast<size_t>(shape_.actions) * slots.size());
  for (size_t j = 0; j < slots.size(); ++j) {
    float* out = stacks_.data() + j * stack;
    if (chain_ && env.agent(slots[j]).done) {  // not predicted, and the environment ignores its action
      std::fill(out, out + stack, 0.0f);
    } else {  // s_t = [o_{t-N..t}(, o'_{t+1..t+M})(, K, K')]
      predictor::write_network_input(env, slots[j], shape_.frames, shape_.k_floats,
                                     chain_ ? &chain_->predictions()[static_cast<size_t>(slots[j])] : nullptr, out);
    }
  }
  if (version >= 0) {
    policy.q_values(stacks_.data(), static_cast<int>(slots.size()), q_.data());
    for (size_t j = 0; j < slots.size(); ++j) {
      if (env.agent(slots[j]).done) continue;
      std::copy_n(q_.data() + j * shape_.actions, shape_.actions, values_.data() + static_cast<size_t>(slots[j]) * shape_.actions);
      has_values_[static_cast<size_t>(slots[j])] = 1;
    }
  }
  // An actor-critic's policy is stochastic (A2C, on-policy): its actions are drawn from
  // softmax(logits), epsilon is not used; without weights yet the logits are 0 (uniform).
  const bool sampled = shape_.head == nets::Head::kActorCritic && !greedy_;
  if (sampled && version < 0) std::fill(q_.begin(), q_.end(), 0.0f);
  if (prioritizer != nullptr) {
    if (version < 0) std::fill(q_.begin(), q_.end(), 0.0f);  // no weights yet: every proposal is random
    for (size_t j = 0; j < slots.size(); ++j) {
      const int k = slots[j];
      if (env.agent(k).done) continue;  // the environment ignores its action
      const float* scores = q_.data() + j * shape_.actions;
      const auto order = sampled ? safety::sampled_order(scores, rng)
                                 : safety::exploration_order(scores, version < 0 ? 1.0 : epsilon, rng);
      prioritizer->choose(env, k, order, &(*choices)[k]);
      (*actions)[k] = (*choices)[k].action;
    }
    return;
  }
  for (size_t j = 0; j < slots.size(); ++j) {
    int a;
    if (sampled) {
      a = static_cast<int>(safety::sampled_order(q_.data() + j * shape_.actions, rng)[0]);
    } else if (version < 0 || rng.uniform() < epsilon) {
      a = rng.integer(sim::kActionCount);
    } else {
      const float* qs = q_.data() + j * shape_.actions;
      a = static_cast<int>(std::max_element(qs, qs + shape_.actions) - qs);
    }
    (*actions)[slots[j]] = static_cast<sim::MetaAction>(a);
  }
}

}  // namespace foresight::decision
