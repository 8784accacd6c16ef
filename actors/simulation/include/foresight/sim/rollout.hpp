// The ego rollout of the safety prioritizer (paper Algorithm 2, "simulate I_i taking the action
// a_t"): one AV alone on a scratch copy of the road network, driven by the simulator's own
// meta-action controller and kinematics. The action is applied on the first frame of the first
// policy step, as Simulation::step applies it; every later policy step applies IDLE on its first
// frame (the target speed and lane stay: the action is held). Other vehicles and road objects are
// not copied, so the rollout ignores them (no collisions, no IDM: an AV's controller does not look
// at other vehicles, so the ego's motion equals the real simulation's until it touches something).
#pragma once

#include "foresight/sim/road.hpp"
#include "foresight/sim/scenario.hpp"

#include <memory>
#include <vector>

namespace foresight::sim {

/// The ego's state at one sample of the rollout.
struct RolloutPose {
  double x = 0, y = 0;           ///< centre, world frame [m]
  double v = 0;                  ///< speed [m/s]
  double psi = 0;                ///< heading [rad]
  double length = 5, width = 2;  ///< [m]
};

class EgoRollout {
 public:
  /// `steps` predicted policy steps of `frames_per_step` simulation frames of `dt` seconds each,
  /// the pose recorded `samples_per_step` times per step, evenly (every frames_per_step /
  /// samples_per_step frames; the last sample of a step is its end). Throws std::invalid_argument
  /// for steps < 1, frames_per_step < 1, dt <= 0, or samples_per_step < 1 or not dividing
  /// frames_per_step.
  EgoRollout(int steps, int frames_per_step, double dt, int samples_per_step = 1);
  /// M = `steps` policy steps at the scenario's frequencies (frames = simulation / policy frequency).
  static EgoRollout for_scenario(const ScenarioConfig& config, int steps, int samples_per_step = 1);

  /// Copies vehicle `index` of `road` (an AV: VehicleKind::kControlled) alone into the scratch road,
  /// applies `action` and steps the policy steps. Returns the poses at the samples, oldest first:
  /// with one sample per step the poses at t+1 .. t+M; with S, sample j (0-based) is at
  /// t + (j + 1) / S policy steps (steps() * S entries, valid until the next run). The scratch road
  /// is rebuilt only when the network changes; once warm, a run does not allocate. Throws
  /// std::out_of_range for a bad index and std::invalid_argument for a vehicle that is not an AV.
  const std::vector<RolloutPose>& run(const Road& road, int index, MetaAction action);

  int steps() const { return steps_; }
  int frames_per_step() const { return frames_per_step_; }
  int samples_per_step() const { return samples_per_step_; }
  double dt() const { return dt_; }

 private:
  int steps_, frames_per_step_, samples_per_step_;
  double dt_;
  std::shared_ptr<const RoadNetwork> network_;
  std::unique_ptr<Road> scratch_;
  std::vector<RolloutPose> poses_;
};

}  // namespace foresight::sim
