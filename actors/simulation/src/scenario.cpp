#include "foresight/sim/scenario.hpp"

#include <algorithm>
#include <stdexcept>

namespace foresight::sim {
namespace {

double deg(double d) { return d * kPi / 180.0; }

std::shared_ptr<RoadNetwork> highway_network(const ScenarioConfig& c) {
  auto net = std::make_shared<RoadNetwork>();
  net->add_straight_road(c.lanes, 0.0, c.road_length, c.speed_limit, "0", "1");
  return net;
}

// highway-env MergeEnv._make_road with `lanes` main lanes (2 there) that start approach_length
// before x = 0 (0 there) to hold the traffic behind the merge: the ramp runs parallel 6.5 m
// outside the main road, converges along a sine over 80 m, merges for 80 m, and ends at an
// obstacle.
std::shared_ptr<RoadNetwork> merge_network(const ScenarioConfig& c) {
  auto net = std::make_shared<RoadNetwork>();
  const double ends[4] = {150, 80, 80, c.downstream_length};
  const double w = Lane::kDefaultWidth;
  using LT = LineType;
  for (int i = 0; i < c.lanes; ++i) {
    const double y = i * w;
    const bool first = i == 0, last = i == c.lanes - 1;
    const LT left = first ? LT::kContinuousLine : LT::kNone;
    Lane ab = Lane::straight({-c.approach_length, y}, {ends[0] + ends[1], y}, w, c.speed_limit);
    ab.line_types[0] = left;
    ab.line_types[1] = last ? LT::kContinuousLine : LT::kStriped;
    Lane bc = Lane::straight({ends[0] + ends[1], y}, {ends[0] + ends[1] + ends[2], y}, w, c.speed_limit);
    bc.line_types[0] = left;
    bc.line_types[1] = LT::kStriped;
    Lane cd = Lane::straight({ends[0] + ends[1] + ends[2], y}, {ends[0] + ends[1] + ends[2] + ends[3], y}, w,
                             c.speed_limit);
    cd.line_types[0] = left;
    cd.line_types[1] = last ? LT::kContinuousLine : LT::kStriped;
    net->add_lane("a", "b", ab);
    net->add_lane("b", "c", bc);
    net->add_lane("c", "d", cd);
  }
  const double amplitude = 3.25;
  const double ramp_y = c.lanes * w + 6.5;
  Lane ljk = Lane::straight({0, ramp_y}, {ends[0], ramp_y}, w, c.speed_limit);
  ljk.line_types[0] = ljk.line_types[1] = LT::kContinuous;
  ljk.forbidden = true;
  Lane lkb = Lane::sine(ljk.position(ends[0], -amplitude), ljk.position(ends[0] + ends[1], -amplitude), amplitude,
                        2 * kPi / (2 * ends[1]), kPi / 2, w, c.speed_limit);
  lkb.line_types[0] = lkb.line_types[1] = LT::kContinuous;
  lkb.forbidden = true;
  const Vec2 bc_start = lkb.position(ends[1], 0);
  Lane lbc = Lane::straight(bc_start, bc_start + Vec2{ends[2], 0}, w, c.speed_limit);
  lbc.line_types[0] = LT::kNone;
  lbc.line_types[1] = LT::kContinuous;
  lbc.forbidden = true;
  net->add_lane("j", "k", ljk);
  net->add_lane("k", "b", lkb);
  net->add_lane("b", "c", lbc);
  return net;
}

// highway-env ExitEnv._create_road: `lanes` lanes, one extra lane for 100 m from x = 400 m, and a
// circular exit ramp of radius 150 m; lane speed limits 26 - 3.4 * id.
std::shared_ptr<RoadNetwork> exit_network(const ScenarioConfig& c) {
  auto net = std::make_shared<RoadNetwork>();
  const double exit_position = 400, exit_length = 100;
  net->add_straight_road(c.lanes, 0, exit_position, c.speed_limit, "0", "1");
  net->add_straight_road(c.lanes + 1, exit_position, exit_length, c.speed_limit, "1", "2");
  net->add_straight_road(c.lanes, exit_position + exit_length, c.road_length - exit_position - exit_length,
                         c.speed_limit, "2", "3");
  for (int flat = 0; flat < net->lane_count(); ++flat) {
    net->lane(net->index_at(flat)).speed_limit = 26 - 3.4 * net->index_at(flat).id;
  }
  const double radius = 150;
  const Vec2 exit_start{exit_position + exit_length, c.lanes * Lane::kDefaultWidth};
  Lane ramp = Lane::circular(exit_start + Vec2{0, radius}, radius, 3 * kPi / 2, 2 * kPi, true);
  ramp.forbidden = true;
  net->add_lane("2", "exit", ramp);
  return net;
}

// highway-env IntersectionEnv._make_road: four single-lane approaches of 100 m, right turns of
// radius 9 m, left turns of radius 13 m; horizontal roads have priority.
std::shared_ptr<RoadNetwork> intersection_network() {
  auto net = std::make_shared<RoadNetwork>();
  const double lw = Lane::kDefaultWidth;
  const double right_turn_radius = lw + 5, left_turn_radius = right_turn_radius + lw;
  const double outer_distance = right_turn_radius + lw / 2, access_length = 50 + 50;
  using LT = LineType;
  for (int corner = 0; corner < 4; ++corner) {
    const double angle = deg(90.0 * corner);
    const bool horizontal = corner % 2;
    const int priority = horizontal ? 3 : 1;
    const double co = std::cos(angle), si = std::sin(angle);
    auto rot = [&](Vec2 p) { return Vec2{co * p.x - si * p.y, si * p.x + co * p.y}; };
    const std::string k = std::to_string(corner);
    const std::string km1 = std::to_string((corner + 3) % 4), kp1 = std::to_string((corner + 1) % 4),
                      kp2 = std::to_string((corner + 2) % 4);
    Lane in = Lane::straight(rot({lw / 2, access_length + outer_distance}), rot({lw / 2, outer_distance}), lw, 10);
    in.line_types[0] = LT::kStriped;
    in.line_types[1] = LT::kContinuous;
    in.priority = priority;
    net->add_lane("o" + k, "ir" + k, in);
    Lane right = Lane::circular(rot({outer_distance, outer_distance}), right_turn_radius, angle + deg(180),
                                angle + deg(270), true, lw, 10);
    right.line_types[0] = LT::kNone;
    right.line_types[1] = LT::kContinuous;
    right.priority = priority;
    right.conflict_area = true;
    net->add_lane("ir" + k, "il" + km1, right);
    Lane left = Lane::circular(rot({-left_turn_radius + lw / 2, left_turn_radius - lw / 2}), left_turn_radius,
                               angle + deg(0), angle + deg(-90), false, lw, 10);
    left.line_types[0] = left.line_types[1] = LT::kNone;
    left.priority = priority - 1;
    left.conflict_area = true;
    net->add_lane("ir" + k, "il" + kp1, left);
    Lane straight = Lane::straight(rot({lw / 2, outer_distance}), rot({lw / 2, -outer_distance}), lw, 10);
    straight.line_types[0] = LT::kStriped;
    straight.line_types[1] = LT::kNone;
    straight.priority = priority;
    straight.conflict_area = true;
    net->add_lane("ir" + k, "il" + kp2, straight);
    Lane out = Lane::straight(rot({outer_distance, lw / 2}), rot({access_length + outer_distance, lw / 2}), lw, 10);
    out.line_types[0] = LT::kNone;
    out.line_types[1] = LT::kContinuous;
    out.priority = priority;
    net->add_lane("il" + km1, "o" + km1, out);
  }
  return net;
}

// highway-env RoundaboutEnv._make_road: two-lane ring of radius 20 m (and 24 m), four sine access
// roads entering and leaving.
std::shared_ptr<RoadNetwork> roundabout_network() {
  auto net = std::make_shared<RoadNetwork>();
  const Vec2 center{0, 0};
  const double radius = 20, alpha = 24;
  const double radii[2] = {radius, radius + 4};
  using LT = LineType;
  const char* ring[8][2] = {{"se", "ex"}, {"ex", "ee"}, {"ee", "nx"}, {"nx", "ne"},
                            {"ne", "wx"}, {"wx", "we"}, {"we", "sx"}, {"sx", "se"}};
  const double phases[8][2] = {{90 - alpha, alpha},     {alpha, -alpha},           {-alpha, -90 + alpha},
                               {-90 + alpha, -90 - alpha}, {-90 - alpha, -180 + alpha}, {-180 + alpha, -180 - alpha},
                               {180 - alpha, 90 + alpha},  {90 + alpha, 90 - alpha}};
  for (int lane = 0; lane < 2; ++lane) {
    for (int k = 0; k < 8; ++k) {
      Lane l = Lane::circular(center, radii[lane], deg(phases[k][0]), deg(phases[k][1]), false);
      l.line_types[0] = lane == 0 ? LT::kContinuous : LT::kNone;
      l.line_types[1] = lane == 0 ? LT::kStriped : LT::kContinuous;
      l.priority = 1;  // over the accesses (0); used only with right_of_way
      net->add_lane(ring[k][0], ring[k][1], l);
    }
  }
  const double access = 170, dev = 85, a = 5, delta_st = 0.2 * dev, delta_en = dev - delta_st;
  const double w = 2 * kPi / dev;
  auto add = [&](const char* f, const char* t, Lane l, LT left, LT right) {
    l.line_types[0] = left;
    l.line_types[1] = right;
    net->add_lane(f, t, l);
  };
  const LT s = LT::kStriped, c = LT::kContinuous, n = LT::kNone;
  add("ser", "ses", Lane::straight({2, access}, {2, dev / 2}), s, c);
  add("ses", "se", Lane::sine({2 + a, dev / 2}, {2 + a, dev / 2 - delta_st}, a, w, -kPi / 2), c, c);
  add("sx", "sxs", Lane::sine({-2 - a, -dev / 2 + delta_en}, {-2 - a, dev / 2}, a, w, -kPi / 2 + w * delta_en), c, c);
  add("sxs", "sxr", Lane::straight({-2, dev / 2}, {-2, access}), n, c);
  add("eer", "ees", Lane::straight({access, -2}, {dev / 2, -2}), s, c);
  add("ees", "ee", Lane::sine({dev / 2, -2 - a}, {dev / 2 - delta_st, -2 - a}, a, w, -kPi / 2), c, c);
  add("ex", "exs", Lane::sine({-dev / 2 + delta_en, 2 + a}, {dev / 2, 2 + a}, a, w, -kPi / 2 + w * delta_en), c, c);
  add("exs", "exr", Lane::straight({dev / 2, 2}, {access, 2}), n, c);
  add("ner", "nes", Lane::straight({-2, -access}, {-2, -dev / 2}), s, c);
  add("nes", "ne", Lane::sine({-2 - a, -dev / 2}, {-2 - a, -dev / 2 + delta_st}, a, w, -kPi / 2), c, c);
  add("nx", "nxs", Lane::sine({2 + a, dev / 2 - delta_en}, {2 + a, -dev / 2}, a, w, -kPi / 2 + w * delta_en), c, c);
  add("nxs", "nxr", Lane::straight({2, -dev / 2}, {2, -access}), n, c);
  add("wer", "wes", Lane::straight({-access, 2}, {-dev / 2, 2}), s, c);
  add("wes", "we", Lane::sine({-dev / 2, 2 + a}, {-dev / 2 + delta_st, 2 + a}, a, w, -kPi / 2), c, c);
  add("wx", "wxs", Lane::sine({dev / 2 - delta_en, -2 - a}, {-dev / 2, -2 - a}, a, w, -kPi / 2 + w * delta_en), c, c);
  add("wxs", "wxr", Lane::straight({-dev / 2, -2}, {-access, -2}), n, c);
  return net;
}

}  // namespace

const std::vector<std::string>& scenario_names() {
  static const std::vector<std::string> names{"highway", "merge", "exit", "intersection", "roundabout"};
  return names;
}

const std::vector<std::string>& behaviour_names() {
  static const std::vector<std::string> names{"default", "aggressive", "moderate", "conservative", "mixed"};
  return names;
}

ScenarioKind scenario_kind(const std::string& name) {
  const auto& names = scenario_names();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<ScenarioKind>(i);
  }
  throw std::invalid_argument("unknown scenario '" + name + "' (known: highway, merge, exit, intersection, roundabout)");
}

