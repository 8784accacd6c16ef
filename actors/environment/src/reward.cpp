#include "foresight/env/reward.hpp"

#include <cmath>

namespace foresight::env {

RewardConfig read_reward_config(ConfigSection s, double speed_min, double speed_max) {
  RewardConfig c;
  c.speed_min = speed_min;
  c.speed_max = speed_max;
  c.phi = s.number("phi", c.phi, -kPi, kPi);
  c.lambda = s.number("lambda", c.lambda, 0, 4);
  c.w_crash = s.number("w_crash", c.w_crash, -1000, 1000);
  c.w_speed = s.number("w_speed", c.w_speed, -1000, 1000);
  c.w_distance = s.number("w_distance", c.w_distance, -1000, 1000);
  c.w_mission = s.number("w_mission", c.w_mission, -1000, 1000);
  c.r_unsafe = s.number("r_unsafe", c.r_unsafe, -1000, 1000);
  c.speed_min = s.number("speed_min", c.speed_min, 0, 40);
  c.speed_max = s.number("speed_max", c.speed_max, c.speed_min + 0.1, 40);
  c.social_range = s.number("social_range_m", "social_range", c.social_range, 0, 10000);
  c.d_min = s.number("d_min_m", "d_min", c.d_min, 0.01, 100);
  s.finish();
  return c;
}

double own_reward(const RewardConfig& cfg, const sim::Vehicle& v, bool crashed_now, double distance) {
  const double x_speed = clip(lmap(v.speed, cfg.speed_min, cfg.speed_max, 0.0, 1.0), 0.0, 1.0);
  return cfg.w_crash * (crashed_now ? 1.0 : 0.0) + cfg.w_speed * x_speed + cfg.w_distance * distance;
}

double social_reward(const RewardConfig& cfg, const sim::Road& road, int agent, const StepMetrics& m,
                     bool mission_done_now) {
  const auto& vs = road.vehicles();
  const sim::Vehicle& me = vs[agent];
  const double own = own_reward(cfg, me, m.crashed_now[agent], m.distance[agent]);
  const double c = std::cos(cfg.phi), s = std::sin(cfg.phi);
  if (s == 0.0) return c * own;
  double social = 0.0;
  const double range2 = cfg.social_range * cfg.social_range;
  for (int k = 0; k < road.vehicle_count(); ++k) {
    if (k == agent) continue;
    const double d2 = (vs[k].position - me.position).squared_norm();
    if (d2 > range2) continue;
    const double d = std::max(std::sqrt(d2), cfg.d_min);
    const double weight = cfg.lambda == 1.0 ? 1.0 / d : std::pow(d, -cfg.lambda);
    social += weight * own_reward(cfg, vs[k], m.crashed_now[k], m.distance[k]);
  }
  return c * own + s * (social + (mission_done_now ? cfg.w_mission : 0.0));
}

}  // namespace foresight::env
