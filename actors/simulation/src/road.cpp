#include "foresight/sim/road.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace foresight::sim {
namespace {

// ControlledVehicle constants (highway-env v1.7.1)
constexpr double kTauAcc = 0.6;                  // [s]
constexpr double kTauHeading = 0.2;              // [s]
constexpr double kTauLateral = 0.6;              // [s]
constexpr double kTauPursuit = 0.5 * kTauHeading;  // [s] look-ahead of the heading reference
constexpr double kKpA = 1.0 / kTauAcc;
constexpr double kKpHeading = 1.0 / kTauHeading;
constexpr double kKpLateral = 1.0 / kTauLateral;
constexpr double kMaxSteeringAngle = kPi / 3.0;  // [rad]

int sign(double x) { return (x > 0) - (x < 0); }

bool point_in_rotated_rectangle(Vec2 p, Vec2 c, double length, double width, double angle) {
  // highway-env rotates by +angle here (not -angle); kept for fidelity of the yielding rule.
  const double co = std::cos(angle), si = std::sin(angle);
  const Vec2 d = p - c;
  const Vec2 ru{co * d.x - si * d.y, si * d.x + co * d.y};
  return -length / 2 <= ru.x && ru.x <= length / 2 && -width / 2 <= ru.y && ru.y <= width / 2;
}

bool has_corner_inside(Vec2 c1, double l1, double w1, double a1, Vec2 c2, double l2, double w2, double a2) {
  const double co = std::cos(a1), si = std::sin(a1);
  const double hl = l1 / 2, hw = w1 / 2;
  const double pts[9][2] = {{-hl, -hw}, {-hl, hw}, {hl, hw}, {hl, -hw}, {0, 0}, {-hl, 0}, {hl, 0}, {0, -hw}, {0, hw}};
  for (const auto& q : pts) {
    const Vec2 p{co * q[0] - si * q[1] + c1.x, si * q[0] + co * q[1] + c1.y};
    if (point_in_rotated_rectangle(p, c2, l2, w2, a2)) return true;
  }
  return false;
}

}  // namespace

int speed_to_index(const std::vector<double>& grid, double speed) {
  const int n = static_cast<int>(grid.size());
  if (n < 2) return 0;
  const double x = (speed - grid.front()) / (grid.back() - grid.front());
  return static_cast<int>(clip(std::nearbyint(x * (n - 1)), 0, n - 1));  // numpy rounds half to even
}

Road::Road(std::shared_ptr<const RoadNetwork> network) : network_(std::move(network)) {
  if (!network_ || network_->lane_count() == 0) throw std::invalid_argument("Road needs a network with lanes");
}

Vehicle Road::make_human(Vec2 position, double heading, double speed, double target_speed, LaneIndex target_lane,
                         double timer) const {
  Vehicle v;
  v.kind = VehicleKind::kHuman;
  v.position = position;
  v.heading = heading;
  v.speed = speed;
  v.lane_index = network_->closest_lane_index(position, heading);
  v.target_lane_index = target_lane.valid() ? target_lane : v.lane_index;
  v.target_speed = target_speed != 0.0 ? target_speed : speed;
  v.timer = timer != 0.0 ? timer : py_mod((position.x + position.y) * kPi, v.mobil.lane_change_delay);
  return v;
}

Vehicle Road::make_controlled(Vec2 position, double heading, double speed, const std::vector<double>* target_speeds,
                              double target_speed) const {
  if (!target_speeds || target_speeds->empty()) throw std::invalid_argument("an AV needs a target-speed grid");
  Vehicle v;
  v.kind = VehicleKind::kControlled;
  v.position = position;
  v.heading = heading;
  v.speed = speed;
  v.lane_index = network_->closest_lane_index(position, heading);
  v.target_lane_index = v.lane_index;
  v.target_speeds = target_speeds;
  v.speed_index = speed_to_index(*target_speeds, target_speed != 0.0 ? target_speed : speed);
  v.target_speed = (*target_speeds)[v.speed_index];
  return v;
}

Vehicle Road::make_obstacle(Vec2 position, double heading) const {
  Vehicle o;
  o.kind = VehicleKind::kObstacle;
  o.length = 2.0;
  o.width = 2.0;
  o.position = position;
  o.heading = heading;
  o.lane_index = network_->closest_lane_index(position, heading);
  o.target_lane_index = o.lane_index;
  return o;
}

