#include "foresight/learner/schedule.hpp"

#include <algorithm>
#include <stdexcept>

namespace foresight::learner {

SemiSequentialSchedule::SemiSequentialSchedule(const ScheduleConfig& config, uint64_t phase, int64_t updates)
    : config_(config), phase_(phase), phase_start_(updates) {
  if (config.slots < 1 || config.phase_updates < 1 || config.publish_every < 1 || !(config.epsilon_decay_steps > 0))
    throw std::invalid_argument("SemiSequentialSchedule: slots, phase_updates, publish_every and epsilon_decay_steps must be positive");
}

ScheduleStep SemiSequentialSchedule::after_update(int64_t updates) {
  ScheduleStep s;
  if (++since_publish_ >= config_.publish_every) {
    s.publish_online = true;
    since_publish_ = 0;
  }
  if (updates - phase_start_ >= config_.phase_updates) {
    // end of the phase: w- = w+ is disseminated (both models), the next slot trains
    ++phase_;
    phase_start_ = updates;
    s.phase_changed = s.publish_online = s.publish_frozen = true;
  }
  return s;
}

double SemiSequentialSchedule::epsilon(uint64_t env_steps) const {
  const double f = std::min(1.0, static_cast<double>(env_steps) / config_.epsilon_decay_steps);
  return config_.epsilon_start + (config_.epsilon_end - config_.epsilon_start) * f;
}

}  // namespace foresight::learner