ScenarioConfig default_scenario_config(ScenarioKind kind) {
  ScenarioConfig c;
  c.kind = kind;
  c.name = scenario_names()[static_cast<int>(kind)];
  switch (kind) {
    case ScenarioKind::kHighway:
      break;
    case ScenarioKind::kMerge:
      c.lanes = 1;
      c.speed_limit = 20;  // StraightLane's default, as in highway-env's merge
      c.n_avs = 4;
      c.n_hvs = 11;  // plus the merging HV
      // highway-env's MDPVehicle grid is {20, 25, 30}: an AV then cannot follow a queue that
      // slows below 20 m/s behind the merge (always-IDLE crashes in every episode, and the safety
      // prioritizer has no safe action left); the grid reaches down to a stop in 5 m/s steps.
      c.av_target_speeds = {0, 5, 10, 15, 20, 25, 30};
      c.approach_length = 200;
      c.downstream_length = 1000;
      c.front_x = 290;
      c.gap_min = 24;
      c.gap_max = 34;
      c.mission_position = 110;
      c.mission_speed = 20;
      c.mission_target_speed = 30;
      break;
    case ScenarioKind::kExit:
      c.lanes = 2;
      c.road_length = 1000;
      c.n_avs = 4;
      c.n_hvs = 8;  // plus the exiting HV
      c.av_target_speeds = {18, 24, 30};
      c.av_speed = 24;
      c.front_x = 320;
      c.hv_lane_change = false;
      c.mission_position = 250;
      c.mission_speed = 19.2;
      c.mission_target_speed = 22.6;
      break;
    case ScenarioKind::kIntersection:
      c.duration = 13;
      c.n_avs = 2;
      c.n_hvs = 0;  // spawned with spawn_probability instead
      c.av_target_speeds = {0, 4.5, 9};
      c.av_speed = 10;
      c.committed_keep_going = true;
      break;
    case ScenarioKind::kRoundabout:
      c.duration = 11;
      c.n_avs = 2;
      c.n_hvs = 8;
      c.av_target_speeds = {0, 8, 16};
      c.av_speed = 8;
      c.right_of_way = true;
      c.exit_from_outer_lane = true;
      break;
  }
  return c;
}

