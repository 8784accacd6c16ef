// The learner's on-policy side (learner.algorithm "a2c"): received steps go into the
// OnPolicyBuffer, and an update runs whenever a2c.batch_size fresh n-step samples are ready.
// There is no prefill, no replay ratio and no re-use: each sample is trained on once, and data
// older than a2c.max_policy_lag policy versions is dropped (counted).
#pragma once

#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/a2c_trainer.hpp"
#include "foresight/learner/on_policy_buffer.hpp"

#include "foresightPubSubTypes.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace foresight::learner_app {

class OnPolicyTrainee {
 public:
  OnPolicyTrainee(const fleet::FleetConfig& config, const nets::NetworkShape& shape, const std::string& device);
  void push(const foresight::msg::AgentStep& step);
  /// One update when batch_size fresh samples are ready (`version`: the learner's current policy
  /// version, what AgentStep.policy_version is compared with); the loss goes to `loss`. A
  /// non-finite loss is logged and skipped (nothing applied). False when there was not enough data.
  bool train_once(int64_t version, double* loss);
  /// a2c_used, a2c_stale_dropped, ... for the learner's --stats file.
  nlohmann::json stats() const;
  /// One line for the learner's log.
  std::string summary() const;
  uint64_t rejected() const;  ///< pushes the buffer refused (learner::PushResult)
  int buffer_capacity() const { return trainer.config().buffer_capacity; }

  learner::A2cTrainer trainer;
  learner::OnPolicyBuffer buffer;

 private:
  learner::A2cBatch batch_;
  int batch_size_;
};

}  // namespace foresight::learner_app
