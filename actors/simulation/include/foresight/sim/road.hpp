// The road: the network plus every vehicle and obstacle on it, and the per-frame dynamics of
// highway-env v1.7.1 generalised to several AVs. One frame is act() (every vehicle decides, in
// list order, so later vehicles see earlier target-lane changes) then step(dt) (every vehicle
// integrates, then pairwise collision checks i < j). Vehicles are addressed by their list index;
// index -1 means "none", indices >= vehicle_count() address obstacles.
#pragma once

#include "foresight/sim/road_network.hpp"
#include "foresight/sim/vehicle.hpp"

#include <array>
#include <memory>
#include <vector>

namespace foresight::sim {

struct CrashEvent {
  int a = -1;  ///< vehicle id
  int b = -1;  ///< vehicle id, or -1 - k for obstacle k
};
struct LaneChangeEvent {
  int vehicle = -1;  ///< vehicle id
  LaneIndex from, to;
};
/// What happened since the last clear(): first contact of each colliding pair, deliberate target-lane
/// changes within a road.
struct FrameEvents {
  std::vector<CrashEvent> crashes;
  std::vector<LaneChangeEvent> lane_changes;
  void clear() {
    crashes.clear();
    lane_changes.clear();
  }
};

/// Departures from highway-env's driving rules, all off by default (highway-env's behaviour, the
/// reference scenes); the scenarios switch them on (actors/README.md, "Departures from highway-env").
struct RoadRules {
  /// An IDM/MOBIL driver leaves a road for a road with fewer lanes (a roundabout exit) only from
  /// the lane nearest to it: within `exit_lookahead` roads of the exit it changes towards that
  /// lane when the change is safe (MOBIL's safety criterion, no incentive needed), and on another
  /// lane at the exit it goes on along its road and plans its route again.
  bool exit_from_nearest_lane = false;
  int exit_lookahead = 2;
  /// Right of way: a vehicle on a conflict-area lane (Lane::conflict_area, inside a junction)
  /// never yields to one outside it; the one outside yields instead.
  bool committed_keep_going = false;
  /// Right of way: a yielding vehicle is released only when no conflict is predicted at the speed
  /// it will drive at once released (its lane's speed limit), not at its slowed-down speed.
  bool yield_until_clear = false;
};

/// A set of 64-bit keys with open addressing in one vector: O(1) insert, and clear() keeps the
/// capacity, so that the simulation's hot loop allocates nothing once warm (actors/environment/tests/test_alloc.cpp).
class PairSet {
 public:
  /// True if `key` was not in the set (it is now).
  bool insert(uint64_t key);
  void clear();

 private:
  static constexpr uint64_t kEmpty = ~0ULL;
  void grow();
  std::vector<uint64_t> slots_;
  size_t size_ = 0;
};

class Road {
 public:
  explicit Road(std::shared_ptr<const RoadNetwork> network);

  const RoadNetwork& network() const { return *network_; }
  std::shared_ptr<const RoadNetwork> network_ptr() const { return network_; }

  /// An IDM/MOBIL driver as highway-env's IDMVehicle(...): the lane is the closest one,
  /// target_speed 0 means "current speed", timer < 0 or 0 means highway-env's position-derived timer.
  Vehicle make_human(Vec2 position, double heading, double speed, double target_speed = 0.0,
                     LaneIndex target_lane = {}, double timer = 0.0) const;
  /// An AV (highway-env's MDPVehicle) tracking a speed on the `target_speeds` grid.
  Vehicle make_controlled(Vec2 position, double heading, double speed, const std::vector<double>* target_speeds,
                          double target_speed = 0.0) const;
  Vehicle make_obstacle(Vec2 position, double heading = 0.0) const;
  /// Creates a vehicle at (lane, longitudinal) with the lane's heading there.
  Vehicle make_human_on_lane(LaneIndex lane, double longitudinal, double speed) const;

  /// Removes every vehicle and object and resets ids, events and the regulation clock, keeping
  /// buffer capacity (so that a reset episode does not allocate in its first steps).
  void clear();
  int add_vehicle(Vehicle v);  ///< returns the list index; assigns the id
  void add_object(Vehicle o);
  /// Removes vehicles for which keep(v) is false, keeping order.
  template <typename Keep>
  void retain_vehicles(Keep keep) {
    size_t w = 0;
    for (size_t r = 0; r < vehicles_.size(); ++r) {
      if (keep(vehicles_[r])) {
        if (w != r) vehicles_[w] = std::move(vehicles_[r]);
        ++w;
      }
    }
    vehicles_.resize(w);
    invalidate();
  }

  int vehicle_count() const { return static_cast<int>(vehicles_.size()); }
  int entity_count() const { return static_cast<int>(vehicles_.size() + objects_.size()); }
  std::vector<Vehicle>& vehicles() { return vehicles_; }
  const std::vector<Vehicle>& vehicles() const { return vehicles_; }
  const std::vector<Vehicle>& objects() const { return objects_; }
  const Vehicle& entity(int i) const {
    return i < static_cast<int>(vehicles_.size()) ? vehicles_[i] : objects_[i - vehicles_.size()];
  }
  int index_of_id(int id) const;