Vehicle Road::make_human_on_lane(LaneIndex lane, double longitudinal, double speed) const {
  const Lane& l = network_->lane(lane);
  return make_human(l.position(longitudinal, 0.0), l.heading_at(longitudinal), speed);
}

void Road::clear() {
  vehicles_.clear();
  objects_.clear();
  next_id_ = 0;
  regulated_ = false;
  rules_ = RoadRules{};
  steps_ = 0;
  events_.clear();
  crashed_pairs_.clear();
  invalidate();
}

int Road::add_vehicle(Vehicle v) {
  v.id = next_id_++;
  vehicles_.push_back(std::move(v));
  invalidate();
  return static_cast<int>(vehicles_.size()) - 1;
}

void Road::add_object(Vehicle o) {
  o.id = -1 - static_cast<int>(objects_.size());
  objects_.push_back(std::move(o));
  invalidate();
}

int Road::index_of_id(int id) const {
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    if (vehicles_[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

const Road::Coord* Road::lane_coords(int flat_lane) {
  const int n = entity_count();
  const int lanes = network_->lane_count();
  if (cache_stride_ != n || static_cast<int>(cache_epoch_.size()) != lanes) {
    cache_stride_ = n;
    cache_.assign(static_cast<size_t>(n) * lanes, Coord{0, 0, false});
    cache_epoch_.assign(lanes, 0);
  }
  Coord* row = cache_.data() + static_cast<size_t>(flat_lane) * n;
  if (cache_epoch_[flat_lane] != epoch_) {
    const Lane& lane = network_->lane_at(flat_lane);
    for (int i = 0; i < n; ++i) {
      const auto c = lane.local_coordinates(entity(i).position);
      row[i] = {c.s, c.r, lane.on_lane(c, 1.0)};
    }
    cache_epoch_[flat_lane] = epoch_;
  }
  return row;
}

std::pair<int, int> Road::neighbour_vehicles(int i, const LaneIndex& lane) {
  if (!lane.valid()) return {-1, -1};
  const Coord* c = lane_coords(network_->flat(lane));
  const double s = c[i].s;
  int front = -1, rear = -1;
  double s_front = 0.0, s_rear = 0.0;
  const int n = entity_count();
  for (int k = 0; k < n; ++k) {
    if (k == i || !c[k].on) continue;
    const double sv = c[k].s;
    if (s <= sv && (front < 0 || sv <= s_front)) {
      s_front = sv;
      front = k;
    }
    if (sv < s && (rear < 0 || sv > s_rear)) {
      s_rear = sv;
      rear = k;
    }
  }
  return {front, rear};
}

double Road::lane_distance(int ego, int other) {
  const Coord* c = lane_coords(network_->flat(entity(ego).lane_index));
  return c[other].s - c[ego].s;
}

bool Road::on_road(int i) const {
  const Vehicle& v = entity(i);
  return network_->lane(v.lane_index).on_lane(v.position);
}

void Road::refresh_directions() {
  const int n = entity_count();
  if (dir_epoch_ == epoch_ && static_cast<int>(dir_.size()) == n) return;
  dir_.resize(n);
  for (int i = 0; i < n; ++i) dir_[i] = entity(i).direction();
  dir_epoch_ = epoch_;
}

double Road::desired_gap(const Vehicle& p, int ego, int front) const {
  const Vehicle& e = entity(ego);
  const Vehicle& f = entity(front);
  const double ab = -p.idm.comfort_acc_max * p.idm.comfort_acc_min;
  const Vec2 dir = dir_[ego];
  const double dv = (dir_[ego] * e.speed - dir_[front] * f.speed).dot(dir);
  return p.idm.distance_wanted + e.speed * p.idm.time_wanted + e.speed * dv / (2 * std::sqrt(ab));
}

double Road::idm_acceleration(const Vehicle& p, int ego, int front) {
  if (ego < 0 || !entity(ego).is_vehicle()) return 0.0;
  refresh_directions();
  return idm_acceleration_at(p, ego, front, front >= 0 ? lane_distance(ego, front) : 0.0);
}

double Road::idm_acceleration_at(const Vehicle& p, int ego, int front, double d) {
  if (ego < 0 || !entity(ego).is_vehicle()) return 0.0;
  refresh_directions();
  const Vehicle& e = entity(ego);
  const double ego_target_speed = std::abs(not_zero(e.target_speed));
  double acc = p.idm.comfort_acc_max * (1 - std::pow(std::max(e.speed, 0.0) / ego_target_speed, p.idm.delta));
  if (front >= 0) {
    const double ratio = desired_gap(p, ego, front) / not_zero(d);
    acc -= p.idm.comfort_acc_max * (ratio * ratio);
  }
  return acc;
}

std::pair<int, double> Road::leader_on_next_lane(int i, double within) {
  const Vehicle& v = vehicles_[i];
  thread_local Route route;  // next_lane consumes the route: work on a copy (capacity reused)
  route.assign(v.route.begin(), v.route.end());
  const LaneIndex next = network_->next_lane(v.lane_index, &route, v.position);
  if (next == v.lane_index || !next.valid()) return {-1, 0.0};
  const Lane& cur = network_->lane(v.lane_index);
  const double remaining = cur.length - lane_coords(network_->flat(v.lane_index))[i].s;
  const Coord* c = lane_coords(network_->flat(next));
  int best = -1;
  double best_d = within;
  for (int k = 0; k < entity_count(); ++k) {
    if (k == i || !c[k].on) continue;
    const double d = remaining + c[k].s;
    if (d > 0 && d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return {best, best_d};
}

void Road::set_target_lane(Vehicle& v, const LaneIndex& lane) {
  if (lane == v.target_lane_index) return;
  if (lane.same_road(v.target_lane_index)) events_.lane_changes.push_back({v.id, v.target_lane_index, lane});
  v.target_lane_index = lane;
}

void Road::follow_road(Vehicle& v) {
  if (network_->lane(v.target_lane_index).after_end(v.position)) {
    const int destination = v.route.empty() ? -1 : v.route.back().to;
    LaneIndex next = network_->next_lane(v.target_lane_index, &v.route, v.position);
    if (rules_.exit_from_nearest_lane && v.kind == VehicleKind::kHuman) skip_exit_if_on_wrong_lane(v, &next, destination);
    v.target_lane_index = next;
  }
}

namespace {
// The lane of road (from, to) nearest to the start of lane `into` (where a narrower road leaves).
int nearest_lane_to(const RoadNetwork& net, int from, int to, const LaneIndex& into) {
  const Vec2 start = net.lane({into.from, into.to, 0}).position(0, 0);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int l = 0; l < net.lanes_on_road(from, to); ++l) {
    const double d = net.lane({from, to, l}).distance(start);
    if (d < best_d) {
      best_d = d;
      best = l;
    }
  }
  return best;
}
}  // namespace

int Road::exit_lane(const Vehicle& v, int lookahead) const {
  const RoadNetwork& net = *network_;
  LaneIndex prev = v.target_lane_index;
  const int n = net.lanes_on_road(prev.from, prev.to);
  if (n < 2) return -1;
  size_t k = !v.route.empty() && v.route.front().same_road(prev) ? 1 : 0;
  for (int j = 0; j < lookahead && k < v.route.size(); ++j, ++k) {
    const LaneIndex& e = v.route[k];
    if (e.from != prev.to) return -1;
    const int m = net.lanes_on_road(e.from, e.to);
    if (m < n) return nearest_lane_to(net, prev.from, prev.to, e);
    if (m != n) return -1;
    prev = e;
  }
  return -1;
}

void Road::skip_exit_if_on_wrong_lane(Vehicle& v, LaneIndex* next, int destination) const {
  const LaneIndex cur = v.target_lane_index;
  const int n = network_->lanes_on_road(cur.from, cur.to);
  if (!next->valid() || n < 2 || network_->lanes_on_road(next->from, next->to) >= n) return;
  if (nearest_lane_to(*network_, cur.from, cur.to, *next) == cur.id) return;
  for (int to : network_->successors(cur.to)) {
    if (to == next->to || network_->lanes_on_road(cur.to, to) != n) continue;
    // go on along the road (once more round the ring) and take the exit next time
    *next = {cur.to, to, cur.id};
    v.route.clear();
    v.route.push_back(*next);
    if (destination >= 0) {
      const auto path = network_->shortest_path(to, destination);
      for (size_t k = 0; k + 1 < path.size(); ++k) v.route.push_back({path[k], path[k + 1], -1});
    }
    return;
  }
}

bool Road::keep_to_exit_lane(int i) {
  Vehicle& v = vehicles_[i];
  if (v.lane_index != v.target_lane_index) return false;  // a change under way: MOBIL's abort rule
  const int want = exit_lane(v, rules_.exit_lookahead);
  if (want < 0) return false;
  if (want == v.lane_index.id) return true;  // on the exit lane: stay
  const LaneIndex side{v.lane_index.from, v.lane_index.to, v.lane_index.id + sign(want - v.lane_index.id)};
  if (std::abs(v.speed) < 1 || !network_->lane(side).is_reachable_from(v.position)) return true;
  const auto [new_preceding, new_following] = neighbour_vehicles(i, side);
  if (idm_acceleration(v, new_following, i) < -v.mobil.max_braking_imposed) return true;
  if (idm_acceleration(v, i, new_preceding) < -v.mobil.max_braking_imposed) return true;
  set_target_lane(v, side);
  return true;
}

double Road::steering_control(const Vehicle& v, const LaneIndex& target) const {
  const Lane& lane = network_->lane(target);
  const auto c = lane.local_coordinates(v.position);
  const double lane_next = c.s + v.speed * kTauPursuit;
  const double lane_future_heading = lane.heading_at(lane_next);
  const double lateral_speed_command = -kKpLateral * c.r;
  const double heading_command = std::asin(clip(lateral_speed_command / not_zero(v.speed), -1, 1));
  const double heading_ref = lane_future_heading + clip(heading_command, -kPi / 4, kPi / 4);
  const double heading_rate_command = kKpHeading * wrap_to_pi(heading_ref - v.heading);
  const double slip_angle = std::asin(clip(v.length / 2 / not_zero(v.speed) * heading_rate_command, -1, 1));
  const double steering = std::atan(2 * std::tan(slip_angle));
  return clip(steering, -kMaxSteeringAngle, kMaxSteeringAngle);
}

void Road::apply_action(int i, MetaAction action) {
  Vehicle& v = vehicles_.at(i);
  if (v.kind != VehicleKind::kControlled) throw std::invalid_argument("apply_action on a vehicle that is not an AV");
  const auto& grid = *v.target_speeds;
  const int n = static_cast<int>(grid.size());
  if (action == MetaAction::kFaster || action == MetaAction::kSlower) {
    v.speed_index = speed_to_index(grid, v.speed) + (action == MetaAction::kFaster ? 1 : -1);
    v.speed_index = std::clamp(v.speed_index, 0, n - 1);
    v.target_speed = grid[v.speed_index];
    follow_road(v);
    return;
  }
  follow_road(v);
  if (action == MetaAction::kLaneLeft || action == MetaAction::kLaneRight) {
    const LaneIndex t = v.target_lane_index;
    const int lanes = network_->lanes_on_road(t.from, t.to);
    const int id = std::clamp(t.id + (action == MetaAction::kLaneRight ? 1 : -1), 0, lanes - 1);
    const LaneIndex candidate{t.from, t.to, id};
    if (network_->lane(candidate).is_reachable_from(v.position)) set_target_lane(v, candidate);
  }
}

void Road::act() {
  refresh_directions();
  for (int i = 0; i < vehicle_count(); ++i) {
    switch (vehicles_[i].kind) {
      case VehicleKind::kHuman: act_human(i); break;
      case VehicleKind::kControlled: act_controlled(i); break;
      case VehicleKind::kObstacle: break;
    }
  }
}

void Road::act_controlled(int i) {
  Vehicle& v = vehicles_[i];
  follow_road(v);
  v.steering = clip(steering_control(v, v.target_lane_index), -kMaxSteeringAngle, kMaxSteeringAngle);
  v.acceleration = kKpA * (v.target_speed - v.speed);
}

void Road::act_human(int i) {
  Vehicle& v = vehicles_[i];
  if (v.crashed) return;
  follow_road(v);
  if (v.enable_lane_change && !(rules_.exit_from_nearest_lane && keep_to_exit_lane(i))) change_lane_policy(i);
  v.steering = clip(steering_control(v, v.target_lane_index), -kMaxSteeringAngle, kMaxSteeringAngle);
  auto [front, rear] = neighbour_vehicles(i, v.lane_index);
  (void)rear;
  double acc = idm_acceleration(v, i, front);
  if (v.idm.look_past_lane_end) {
    // highway-env only sees vehicles on the current lane (and 5 m past its end): on short lanes
    // (roundabout arcs, merge sections) a slow leader just past the end is invisible.
    const double d_front = front >= 0 ? lane_distance(i, front) : std::numeric_limits<double>::infinity();
    const auto [next_front, d_next] = leader_on_next_lane(i, d_front);
    if (next_front >= 0) acc = std::min(acc, idm_acceleration_at(v, i, next_front, d_next));
  }
  if (v.lane_index != v.target_lane_index) {
    const auto target_neighbours = neighbour_vehicles(i, v.target_lane_index);
    acc = std::min(acc, idm_acceleration(v, i, target_neighbours.first));
  }
  v.acceleration = clip(acc, -v.idm.brake_max, v.idm.acc_max);
}

void Road::change_lane_policy(int i) {
  Vehicle& v = vehicles_[i];
  if (v.lane_index != v.target_lane_index) {
    // On the right road but a lane change is under way: abort it if someone else is already
    // changing into the same lane close ahead.
    if (v.lane_index.same_road(v.target_lane_index)) {
      for (int k = 0; k < vehicle_count(); ++k) {
        const Vehicle& o = vehicles_[k];
        if (k == i || o.kind == VehicleKind::kObstacle) continue;
        if (o.lane_index != v.target_lane_index && o.target_lane_index == v.target_lane_index) {
          const double d = lane_distance(i, k);
          const double d_star = desired_gap(v, i, k);
          if (0 < d && d < d_star) {
            set_target_lane(v, v.lane_index);
            break;
          }
        }
      }
    }
    return;
  }
  if (!(v.mobil.lane_change_delay < v.timer)) return;
  v.timer = 0;
  LaneIndex sides[2];
  const int n = network_->side_lanes(v.lane_index, sides);
  for (int k = 0; k < n; ++k) {
    if (!network_->lane(sides[k]).is_reachable_from(v.position)) continue;
    if (std::abs(v.speed) < 1) continue;
    if (mobil(i, sides[k])) set_target_lane(vehicles_[i], sides[k]);
  }
}

bool Road::mobil(int i, const LaneIndex& lane) {
  const Vehicle& v = vehicles_[i];
  const auto [new_preceding, new_following] = neighbour_vehicles(i, lane);
  const double new_following_a = idm_acceleration(v, new_following, new_preceding);
  const double new_following_pred_a = idm_acceleration(v, new_following, i);
  if (new_following_pred_a < -v.mobil.max_braking_imposed) return false;

  const auto [old_preceding, old_following] = neighbour_vehicles(i, v.lane_index);
  const double self_pred_a = idm_acceleration(v, i, new_preceding);
  if (!v.route.empty() && v.route.front().id >= 0) {
    const int want = v.route.front().id;
    if (sign(lane.id - v.target_lane_index.id) != sign(want - v.target_lane_index.id)) return false;
    if (self_pred_a < -v.mobil.max_braking_imposed) return false;
  } else {
    const double self_a = idm_acceleration(v, i, old_preceding);
    const double old_following_a = idm_acceleration(v, old_following, i);
    const double old_following_pred_a = idm_acceleration(v, old_following, old_preceding);
    const double jerk = self_pred_a - self_a +
                        v.mobil.politeness * (new_following_pred_a - new_following_a + old_following_pred_a - old_following_a);
    if (jerk < v.mobil.min_acc_gain) return false;
  }
  return true;
}

void Road::step_vehicle(Vehicle& v, double dt) {
  if (v.kind == VehicleKind::kHuman) v.timer += dt;
  // clip_actions
  if (v.crashed) {
    v.steering = 0;
    v.acceleration = -1.0 * v.speed;
  }
  if (v.speed > Vehicle::kMaxSpeed) {
    v.acceleration = std::min(v.acceleration, 1.0 * (Vehicle::kMaxSpeed - v.speed));
  } else if (v.speed < Vehicle::kMinSpeed) {
    v.acceleration = std::max(v.acceleration, 1.0 * (Vehicle::kMinSpeed - v.speed));
  }
  const double beta = std::atan(1.0 / 2 * std::tan(v.steering));
  v.position.x += v.speed * std::cos(v.heading + beta) * dt;
  v.position.y += v.speed * std::sin(v.heading + beta) * dt;
  v.distance_travelled += std::abs(v.speed) * dt;
  if (v.has_impact) {
    v.position += v.impact;
    v.crashed = true;
    v.has_impact = false;
  }
  v.heading += v.speed * std::sin(beta) / (v.length / 2) * dt;
  v.speed += v.acceleration * dt;
  if (v.idm.no_reverse && v.kind == VehicleKind::kHuman && v.speed < 0) v.speed = 0;
  v.lane_index = network_->closest_lane_index(v.position, v.heading);
}

bool PairSet::insert(uint64_t key) {
  if ((size_ + 1) * 2 > slots_.size()) grow();
  const size_t mask = slots_.size() - 1;
  uint64_t h = key ^ (key >> 33);  // a 64-bit mix (MurmurHash3's finaliser)
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  for (size_t i = static_cast<size_t>(h) & mask;; i = (i + 1) & mask) {
    if (slots_[i] == key) return false;
    if (slots_[i] == kEmpty) {
      slots_[i] = key;
      ++size_;
      return true;
    }
  }
}

void PairSet::clear() {
  std::fill(slots_.begin(), slots_.end(), kEmpty);
  size_ = 0;
}

void PairSet::grow() {
  std::vector<uint64_t> old(std::max<size_t>(64, slots_.size() * 2), kEmpty);
  old.swap(slots_);
  size_ = 0;
  for (const uint64_t k : old)
    if (k != kEmpty) insert(k);
}

void Road::record_crash(const Vehicle& a, int b_id) {
  const uint64_t key = (static_cast<uint64_t>(static_cast<uint32_t>(a.id)) << 32) | static_cast<uint32_t>(b_id);
  if (!crashed_pairs_.insert(key)) return;
  events_.crashes.push_back({a.id, b_id});
}

void Road::handle_collisions(int i, int j, double dt, const std::array<Vec2, 4>& corners_i,
                             const std::array<Vec2, 4>& corners_j) {
  Vehicle& self = vehicles_[i];
  const bool other_is_object = j >= vehicle_count();
  Vehicle& other = other_is_object ? objects_[j - vehicle_count()] : vehicles_[j];
  if (!(self.check_collisions || other.check_collisions)) return;
  if (!(self.collidable && other.collidable)) return;
  const auto contact =
      polygons_intersect(corners_i, corners_j, dir_[i] * (self.speed * dt), dir_[j] * (other.speed * dt));
  if (contact.will_intersect && self.solid && other.solid) {
    if (other.kind == VehicleKind::kObstacle) {
      self.impact = contact.translation;
      self.has_impact = true;
    } else {
      self.impact = contact.translation / 2;
      self.has_impact = true;
      other.impact = -contact.translation / 2;
      other.has_impact = true;
    }
    record_crash(self, other.id);  // the impact makes both crashed at the next step
  }
  if (contact.intersecting && self.solid && other.solid) {
    self.crashed = true;
    other.crashed = true;
    record_crash(self, other.id);
  }
}

void Road::step(double dt) {
  if (regulated_) {
    ++steps_;
    const int period = static_cast<int>(1 / dt / regulation_frequency_);
    if (period > 0 && steps_ % period == 0) enforce_road_rules();
  }
  for (auto& v : vehicles_) {
    if (v.kind != VehicleKind::kObstacle) step_vehicle(v, dt);
  }
  invalidate();
  // Fast spherical pre-check over all pairs i < j, with the first vehicle's speed only (as
  // highway-env), on packed arrays; the separating-axis test runs for the few close pairs.
  const int n = vehicle_count();
  const int m = entity_count();
  refresh_directions();
  broad_.resize(m);
  corners_.resize(m);
  for (int i = 0; i < m; ++i) {
    const Vehicle& v = entity(i);
    broad_[i] = {v.position.x, v.position.y, v.diagonal() / 2, v.speed * dt};
    corners_[i] = rectangle_corners(v.position, v.length, v.width, dir_[i]);
  }
  for (int i = 0; i < n; ++i) {
    const Broad a = broad_[i];
    for (int j = i + 1; j < m; ++j) {
      const Broad& b = broad_[j];
      const double reach = a.half_diagonal + b.half_diagonal + a.travel;
      const double dx = b.x - a.x, dy = b.y - a.y;
      if (reach < 0 || dx * dx + dy * dy > reach * reach) continue;
      handle_collisions(i, j, dt, corners_[i], corners_[j]);
    }
  }
}

void Road::plan_route_to(Vehicle& v, int destination) const {
  const auto path = network_->shortest_path(v.lane_index.to, destination);
  v.route.clear();
  v.route.push_back(v.lane_index);
  for (size_t k = 0; k + 1 < path.size(); ++k) v.route.push_back({path[k], path[k + 1], -1});
}

bool Road::is_conflict_possible(const Vehicle& a, double speed_a, const Vehicle& b, double speed_b) const {
  // constant-speed prediction along each route, 0.25 s steps up to 3 s
  // a vehicle without a route follows its lane (scratch routes: no allocation once warm)
  auto route_of = [](const Vehicle& v, Route* scratch) -> const Route& {
    if (!v.route.empty()) return v.route;
    scratch->assign(1, v.lane_index);
    return *scratch;
  };
  const Route& ra = route_of(a, &scratch_route_a_);
  const Route& rb = route_of(b, &scratch_route_b_);
  const double sa = network_->lane(a.lane_index).local_coordinates(a.position).s;
  const double sb = network_->lane(b.lane_index).local_coordinates(b.position).s;
  for (int k = 1; k < 12; ++k) {
    const double t = 0.25 * k;
    const auto [pa, ha] = network_->position_heading_along_route(ra, sa + speed_a * t, 0);
    const auto [pb, hb] = network_->position_heading_along_route(rb, sb + speed_b * t, 0);
    if ((pb - pa).norm() > a.length) continue;
    if (has_corner_inside(pa, 1.5 * a.length, 0.9 * a.width, ha, pb, 1.5 * b.length, 0.9 * b.width, hb) ||
        has_corner_inside(pb, 1.5 * b.length, 0.9 * b.width, hb, pa, 1.5 * a.length, 0.9 * a.width, ha)) {
      return true;
    }
  }
  return false;
}

void Road::enforce_road_rules() {
  was_yielding_.assign(vehicles_.size(), 0);
  for (size_t k = 0; k < vehicles_.size(); ++k) {
    Vehicle& v = vehicles_[k];
    was_yielding_[k] = v.is_yielding;
    if (v.is_yielding) {
      if (v.yield_timer >= 0) {  // YIELD_DURATION 0 s: released at the next check
        v.target_speed = network_->lane(v.lane_index).speed_limit;
        v.is_yielding = false;
      } else {
        ++v.yield_timer;
      }
    }
  }
  const int n = vehicle_count();
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      Vehicle& a = vehicles_[i];
      Vehicle& b = vehicles_[j];
      // with yield_until_clear a vehicle that was yielding is predicted at the speed it resumes
      // yield_until_clear: a vehicle that was yielding is predicted at the speed it resumes (its
      // lane's speed limit), not at its slowed-down speed
      auto speed = [&](int k) {
        const Vehicle& v = vehicles_[k];
        return rules_.yield_until_clear && was_yielding_[k] ? std::max(v.speed, network_->lane(v.lane_index).speed_limit)
                                                            : v.speed;
      };
      if (!is_conflict_possible(a, speed(i), b, speed(j))) continue;
      const int pa = network_->lane(a.lane_index).priority, pb = network_->lane(b.lane_index).priority;
      Vehicle* yielding;
      if (pa > pb) {
        yielding = &b;
      } else if (pa < pb) {
        yielding = &a;
      } else {  // the vehicle behind yields
        yielding = a.direction().dot(b.position - a.position) > b.direction().dot(a.position - b.position) ? &a : &b;
      }
      if (rules_.committed_keep_going) {
        Vehicle* other = yielding == &a ? &b : &a;
        if (network_->lane(yielding->lane_index).conflict_area && !network_->lane(other->lane_index).conflict_area) {
          yielding = other;
        }
      }
      if (yielding->kind == VehicleKind::kHuman) {
        yielding->target_speed = 0;
        yielding->is_yielding = true;
        yielding->yield_timer = 0;
      }
    }
  }
}

}  // namespace foresight::sim
