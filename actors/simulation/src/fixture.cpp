#include "foresight/sim/fixture.hpp"

#include "foresight/common/config.hpp"

#include <cmath>
#include <stdexcept>

namespace foresight::sim {
namespace {

[[noreturn]] void bad(const std::string& source, const std::string& what) {
  throw std::runtime_error(source + ": " + what);
}

double number(const nlohmann::json& j, const char* key, const std::string& where, const std::string& source) {
  auto it = j.find(key);
  if (it == j.end()) bad(source, where + ": missing '" + key + "'");
  if (!it->is_number() || !std::isfinite(it->get<double>())) bad(source, where + ": '" + key + "' must be a finite number");
  return it->get<double>();
}

double number_or(const nlohmann::json& j, const char* key, double def, const std::string& where,
                 const std::string& source) {
  if (!j.contains(key) || j.at(key).is_null()) return def;
  return number(j, key, where, source);
}

LaneIndex lane_index(const Road& road, const nlohmann::json& j, const std::string& where, const std::string& source) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_string() || !j[1].is_string() || !j[2].is_number_integer()) {
    bad(source, where + ": 'lane' must be [from, to, id] with string nodes and an integer id");
  }
  const auto& net = road.network();
  const int from = net.find_node(j[0].get<std::string>()), to = net.find_node(j[1].get<std::string>());
  const int id = j[2].get<int>();
  if (from < 0 || to < 0 || id < 0 || id >= net.lanes_on_road(from, to)) {
    bad(source, where + ": lane " + j.dump() + " is not on the road");
  }
  return {from, to, id};
}

}  // namespace

Fixture load_fixture(const nlohmann::json& scene, const std::string& source) {
  if (!scene.is_object()) bad(source, "a scene must be a JSON object");
  Fixture f;
  f.name = scene.value("name", std::string("scene"));
  f.dt = number(scene, "dt", "scene", source);
  if (f.dt <= 0 || f.dt > 1) bad(source, "scene: 'dt' must be in (0, 1] s");
  const double steps = number_or(scene, "n_steps", 0, "scene", source);
  // bounded like foresight-sim replay --steps (issue 12, item 10: 2^31 wrapped to a negative int)
  if (!(steps >= 0 && steps <= kMaxFixtureSteps) || steps != std::floor(steps))
    bad(source, "scene: 'n_steps' must be an integer in [0, " + std::to_string(kMaxFixtureSteps) + "]");
  f.n_steps = static_cast<int>(steps);
  const double lanes = number(scene, "lanes", "scene", source);
  if (lanes < 1 || lanes > 16 || lanes != std::floor(lanes)) bad(source, "scene: 'lanes' must be an integer in [1, 16]");
  const double width = number_or(scene, "lane_width", Lane::kDefaultWidth, "scene", source);
  const double speed_limit = number_or(scene, "speed_limit", 30, "scene", source);
  const double length = number_or(scene, "road_length", 10000, "scene", source);
  // Bounded so that lane geometry stays finite (issue 12, item 4: lane_width 1e308 or road_length
  // 1e-300 made every lane distance overflow).
  if (!(width >= 0.1 && width <= 100)) bad(source, "scene: 'lane_width' must be in [0.1, 100] m");
  if (!(length >= 1 && length <= 1e7)) bad(source, "scene: 'road_length' must be in [1, 1e7] m");
  if (!(std::abs(speed_limit) <= 100)) bad(source, "scene: 'speed_limit' must be in [-100, 100] m/s");
  auto net = std::make_shared<RoadNetwork>();
  net->add_straight_road(static_cast<int>(lanes), 0, length, speed_limit, "0", "1", width);
  f.road = std::make_unique<Road>(net);

  auto it = scene.find("initial");
  if (it == scene.end() || !it->is_array()) bad(source, "scene: missing 'initial' array of vehicles");
  for (size_t i = 0; i < it->size(); ++i) {
    const auto& v = (*it)[i];
    const std::string where = "initial[" + std::to_string(i) + "]";
    if (!v.is_object()) bad(source, where + ": must be an object");
    const Vec2 p{number(v, "x", where, source), number(v, "y", where, source)};
    const double heading = number_or(v, "heading", 0, where, source);
    const double speed = number(v, "speed", where, source);
    if (!(std::abs(p.x) <= 1e7 && std::abs(p.y) <= 1e7)) bad(source, where + ": 'x' and 'y' must be within 1e7 m of the origin");
    if (!(std::abs(speed) <= 100)) bad(source, where + ": 'speed' must be in [-100, 100] m/s");
    if (!(std::abs(heading) <= 1e3)) bad(source, where + ": 'heading' must be in [-1000, 1000] rad");
    const double target_speed = number_or(v, "target_speed", 0, where, source);
    const double timer = number_or(v, "timer", 0, where, source);
    LaneIndex target;
    if (v.contains("lane")) target = lane_index(*f.road, v.at("lane"), where, source);
    Vehicle veh = f.road->make_human(p, heading, speed, target_speed, target, timer);
    veh.idm.delta = number_or(v, "delta", veh.idm.delta, where, source);
    if (v.contains("enable_lane_change")) {
      if (!v.at("enable_lane_change").is_boolean()) bad(source, where + ": 'enable_lane_change' must be true or false");
      veh.enable_lane_change = v.at("enable_lane_change").get<bool>();
    }
    f.road->add_vehicle(std::move(veh));
  }
  if (scene.contains("obstacles")) {
    const auto& obs = scene.at("obstacles");
    if (!obs.is_array()) bad(source, "scene: 'obstacles' must be an array");
    for (size_t i = 0; i < obs.size(); ++i) {
      const std::string where = "obstacles[" + std::to_string(i) + "]";
      f.road->add_object(f.road->make_obstacle({number(obs[i], "x", where, source), number(obs[i], "y", where, source)},
                                               number_or(obs[i], "heading", 0, where, source)));
    }
  }
  return f;
}

Fixture load_fixture_file(const std::string& path) {
  nlohmann::json scene;
  try {
    scene = load_json_file(path);
  } catch (const ConfigError& e) {
    throw std::runtime_error(e.what());
  }
  return load_fixture(scene, path);
}

nlohmann::json vehicle_state_json(const Road& road, const Vehicle& v) {
  const auto& net = road.network();
  auto lane = [&](const LaneIndex& li) {
    return nlohmann::json::array({net.node_name(li.from), net.node_name(li.to), li.id});
  };
  return {{"x", v.position.x}, {"y", v.position.y}, {"speed", v.speed}, {"heading", v.heading},
          {"lane", lane(v.lane_index)}, {"target_lane", lane(v.target_lane_index)}, {"crashed", v.crashed}};
}

}  // namespace foresight::sim