  /// Applies a meta-action to AV `i` (highway-env's MDPVehicle.act(action)).
  void apply_action(int i, MetaAction action);
  void act();
  void step(double dt);

  /// Preceding and following entity of vehicle i on `lane` (highway-env's neighbour_vehicles).
  std::pair<int, int> neighbour_vehicles(int i, const LaneIndex& lane);
  /// IDM acceleration of `ego` behind `front` with the parameters of `params_of` (highway-env
  /// evaluates other vehicles with the deciding vehicle's own constants).
  double idm_acceleration(const Vehicle& params_of, int ego, int front);
  /// The same with the gap `d` [m] (centre to centre along the lanes) given.
  double idm_acceleration_at(const Vehicle& params_of, int ego, int front, double d);
  /// Nearest vehicle ahead of vehicle i on the lane after its current one (route, else the
  /// closest continuation) and its distance along the lanes, if closer than `within`.
  std::pair<int, double> leader_on_next_lane(int i, double within);
  /// Signed distance along ego's current lane from ego to other [m].
  double lane_distance(int ego, int other);
  bool on_road(int i) const;

  /// Plans a route to `destination` (highway-env's plan_route_to).
  void plan_route_to(Vehicle& v, int destination) const;

  /// Intersection right-of-way (highway-env's RegulatedRoad), enforced `frequency` times a second.
  void set_regulated(bool on, int frequency = 2) {
    regulated_ = on;
    regulation_frequency_ = frequency;
  }

  void set_rules(const RoadRules& rules) { rules_ = rules; }
  const RoadRules& rules() const { return rules_; }
  /// With RoadRules::exit_from_nearest_lane: the lane id of v's current road from which its route
  /// leaves for a road with fewer lanes within `lookahead` roads, or -1 if none.
  int exit_lane(const Vehicle& v, int lookahead) const;

  FrameEvents& events() { return events_; }
  /// Drop cached lane coordinates and directions after moving or turning vehicles from outside
  /// act()/step().
  void invalidate() { ++epoch_; }

 private:
  struct Coord {
    double s, r;
    bool on;  // on_lane with a 1 m margin (the neighbour rule)
  };
  const Coord* lane_coords(int flat_lane);
  void act_human(int i);
  void act_controlled(int i);
  void follow_road(Vehicle& v);
  double steering_control(const Vehicle& v, const LaneIndex& target) const;
  void change_lane_policy(int i);
  bool mobil(int i, const LaneIndex& lane);
  bool keep_to_exit_lane(int i);
  void skip_exit_if_on_wrong_lane(Vehicle& v, LaneIndex* next, int destination) const;
  double desired_gap(const Vehicle& params_of, int ego, int front) const;
  void set_target_lane(Vehicle& v, const LaneIndex& lane);
  void step_vehicle(Vehicle& v, double dt);
  void handle_collisions(int i, int j, double dt, const std::array<Vec2, 4>& corners_i,
                         const std::array<Vec2, 4>& corners_j);
  void enforce_road_rules();
  bool is_conflict_possible(const Vehicle& a, double speed_a, const Vehicle& b, double speed_b) const;
  void record_crash(const Vehicle& a, int b_id);

  std::shared_ptr<const RoadNetwork> network_;
  std::vector<Vehicle> vehicles_;
  std::vector<Vehicle> objects_;
  int next_id_ = 0;

  // lane-coordinate cache: positions do not change during act(), so each lane's (s, r) of every
  // entity is computed at most once per frame
  uint64_t epoch_ = 1;
  std::vector<uint64_t> cache_epoch_;
  std::vector<Coord> cache_;
  int cache_stride_ = 0;

  RoadRules rules_;
  bool regulated_ = false;
  int regulation_frequency_ = 2;
  long steps_ = 0;

  /// Per-entity direction (cos, sin of heading), refreshed whenever headings may have changed:
  /// headings are constant during act(), and IDM/MOBIL evaluate them many times per vehicle.
  void refresh_directions();
  std::vector<Vec2> dir_;
  uint64_t dir_epoch_ = 0;

  struct Broad {
    double x, y, half_diagonal, travel;
  };
  std::vector<Broad> broad_;  // collision pre-check scratch, reused every frame
  std::vector<std::array<Vec2, 4>> corners_;

  FrameEvents events_;
  PairSet crashed_pairs_;  ///< (id, other id) already recorded: O(1) per contact (a list was O(n^4) per frame for n co-located vehicles)
  std::vector<char> was_yielding_;  // enforce_road_rules scratch
  mutable Route scratch_route_a_, scratch_route_b_;  // is_conflict_possible for vehicles without a route
};

/// MDPVehicle's speed_to_index: nearest grid index of `speed` (grid assumed uniform).
int speed_to_index(const std::vector<double>& grid, double speed);

}  // namespace foresight::sim
