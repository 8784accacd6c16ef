// What the learner trains and from what: the VFN's double-DQN trainer, the replay that stores each
// frame once (in the bytes the actors sent), and the gate that keeps sampling within
// max_replay_ratio of what was received.
#pragma once

#include "hpn_trainee.hpp"
#include "ingest.hpp"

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
  /// A non-finite loss is logged and skipped (nothing applied).
  bool train_once();
  FrameSpec frame_spec() const;
  void log_start(const fleet::FleetConfig& config) const;

  nets::NetworkShape shape;
  learner::DqnTrainer trainer;
  learner::ReplayBuffer replay;
  std::unique_ptr<HpnTrainee> hpn;  ///< VFN+P: the HPN trained beside the VFN (null without prediction)
  uint64_t received = 0, sampled = 0, transitions_at_start = 0;
  double loss = 0;

 private:
  int prefill_, batch_size_;
  double max_replay_ratio_;
  std::string device_;
  RandomStream rng_{777, 1};
  learner::Batch batch_;
};

}  // namespace foresight::learner_app
