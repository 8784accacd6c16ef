// The paper's decentralised social reward (eq. "decentralizedreward"):
//   R_i = cos(phi) r_i + sin(phi) (sum_{AV j != i} r_ij + sum_{HV k} r_ik) + sin(phi) w_mission [mission done now]
//   r_i  = sum_m w_m x_m(i)                 (the agent's own metrics)
//   r_ik = (1 / max(d_ik, d_min)^lambda) sum_m w_m x_m(k)   for vehicles k within social_range of i
// with the metrics x_crash (1 on the step a vehicle crashes), x_speed = lmap(speed, speed range
// -> [0, 1]) clipped, x_distance = metres travelled in the step. phi = 0 is the egoistic agent.
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/sim/road.hpp"

#include <vector>

namespace foresight::env {

struct RewardConfig {
  double phi = 0.7853981633974483;  ///< social value orientation [rad] (pi/4)
  double lambda = 1.0;              ///< distance fall-off exponent
  double w_crash = -5.0;
  double w_speed = 1.0;
  double w_distance = 0.01;         ///< per metre travelled in the policy step
  double w_mission = 1.0;           ///< merge/exit: when the mission vehicle reaches its goal
  double r_unsafe = -5.0;           ///< reward of an action masked by the safety prioritizer
  double speed_min = 20, speed_max = 30;  ///< [m/s] mapped to x_speed in [0, 1]; default: the AV grid
  double social_range = 100;        ///< [m] vehicles further away do not enter the social term
  double d_min = 1.0;               ///< [m] lower bound of d_ik
};

RewardConfig read_reward_config(ConfigSection section, double speed_min, double speed_max);

/// Per-vehicle metrics of one policy step, indexed like road.vehicles().
struct StepMetrics {
  std::vector<unsigned char> crashed_now;
  std::vector<double> distance;  ///< [m] travelled during the step
};

/// Own part of the reward of a vehicle.
double own_reward(const RewardConfig& cfg, const sim::Vehicle& v, bool crashed_now, double distance);

/// R_i for the AV at list index `agent`. `is_av[k]` marks AVs.
double social_reward(const RewardConfig& cfg, const sim::Road& road, int agent, const StepMetrics& m,
                     bool mission_done_now);

}  // namespace foresight::env