ScenarioConfig read_scenario_config(ScenarioKind kind, ConfigSection s) {
  ScenarioConfig c = default_scenario_config(kind);
  c.duration = s.number("duration_s", "duration", c.duration, 1, 600);
  c.policy_frequency = s.integer("policy_frequency_hz", "policy_frequency", c.policy_frequency, 1, 15);
  c.simulation_frequency = s.integer("simulation_frequency_hz", "simulation_frequency", c.simulation_frequency, 1, 120);
  if (c.simulation_frequency % c.policy_frequency != 0) {
    throw ConfigError(s.file() + ": key '" + s.key_path("simulation_frequency_hz") + "': must be a multiple of policy_frequency_hz");
  }
  const int max_avs = kind == ScenarioKind::kIntersection || kind == ScenarioKind::kRoundabout ? 4 : 32;
  c.n_avs = s.integer("n_avs", c.n_avs, 1, max_avs);
  c.behaviour = s.choice("behaviour", c.behaviour, behaviour_names());
  c.randomize_delta = s.boolean("randomize_delta", c.randomize_delta);
  c.av_target_speeds = s.numbers("av_target_speeds_m_per_s", "av_target_speeds", c.av_target_speeds, 0, 40);
  if (c.av_target_speeds.size() < 2) {
    throw ConfigError(s.file() + ": key '" + s.key_path("av_target_speeds_m_per_s") + "': needs at least 2 speeds");
  }
  c.av_speed = s.number("av_speed_m_per_s", "av_speed", c.av_speed, 0, 40);
  c.av_driver = s.choice("av_driver", c.av_driver, {"mdp", "idm"});
  c.idm_brake_limit = s.number("idm_brake_limit_m_per_s2", "idm_brake_limit", c.idm_brake_limit, 1, 20);
  c.idm_no_reverse = s.boolean("idm_no_reverse", c.idm_no_reverse);
  c.idm_look_past_lane_end = s.boolean("idm_look_past_lane_end", c.idm_look_past_lane_end);
  switch (kind) {
    case ScenarioKind::kHighway:
      c.n_hvs = s.integer("n_hvs", c.n_hvs, 0, 200);
      c.lanes = s.integer("lanes", c.lanes, 1, 8);
      c.speed_limit = s.number("speed_limit_m_per_s", "speed_limit", c.speed_limit, 1, 40);
      c.road_length = s.number("road_length_m", "road_length", c.road_length, 100, 100000);
      c.ego_spacing = s.number("ego_spacing", c.ego_spacing, 0.1, 10);
      c.vehicles_density = s.number("vehicles_density", c.vehicles_density, 0.1, 10);
      break;
    case ScenarioKind::kMerge:
    case ScenarioKind::kExit:
      c.n_hvs = s.integer("n_hvs", c.n_hvs, 0, 100);
      c.lanes = s.integer("lanes", c.lanes, 1, 4);
      c.speed_limit = s.number("speed_limit_m_per_s", "speed_limit", c.speed_limit, 1, 40);
      if (kind == ScenarioKind::kMerge) {
        c.approach_length = s.number("approach_length_m", "approach_length", c.approach_length, 0, 2000);
        c.downstream_length = s.number("downstream_length_m", "downstream_length", c.downstream_length, 10, 10000);
      }
      c.front_x = s.number("front_x_m", "front_x", c.front_x, 0, kind == ScenarioKind::kMerge ? 305 + c.downstream_length : 395);
      c.gap_min = s.number("gap_min_m", "gap_min", c.gap_min, 8, 200);
      c.gap_max = s.number("gap_max_m", "gap_max", c.gap_max, c.gap_min, 200);
      c.mission_position = s.number("mission_position_m", "mission_position", c.mission_position, 0, kind == ScenarioKind::kMerge ? 149 : 395);
      c.mission_speed = s.number("mission_speed_m_per_s", "mission_speed", c.mission_speed, 0, 40);
      c.mission_target_speed = s.number("mission_target_speed_m_per_s", "mission_target_speed", c.mission_target_speed, 1, 40);
      {
        const int per_lane = (c.n_avs + c.n_hvs + c.lanes - 1) / c.lanes;
        if ((per_lane - 1) * c.gap_max > c.front_x + c.approach_length) {
          throw ConfigError(s.file() + ": key '" + s.key_path("n_hvs") + "': " + std::to_string(per_lane) +
                            " vehicles per lane at gaps up to gap_max_m do not fit behind front_x_m");
        }
      }
      if (kind == ScenarioKind::kMerge) {
        c.hv_speed_min = s.number("hv_speed_min_m_per_s", "hv_speed_min", c.hv_speed_min, 0, 40);
        c.hv_speed_max = s.number("hv_speed_max_m_per_s", "hv_speed_max", c.hv_speed_max, c.hv_speed_min, 40);
      } else {
        c.hv_lane_change = s.boolean("hv_lane_change", c.hv_lane_change);
      }
      break;
    case ScenarioKind::kIntersection:
      c.spawn_probability = s.number("spawn_probability", c.spawn_probability, 0, 1);
      c.initial_vehicles = s.integer("initial_vehicles", c.initial_vehicles, 0, 40);
      c.committed_keep_going = s.boolean("committed_keep_going", c.committed_keep_going);
      c.yield_until_clear = s.boolean("yield_until_clear", c.yield_until_clear);
      break;
    case ScenarioKind::kRoundabout:
      c.n_hvs = s.integer("n_hvs", c.n_hvs, 0, 12);
      c.right_of_way = s.boolean("right_of_way", c.right_of_way);
      c.exit_from_outer_lane = s.boolean("exit_from_outer_lane", c.exit_from_outer_lane);
      c.exit_lookahead = s.integer("exit_lookahead", c.exit_lookahead, 1, 8);
      c.yield_until_clear = s.boolean("yield_until_clear", c.yield_until_clear);
      break;
  }
  s.finish();
  return c;
}

