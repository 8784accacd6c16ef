#include "foresight/sim/rollout.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace foresight::sim {

EgoRollout::EgoRollout(int steps, int frames_per_step, double dt, int samples_per_step)
    : steps_(steps), frames_per_step_(frames_per_step), samples_per_step_(samples_per_step), dt_(dt) {
  if (steps < 1) throw std::invalid_argument("ego rollout: steps must be at least 1, got " + std::to_string(steps));
  if (frames_per_step < 1) {
    throw std::invalid_argument("ego rollout: frames per step must be at least 1, got " +
                                std::to_string(frames_per_step));
  }
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("ego rollout: dt must be a positive number of seconds");
  if (samples_per_step < 1 || frames_per_step % samples_per_step != 0) {
    throw std::invalid_argument("ego rollout: " + std::to_string(samples_per_step) +
                                " samples per step do not divide " + std::to_string(frames_per_step) +
                                " frames per step");
  }
  poses_.resize(static_cast<size_t>(steps) * samples_per_step);
}

EgoRollout EgoRollout::for_scenario(const ScenarioConfig& config, int steps, int samples_per_step) {
  return EgoRollout(steps, config.simulation_frequency / config.policy_frequency, 1.0 / config.simulation_frequency,
                    samples_per_step);
}

const std::vector<RolloutPose>& EgoRollout::run(const Road& road, int index, MetaAction action) {
  const Vehicle& source = road.vehicles().at(static_cast<size_t>(index));
  if (source.kind != VehicleKind::kControlled) {
    throw std::invalid_argument("ego rollout: vehicle " + std::to_string(source.id) + " is not an AV");
  }
  if (!scratch_ || network_ != road.network_ptr()) {
    network_ = road.network_ptr();
    scratch_ = std::make_unique<Road>(network_);
  }
  Road& s = *scratch_;
  if (s.vehicle_count() != 1) {
    s.clear();
    s.add_vehicle(source);
  } else {
    const int id = s.vehicles()[0].id;
    s.vehicles()[0] = source;  // copy-assignment keeps the route's capacity
    s.vehicles()[0].id = id;
    s.invalidate();
  }
  s.events().clear();
  const int every = frames_per_step_ / samples_per_step_;
  size_t j = 0;
  for (int m = 0; m < steps_; ++m) {
    for (int f = 0; f < frames_per_step_; ++f) {
      if (f == 0) s.apply_action(0, m == 0 ? action : MetaAction::kIdle);
      s.act();
      s.step(dt_);
      if ((f + 1) % every == 0) {
        const Vehicle& v = s.vehicles()[0];
        poses_[j++] = {v.position.x, v.position.y, v.speed, v.heading, v.length, v.width};
      }
    }
  }
  return poses_;
}

}  // namespace foresight::sim
