#include "step_recorder.hpp"

#include <algorithm>

namespace foresight::actor {

uint64_t stream_key(uint32_t actor, int env, int agent, uint64_t episode) {
  return (static_cast<uint64_t>(actor) << 44) ^ (static_cast<uint64_t>(env) << 36) ^
         (static_cast<uint64_t>(agent) << 30) ^ (episode & ((1ULL << 30) - 1));
}

void StepRecorder::before(const env::MultiAgentEnv& env, int env_index, uint64_t episode,
                          const std::vector<sim::MetaAction>& actions, const std::vector<safety::SafeChoice>& choices) {
  const int n = env.agent_count();
  const size_t frame = env.config().observation.frame_floats();
  steps_.resize(n);
  live_.assign(n, 0);
  masked_.clear();
  for (int k = 0; k < n; ++k) {
    if (env.agent(k).done) continue;
    live_[k] = 1;
    msg::AgentStep& s = steps_[k];
    s.stream(stream_key(actor_, env_index, k, episode));
    s.t(static_cast<uint32_t>(env.simulation().steps()));
    s.agent(static_cast<uint8_t>(k));
    s.action(static_cast<uint8_t>(actions[k]));
    s.frame().resize(frame);
    codec_.encode(env.vm_frame(k, 0), frame, s.frame().data());
    s.hpn_version(-1);
    if (chain_ != nullptr || kinematics_) {  // K of s_t (VFN+P's HPN pairs, the network's K block)
      const size_t kf = static_cast<size_t>(env.config().observation.k_rows()) * env::ObservationConfig::kColumns;
      const float* kk = env.k_frame(k, 0);
      s.k().assign(kk, kk + kf);
    }
    if (chain_ != nullptr) {  // VFN+P: o'_{t+1..t+M} (and their K')
      const predictor::ChainPrediction& p = chain_->predictions()[static_cast<size_t>(k)];
      s.predicted().resize(p.vm.size());
      codec_.encode(p.vm.data(), p.vm.size(), s.predicted().data());
      s.hpn_version(p.hpn_version);
      if (kinematics_) s.predicted_k().assign(p.k.begin(), p.k.end());
    }
    if (choices.empty()) continue;
    for (const sim::MetaAction a : choices[k].masked) {
      msg::AgentStep u = s;  // s_t and its frame
      u.action(static_cast<uint8_t>(a));
      u.reward(static_cast<float>(env.config().reward.r_unsafe));
      u.done(false);
      u.unsafe(true);
      masked_.push_back(std::move(u));
    }
  }
}

uint64_t StepRecorder::after(const env::MultiAgentEnv& env, const std::vector<int>& online, const PolicyRunner& policy,
                             TransitionPublisher* out) {
  uint64_t n = 0;
  for (msg::AgentStep& u : masked_) {
    u.policy_version(online[u.agent()] ? policy.online_version() : policy.frozen_version());
    out->add(std::move(u));
    ++n;
  }
  masked_.clear();
  real_steps_ = 0;
  for (size_t k = 0; k < steps_.size(); ++k) {
    if (!live_[k]) continue;
    msg::AgentStep& s = steps_[k];
    const env::AgentStep& a = env.agent(static_cast<int>(k));
    s.reward(static_cast<float>(a.reward));
    s.done(a.done);
    s.truncated(a.truncated);
    s.unsafe(false);
    s.crashed(a.crashed);
    s.policy_version(online[k] ? policy.online_version() : policy.frozen_version());
    if (a.truncated) {
      // s_{t+1}: the frame (and K) the environment observed after the last step. VFN+P: the chain
      // does not run after the episode's end, so its predicted frames are the frame repeated
      // (persistence, what the chain predicts without an HPN).
      msg::AgentStep f;
      f.stream(s.stream());
      f.t(s.t() + 1);
      f.agent(s.agent());
      f.action(static_cast<uint8_t>(sim::MetaAction::kIdle));
      f.reward(0.0f);
      f.done(true);
      f.final_observation(true);
      f.policy_version(s.policy_version());
      const size_t frame = env.config().observation.frame_floats();
      f.frame().resize(frame);
      codec_.encode(env.vm_frame(static_cast<int>(k), 0), frame, f.frame().data());
      f.hpn_version(-1);
      if (chain_ != nullptr || kinematics_) {
        const size_t kf = static_cast<size_t>(env.config().observation.k_rows()) * env::ObservationConfig::kColumns;
        const float* kk = env.k_frame(static_cast<int>(k), 0);
        f.k().assign(kk, kk + kf);
      }
      if (chain_ != nullptr) {
        const size_t m = s.predicted().size() / std::max<size_t>(1, frame);
        f.predicted().reserve(m * frame);
        for (size_t j = 0; j < m; ++j) f.predicted().insert(f.predicted().end(), f.frame().begin(), f.frame().end());
        for (size_t j = 0; j < m && kinematics_; ++j) f.predicted_k().insert(f.predicted_k().end(), f.k().begin(), f.k().end());
      }
      out->add(std::move(s));
      out->add(std::move(f));
      ++n;
    } else {
      out->add(std::move(s));
    }
    s = msg::AgentStep{};
    ++n;
    ++real_steps_;
  }
  return n;
}

}  // namespace foresight::actor