Simulation::Simulation(ScenarioConfig config) : config_(std::move(config)) {
  switch (config_.kind) {
    case ScenarioKind::kHighway: network_ = highway_network(config_); break;
    case ScenarioKind::kMerge: network_ = merge_network(config_); break;
    case ScenarioKind::kExit: network_ = exit_network(config_); break;
    case ScenarioKind::kIntersection: network_ = intersection_network(); break;
    case ScenarioKind::kRoundabout: network_ = roundabout_network(); break;
  }
  reset(0);
}

Vehicle Simulation::make_hv(Vehicle v) {
  static const Behaviour kMix[3] = {Behaviour::kAggressive, Behaviour::kModerate, Behaviour::kConservative};
  Behaviour b = Behaviour::kDefault;
  if (config_.behaviour == "mixed") {
    b = kMix[rng_.integer(3)];
  } else if (config_.behaviour == "aggressive") {
    b = Behaviour::kAggressive;
  } else if (config_.behaviour == "moderate") {
    b = Behaviour::kModerate;
  } else if (config_.behaviour == "conservative") {
    b = Behaviour::kConservative;
  }
  v.behaviour = b;
  behaviour_params(b, &v.idm, &v.mobil);
  if (b == Behaviour::kDefault && config_.kind == ScenarioKind::kIntersection) {
    v.idm.distance_wanted = 7;  // IntersectionEnv lowers the jam distance and stiffens IDM
    v.idm.comfort_acc_max = 6;
    v.idm.comfort_acc_min = -3;
  }
  if (config_.randomize_delta) v.idm.delta = rng_.uniform(3.5, 4.5);
  apply_idm_departures(&v.idm);
  return v;
}

