// What the learner trains and from what: the VFN's double-DQN trainer, the replay that stores each
// frame once (in the bytes the actors sent), and the gate that keeps sampling within
// max_replay_ratio of what was received; or, with learner.algorithm "a2c", the on-policy
// actor-critic (on_policy_trainee.hpp), the replay then unused.
#pragma once

#include "hpn_trainee.hpp"
#include "ingest.hpp"
#include "on_policy_trainee.hpp"

#include "foresight/common/random.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/replay_buffer.hpp"

#include <cstdint>
#include <memory>

namespace foresight::learner_app {

class Trainee {
 public:
  explicit Trainee(const fleet::FleetConfig& config);
  /// Stores one received step (its frame as it arrived).
  void push(const foresight::msg::AgentStep& step);
  /// One update when the replay is filled past prefill and the replay ratio allows; false if not.
  /// A non-finite loss is logged and skipped (nothing applied). A2C: when enough fresh samples
  /// are ready, fresh meaning at most a2c.max_policy_lag versions behind `policy_version` (the
  /// learner's current one).
  bool train_once(int64_t policy_version = 0);
  FrameSpec frame_spec() const;
  void log_start(const fleet::FleetConfig& config) const;
  /// The on-policy learner's counters for the --stats file ({} for DQN), and its log line ("").
  nlohmann::json algorithm_stats() const;
  std::string algorithm_summary() const;
  /// What the status shows as the replay: its transitions, capacity and rejected pushes, or the
  /// on-policy buffer's samples held (waiting and ready), a2c.buffer_capacity and rejected pushes.
  size_t held() const;
  size_t held_capacity() const;
  uint64_t rejected_steps() const;

  nets::NetworkShape shape;

 private:
  std::unique_ptr<learner::DqnTrainer> dqn_;  // one of these two trains
  std::unique_ptr<OnPolicyTrainee> a2c_;

 public:
  learner::Trainer& trainer;
  learner::ReplayBuffer replay;
  std::unique_ptr<HpnTrainee> hpn;  ///< VFN+P: the HPN trained beside the VFN (null without prediction)
  uint64_t received = 0, sampled = 0, transitions_at_start = 0;
  double loss = 0;

 private:
  int prefill_, batch_size_, slots_;
  double max_replay_ratio_;
  std::string device_;
  RandomStream rng_{777, 1};
  learner::Batch batch_;
};

}  // namespace foresight::learner_app
