// Turns one policy step of one environment into AgentStep messages: s_t (the newest VM frame, in
// the frame code) and the action before the step, the reward, done flag and policy version after
// it. AVs that were already done before the step send nothing. Each action the safety
// prioritizer masked becomes its own message (paper Algorithm 4): s_t, the masked action,
// reward r_unsafe, unsafe = true (no next state), sent before the step's real one. An AV whose
// episode the time limit ended (truncated, not terminal) also sends its final observation s_{t+1}
// (final_observation = true, at t + 1) so that the learner can bootstrap that last step.
#pragma once

#include "policy_runner.hpp"
#include "transition_publisher.hpp"

#include "foresight/common/frame_codec.hpp"
#include "foresight/env/env.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/safety/prioritizer.hpp"

#include "foresightPubSubTypes.h"

#include <cstdint>
#include <vector>

namespace foresight::actor {

/// The replay's stream id of (actor, env, AV slot, episode): unique per actor process.
uint64_t stream_key(uint32_t actor, int env, int agent, uint64_t episode);

class StepRecorder {
 public:
  StepRecorder(uint32_t actor, const FrameCodec& codec) : actor_(actor), codec_(codec) {}
  /// VFN+P: every step also carries K of s_t, the chain's predicted frames (in the frame code)
  /// and the HPN version that made them, from `chain` as the last choose() left it.
  void send_predictions(const predictor::EnvChain* chain) { chain_ = chain; }
  /// The network reads K (learner.kinematic_input): every step carries K of s_t, and with
  /// predictions the chain's K' of each predicted frame.
  void send_kinematics(bool on) { kinematics_ = on; }
  /// Before env.step(): records s_t and a_t of every AV still driving, and the masked actions of
  /// `choices` (empty: no prioritizer).
  void before(const env::MultiAgentEnv& env, int env_index, uint64_t episode, const std::vector<sim::MetaAction>& actions,
              const std::vector<safety::SafeChoice>& choices = {});
  /// After env.step(): completes the recorded steps and hands them to `out`; returns how many
  /// messages (masked, real and final observations).
  uint64_t after(const env::MultiAgentEnv& env, const std::vector<int>& online, const PolicyRunner& policy,
                 TransitionPublisher* out);
  /// The real AV steps (environment steps, what the rate limiter counts) of the last after().
  uint64_t real_steps() const { return real_steps_; }

 private:
  uint32_t actor_;
  const FrameCodec& codec_;
  const predictor::EnvChain* chain_ = nullptr;
  bool kinematics_ = false;
  std::vector<foresight::msg::AgentStep> steps_;
  std::vector<foresight::msg::AgentStep> masked_;
  std::vector<int> live_;
  uint64_t real_steps_ = 0;
};

}  // namespace foresight::actor