void Simulation::apply_idm_departures(IdmParams* idm) const {
  idm->brake_max = config_.idm_brake_limit;
  idm->no_reverse = config_.idm_no_reverse;
  idm->look_past_lane_end = config_.idm_look_past_lane_end;
}

Vehicle Simulation::make_av(Vehicle v) const {
  if (config_.av_driver != "idm") return v;
  Vehicle h = road_->make_human(v.position, v.heading, v.speed, v.target_speed);
  h.route = std::move(v.route);
  h.behaviour = Behaviour::kConservative;
  behaviour_params(h.behaviour, &h.idm, &h.mobil);
  apply_idm_departures(&h.idm);
  return h;
}

bool Simulation::is_av(int id) const { return std::find(av_ids_.begin(), av_ids_.end(), id) != av_ids_.end(); }

void Simulation::reset(uint64_t seed) {
  rng_.reseed(seed, 0x5CE7A210);
  if (road_) {
    road_->clear();
  } else {
    road_ = std::make_unique<Road>(network_);
  }
  av_ids_.clear();
  mission_id_ = -1;
  mission_done_ = false;
  time_ = 0.0;
  steps_ = 0;
  build();
  road_->events().clear();
}

bool Simulation::any_crash() const {
  for (const auto& v : road_->vehicles()) {
    if (v.crashed) return true;
  }
  return false;
}

