// Scenes in the format of shared/reference/highway_env/: a straight road and a list of IDM
// vehicles in list order. Used by `foresight-sim replay` and the fidelity tests. Malformed input
// is a std::runtime_error naming the file and the offending field.
#pragma once

#include "foresight/sim/road.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

namespace foresight::sim {

/// The most steps a scene may ask for (n_steps; foresight-sim replay --steps has the same bound).
inline constexpr int kMaxFixtureSteps = 10000000;

struct Fixture {
  std::string name;
  double dt = 1.0 / 15;
  int n_steps = 0;
  std::unique_ptr<Road> road;
};

/// Builds the road and vehicles of a scene; `source` names it in errors.
Fixture load_fixture(const nlohmann::json& scene, const std::string& source);
Fixture load_fixture_file(const std::string& path);

/// One step's state in the reference format: {x, y, speed, heading, lane, target_lane, crashed}.
nlohmann::json vehicle_state_json(const Road& road, const Vehicle& v);

}  // namespace foresight::sim
