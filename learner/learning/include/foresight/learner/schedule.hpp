// The semi-sequential multi-agent schedule (paper Algorithm 4): one AV slot trains with the online
// weights w+ while the other slots act with the frozen copy w-; after `phase_updates` updates the
// phase ends, w- = w+ is disseminated and the next slot trains. w- starts as the initial network
// (the paper's w_ini: the learner publishes both models at its start), so no AV ever acts with
// weights older than one phase. Exploration falls linearly with the environment steps the learner
// has received (AV steps: the same clock for every approach, whatever an update costs). Pure: the
// learner process turns its decisions into weight broadcasts and Schedule messages.
#pragma once

#include <cstdint>

namespace foresight::learner {

struct ScheduleConfig {
  int slots = 1;                        ///< AV slots (agents per environment)
  int64_t phase_updates = 100;          ///< updates per phase (N_iterations)
  int64_t publish_every = 20;           ///< updates between broadcasts of w+
  double epsilon_start = 1.0, epsilon_end = 0.05;
  double epsilon_decay_steps = 20000;   ///< environment (AV) steps over which epsilon falls from start to end
};

/// What to broadcast after an update. Each broadcast is a new weights version.
struct ScheduleStep {
  bool publish_online = false;  ///< send w+
  bool publish_frozen = false;  ///< send w- (= w+ now): the phase changed
  bool phase_changed = false;
};

class SemiSequentialSchedule {
 public:
  /// Starts phase `phase` at update `updates` (a resumed learner passes its checkpoint's values;
  /// the phase's progress restarts there). Throws std::invalid_argument for slots < 1,
  /// phase_updates < 1, publish_every < 1 or epsilon_decay_steps <= 0.
  SemiSequentialSchedule(const ScheduleConfig& config, uint64_t phase = 0, int64_t updates = 0);

  /// Called after every applied update with the trainer's update count.
  ScheduleStep after_update(int64_t updates);

  uint64_t phase() const { return phase_; }
  /// The slot that acts with w+ in this phase: phase mod slots.
  uint32_t training_slot() const { return static_cast<uint32_t>(phase_ % static_cast<uint64_t>(config_.slots)); }
  /// Linear from epsilon_start at 0 environment steps to epsilon_end at epsilon_decay_steps, then flat.
  double epsilon(uint64_t env_steps) const;
  const ScheduleConfig& config() const { return config_; }

 private:
  ScheduleConfig config_;
  uint64_t phase_;
  int64_t phase_start_;
  int64_t since_publish_ = 0;
};

}  // namespace foresight::learner