bool Simulation::reached_goal(const Vehicle& v) const {
  const RoadNetwork& net = road_->network();
  const LaneIndex li = v.lane_index;
  switch (config_.kind) {
    case ScenarioKind::kMerge:
      return (net.node_name(li.from) == "b" && net.node_name(li.to) == "c" && li.id < config_.lanes) ||
             net.node_name(li.from) == "c";
    case ScenarioKind::kExit:
      return net.node_name(li.to) == "exit";
    case ScenarioKind::kIntersection: {
      const std::string& f = net.node_name(li.from);
      const std::string& t = net.node_name(li.to);
      return f.rfind("il", 0) == 0 && t.rfind("o", 0) == 0 &&
             net.lane(li).local_coordinates(v.position).s >= 25;
    }
    case ScenarioKind::kRoundabout:
      return net.node_name(li.to).size() == 3 && net.node_name(li.to).back() == 'r' &&
             net.node_name(li.to)[1] == 'x';
    case ScenarioKind::kHighway:
      return false;
  }
  return false;
}

void Simulation::add_av(Vehicle v) { av_ids_.push_back(road_->vehicles()[road_->add_vehicle(make_av(std::move(v)))].id); }

void Simulation::build() {
  switch (config_.kind) {
    case ScenarioKind::kHighway:
      build_highway();
      break;
    case ScenarioKind::kMerge:
    case ScenarioKind::kExit:
      build_merge_or_exit();
      break;
    case ScenarioKind::kIntersection:
      build_intersection();
      break;
    case ScenarioKind::kRoundabout:
      build_roundabout();
      break;
  }
}

void Simulation::build_highway() {
  Road& road = *road_;
  const RoadNetwork& net = road.network();
  const auto& c = config_;
  // highway-env HighwayEnv._create_vehicles: each AV followed by its share of HVs, every
  // vehicle placed ahead of the furthest one (Vehicle.create_random).
  const int from = net.find_node("0"), to = net.find_node("1");
  auto create_random = [&](double speed, double spacing) {
    const int lane_id = rng_.integer(c.lanes);
    const LaneIndex li{from, to, lane_id};
    const Lane& lane = net.lane(li);
    if (speed < 0) speed = rng_.uniform(0.7 * lane.speed_limit, 0.8 * lane.speed_limit);
    const double offset = spacing * (12 + 1.0 * speed) * std::exp(-5.0 / 40.0 * c.lanes);
    double x0 = 3 * offset;
    if (road.vehicle_count() > 0) {
      x0 = -1e300;
      for (const auto& v : road.vehicles()) x0 = std::max(x0, lane.local_coordinates(v.position).s);
    }
    x0 += offset * rng_.uniform(0.9, 1.1);
    return std::make_tuple(lane.position(x0, 0), lane.heading_at(x0), speed);
  };
  for (int k = 0; k < c.n_avs; ++k) {
    // near_split: the first (n_hvs % n_avs) AVs get one more HV
    const int others = c.n_hvs / c.n_avs + (k < c.n_hvs % c.n_avs ? 1 : 0);
    const auto [p, h, sp] = create_random(c.av_speed, c.ego_spacing);
    add_av(road.make_controlled(p, h, sp, &c.av_target_speeds));
    for (int o = 0; o < others; ++o) {
      const auto [q, hq, sq] = create_random(-1, 1.0 / c.vehicles_density);
      road.add_vehicle(make_hv(road.make_human(q, hq, sq)));
    }
  }
}

