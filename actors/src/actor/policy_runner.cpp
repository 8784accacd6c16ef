#include "policy_runner.hpp"

#include "foresight/common/log.hpp"
#include "foresight/nets/hpn_weights.hpp"

#include <algorithm>
#include <stdexcept>

namespace foresight::actor {

bool acts_online(int slot, uint32_t training_slot, int agents, bool have_frozen) {
  return !have_frozen || static_cast<uint32_t>(slot) == training_slot % static_cast<uint32_t>(agents);
}

PolicyRunner::PolicyRunner(const nets::NetworkShape& shape, const std::string& device, uint32_t actor_id)
    : shape_(shape), actor_id_(actor_id), online_(shape, device), frozen_(shape, device) {}

PolicyRunner::~PolicyRunner() = default;

void PolicyRunner::enable_prediction(std::unique_ptr<predictor::HybridPredictiveNetwork> hpn,
                                     std::unique_ptr<predictor::EnvChain> chain) {
  if (!hpn || !chain) throw std::invalid_argument("PolicyRunner: prediction needs an HPN and a chain");
  if (hpn->shape().window + chain->steps() != shape_.frames) {
    throw std::invalid_argument("PolicyRunner: " + std::to_string(hpn->shape().window) + " history + " +
                                std::to_string(chain->steps()) + " predicted frames, the VFN takes " +
                                std::to_string(shape_.frames));
  }
  hpn_ = std::move(hpn);
  chain_ = std::move(chain);
}

std::vector<predictor::ChainPrediction>* PolicyRunner::chain_predictions() {
  return chain_ ? chain_->mutable_predictions() : nullptr;
}

void PolicyRunner::load_new_weights(WeightsInbox& inbox) {
  auto load = [&](int model, nets::QPolicy& policy, int64_t* version) {
    const int64_t v = inbox.take_weights(model, &blob_);
    if (v < 0) return;
    try {
      policy.load_weights(blob_);
      *version = v;
      inbox.loaded(model, v, true);
    } catch (const std::exception& e) {
      log::warn("actor ", actor_id_, ": rejected ", model == 1 ? "online" : "frozen", " weights v", v, ": ", e.what());
      inbox.loaded(model, v, false);
    }
  };
  load(1, online_, &online_version_);
  load(2, frozen_, &frozen_version_);
  if (hpn_) {
    const int64_t v = inbox.take_weights(0, &blob_);
    if (v < 0) return;
    try {
      nets::load_hpn_weights(*hpn_, blob_);
      log::info("actor ", actor_id_, ": HPN weights v", v, hpn_version_ < 0 ? " arrived: the chain predicts with them" : "");
      hpn_version_ = v;
      inbox.loaded(0, v, true);
    } catch (const std::exception& e) {
      log::warn("actor ", actor_id_, ": rejected HPN weights v", v, ": ", e.what());
      inbox.loaded(0, v, false);
    }
  }
}

void PolicyRunner::choose(env::MultiAgentEnv& env, uint32_t training_slot, double epsilon, RandomStream& rng,
                          std::vector<sim::MetaAction>* actions, std::vector<int>* online,
                          safety::SafetyPrioritizer* prioritizer, std::vector<safety::SafeChoice>* choices) {
  const int n = env.agent_count();
  actions->resize(n);
  online->assign(n, 0);
  if (prioritizer != nullptr) {
    if (choices == nullptr) throw std::invalid_argument("PolicyRunner::choose: a prioritizer needs a choices vector");
    choices->resize(n);  // entries keep their buffers from step to step
    for (safety::SafeChoice& c : *choices) {
      c.masked.clear();
      c.fallback = false;
    }
  } else if (choices != nullptr) {
    choices->clear();
  }
  // VFN+P: one batched chain for every AV still driving
  if (chain_) chain_->run(env, hpn_version_ >= 0 ? hpn_.get() : nullptr, hpn_version_);
  std::vector<int> with_online, with_frozen;
  for (int k = 0; k < n; ++k) {
    (*online)[k] = acts_online(k, training_slot, n, frozen_version_ >= 0);
    ((*online)[k] ? with_online : with_frozen).push_back(k);
  }
  act(online_, online_version_, with_online, env, epsilon, rng, actions, prioritizer, choices);
  act(frozen_, frozen_version_, with_frozen, env, epsilon, rng, actions, prioritizer, choices);
}

void PolicyRunner::act(nets::QPolicy& policy, int64_t version, const std::vector<int>& slots, env::MultiAgentEnv& env,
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
  if (version >= 0) policy.q_values(stacks_.data(), static_cast<int>(slots.size()), q_.data());
  // An actor-critic's policy is stochastic (A2C, on-policy): its actions are drawn from
  // softmax(logits), epsilon is not used; without weights yet the logits are 0 (uniform).
  const bool sampled = shape_.head == nets::Head::kActorCritic;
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

}  // namespace foresight::actor