void Simulation::build_merge_or_exit() {
  Road& road = *road_;
  const RoadNetwork& net = road.network();
  const auto& c = config_;
  // AVs and HVs in a random order, spread over the lanes in turn, from front_x backwards
  // with random gaps; in the exit scenario the exiting HV's spot on the rightmost lane is kept
  // free.
  const bool merge = c.kind == ScenarioKind::kMerge;
  const int n = c.n_avs + c.n_hvs;
  std::vector<int> slots(n);
  for (int k = 0; k < n; ++k) slots[k] = k < c.n_avs ? 1 : 0;
  for (int k = n - 1; k > 0; --k) std::swap(slots[k], slots[rng_.integer(k + 1)]);
  std::vector<double> next_x(c.lanes, c.front_x);
  const std::string first_from = merge ? "a" : "0", first_to = merge ? "b" : "1";
  auto main_lane = [&](double x, int id) -> LaneIndex {
    if (merge && x >= 230) return {net.find_node("b"), net.find_node("c"), id};
    return {net.find_node(first_from), net.find_node(first_to), id};
  };
  for (int k = 0; k < n; ++k) {
    const int lane_id = k % c.lanes;
    double x = next_x[lane_id];
    if (!merge && lane_id == c.lanes - 1 && x > c.mission_position - c.gap_min &&
        x < c.mission_position + c.gap_min) {
      x = c.mission_position - c.gap_min;
    }
    if (x < (merge ? -c.approach_length : 0.0)) {
      throw std::invalid_argument(c.name + ": the vehicles do not fit behind front_x");
    }
    next_x[lane_id] = x - rng_.uniform(c.gap_min, c.gap_max);
    const Lane& lane = net.lane(main_lane(x, lane_id));
    const double s = lane.local_coordinates({x, lane.start.y}).s;
    if (slots[k]) {
      add_av(road.make_controlled(lane.position(s, 0), lane.heading_at(s), c.av_speed, &c.av_target_speeds));
    } else {
      const double speed = merge ? rng_.uniform(c.hv_speed_min, c.hv_speed_max) : lane.speed_limit;
      Vehicle v = make_hv(road.make_human(lane.position(s, 0), lane.heading_at(s), speed));
      v.enable_lane_change = merge || c.hv_lane_change;
      road.add_vehicle(std::move(v));
    }
  }
  if (merge) {
    const LaneIndex ramp{net.find_node("j"), net.find_node("k"), 0};
    Vehicle m = make_hv(road.make_human_on_lane(ramp, c.mission_position, c.mission_speed));
    m.target_speed = c.mission_target_speed;
    m.is_mission = true;
    mission_id_ = road.vehicles()[road.add_vehicle(std::move(m))].id;
    const Lane& bc_ramp = net.lane({net.find_node("b"), net.find_node("c"), c.lanes});
    road.add_object(road.make_obstacle(bc_ramp.position(80, 0)));
  } else {
    // The exiting HV drives on the rightmost lane and has a route through the extra lane.
    const int from = net.find_node("0"), to = net.find_node("1");
    const Lane& lane = net.lane({from, to, c.lanes - 1});
    const double x = c.mission_position;
    Vehicle m = make_hv(road.make_human(lane.position(x, 0), lane.heading_at(x), c.mission_speed,
                                        c.mission_target_speed));
    m.route = {{from, to, -1}, {to, net.find_node("2"), c.lanes}, {net.find_node("2"), net.find_node("exit"), 0}};
    m.is_mission = true;
    mission_id_ = road.vehicles()[road.add_vehicle(std::move(m))].id;
  }
}

void Simulation::build_intersection() {
  Road& road = *road_;
  const RoadNetwork& net = road.network();
  const auto& c = config_;
  road.set_regulated(true);
  RoadRules rules;
  rules.committed_keep_going = c.committed_keep_going;
  rules.yield_until_clear = c.yield_until_clear;
  road.set_rules(rules);
  for (int t = 0; t + 1 < c.initial_vehicles; ++t) {
    const double lon = c.initial_vehicles > 1 ? 80.0 * t / (c.initial_vehicles - 1) : 0.0;
    spawn_intersection_vehicle(lon, 1.0, 1.0, c.spawn_probability, false);
  }
  const double dt = 1.0 / c.simulation_frequency;
  for (int k = 0; k < 3 * c.simulation_frequency; ++k) {
    road.act();
    road.step(dt);
  }
  spawn_intersection_vehicle(60, 0.1, 0.0, 1.0, true);  // the challenger
  for (int k = 0; k < c.n_avs; ++k) {
    const std::string corner = std::to_string(k % 4);
    const LaneIndex li{net.find_node("o" + corner), net.find_node("ir" + corner), 0};
    const Lane& lane = net.lane(li);
    const int dest_corner = (k + 1 + rng_.integer(3)) % 4;
    Vehicle v = road.make_controlled(lane.position(60 + 5 * (1 + rng_.normal()), 0), lane.heading_at(60),
                                     lane.speed_limit, &c.av_target_speeds, lane.speed_limit);
    road.plan_route_to(v, net.find_node("o" + std::to_string(dest_corner)));
    const Vec2 p = v.position;
    add_av(std::move(v));
    // prevent early collisions
    road.retain_vehicles([&](const Vehicle& o) { return is_av(o.id) || (o.position - p).norm() >= 20; });
  }
}

void Simulation::build_roundabout() {
  Road& road = *road_;
  const RoadNetwork& net = road.network();
  const auto& c = config_;
  road.set_regulated(c.right_of_way);
  RoadRules rules;
  rules.exit_from_nearest_lane = c.exit_from_outer_lane;
  rules.exit_lookahead = c.exit_lookahead;
  rules.yield_until_clear = c.yield_until_clear;
  road.set_rules(rules);
  const char* entries[4][3] = {{"ser", "ses", "nxs"}, {"ner", "nes", "sxs"}, {"eer", "ees", "wxs"}, {"wer", "wes", "exs"}};
  for (int k = 0; k < c.n_avs; ++k) {
    const LaneIndex li{net.find_node(entries[k][0]), net.find_node(entries[k][1]), 0};
    const Lane& lane = net.lane(li);
    Vehicle v = road.make_controlled(lane.position(125, 0), lane.heading_at(140), c.av_speed, &c.av_target_speeds);
    road.plan_route_to(v, net.find_node(entries[k][2]));
    add_av(std::move(v));
  }
  // highway-env's four HVs first (incoming on the inner ring, two on the outer ring, one
  // entering from the east), then further ones around the ring and at the free entries.
  struct Slot { const char* from; const char* to; int id; double s; };
  std::vector<Slot> hv_slots = {{"we", "sx", 1, 5},  {"we", "sx", 0, 20}, {"we", "sx", 0, -20},
                                {"eer", "ees", 0, 50}, {"ee", "nx", 0, 10}, {"ne", "wx", 1, 12},
                                {"ex", "ee", 1, 8},  {"nx", "ne", 0, 6},  {"wer", "wes", 0, 60},
                                {"ser", "ses", 0, 40}, {"ner", "nes", 0, 40}, {"sx", "se", 1, 8}};
  const char* destinations[3] = {"exr", "sxr", "nxr"};
  int placed = 0;
  for (const auto& slot : hv_slots) {
    if (placed >= c.n_hvs) break;
    const LaneIndex li{net.find_node(slot.from), net.find_node(slot.to), slot.id};
    const double s = slot.s + rng_.normal() * 2;
    Vehicle v = make_hv(road.make_human_on_lane(li, s, 16 + rng_.normal() * 2));
    bool clear = true;
    for (const auto& o : road.vehicles()) clear &= (o.position - v.position).norm() > 15;
    if (!clear) continue;
    road.plan_route_to(v, net.find_node(destinations[rng_.integer(3)]));
    road.add_vehicle(std::move(v));
    ++placed;
  }
}

void Simulation::spawn_intersection_vehicle(double longitudinal, double position_deviation, double speed_deviation,
                                            double probability, bool go_straight) {
  if (rng_.uniform() > probability) return;
  Road& road = *road_;
  const RoadNetwork& net = road.network();
  const int r0 = rng_.integer(4);
  int r1 = (r0 + 1 + rng_.integer(3)) % 4;
  if (go_straight) r1 = (r0 + 2) % 4;
  const LaneIndex li{net.find_node("o" + std::to_string(r0)), net.find_node("ir" + std::to_string(r0)), 0};
  Vehicle v = road.make_human_on_lane(li, longitudinal + 5 + rng_.normal() * position_deviation,
                                      8 + rng_.normal() * speed_deviation);
  for (const auto& o : road.vehicles()) {
    if ((o.position - v.position).norm() < 15) return;
  }
  road.plan_route_to(v, net.find_node("o" + std::to_string(r1)));
  road.add_vehicle(make_hv(std::move(v)));
}

void Simulation::clear_intersection_vehicles() {
  const RoadNetwork& net = road_->network();
  road_->retain_vehicles([&](const Vehicle& v) {
    if (is_av(v.id)) return true;
    const std::string& f = net.node_name(v.lane_index.from);
    const std::string& t = net.node_name(v.lane_index.to);
    const Lane& lane = net.lane(v.lane_index);
    const bool leaving = f.find("il") != std::string::npos && t.find('o') != std::string::npos &&
                         lane.local_coordinates(v.position).s >= lane.length - 4 * v.length;
    return !leaving;
  });
}

const PolicyStepEvents& Simulation::step(const MetaAction* actions) {
  Road& road = *road_;
  events_.frames.clear();
  events_.offroad.clear();
  events_.mission_success = false;
  const int frames = config_.simulation_frequency / config_.policy_frequency;
  const double dt = 1.0 / config_.simulation_frequency;
  for (int f = 0; f < frames; ++f) {
    if (f == 0) {
      for (int k = 0; k < av_count(); ++k) {
        const int i = av_index(k);
        if (i >= 0 && road.vehicles()[i].kind == VehicleKind::kControlled) road.apply_action(i, actions[k]);
      }
    }
    road.act();
    road.step(dt);
    if (on_frame_) on_frame_(road);
  }
  auto& ev = road.events();
  events_.frames.crashes.insert(events_.frames.crashes.end(), ev.crashes.begin(), ev.crashes.end());
  events_.frames.lane_changes.insert(events_.frames.lane_changes.end(), ev.lane_changes.begin(), ev.lane_changes.end());
  ev.clear();
  time_ += 1.0 / config_.policy_frequency;
  ++steps_;
  for (int i = 0; i < road.vehicle_count(); ++i) {
    if (!road.on_road(i)) events_.offroad.push_back(road.vehicles()[i].id);
  }
  if (mission_id_ >= 0 && !mission_done_) {
    const int m = road.index_of_id(mission_id_);
    if (m >= 0 && reached_goal(road.vehicles()[m])) {
      mission_done_ = true;
      events_.mission_success = true;
    }
  }
  if (config_.kind == ScenarioKind::kIntersection) {
    clear_intersection_vehicles();
    spawn_intersection_vehicle(0, 1.0, 1.0, config_.spawn_probability, false);
  }
  return events_;
}

}  // namespace foresight::sim
