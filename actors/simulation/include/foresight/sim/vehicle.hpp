// Vehicles and road objects as plain data. Behaviour (IDM/MOBIL for human drivers, meta-action
// controllers for AVs) lives in Road, which owns every vehicle; this header only holds state and
// the per-vehicle parameters, with units and highway-env v1.7.1 defaults.
#pragma once

#include "foresight/sim/road_network.hpp"

#include <vector>

namespace foresight::sim {

enum class VehicleKind {
  kHuman,       ///< IDMVehicle: IDM longitudinal + MOBIL lateral
  kControlled,  ///< MDPVehicle: an AV driven by meta-actions
  kObstacle,    ///< static road object
};

enum class MetaAction { kLaneLeft = 0, kIdle = 1, kLaneRight = 2, kFaster = 3, kSlower = 4 };
constexpr int kActionCount = 5;
const char* action_name(MetaAction a);

/// IDM parameters (highway-env form, every distance centre to centre).
struct IdmParams {
  double comfort_acc_max = 3.0;    ///< a_max [m/s^2]
  double comfort_acc_min = -5.0;   ///< -b, comfortable deceleration [m/s^2] (negative)
  double distance_wanted = 10.0;   ///< d0, jam distance centre to centre [m] (5 m + vehicle length)
  double time_wanted = 1.5;        ///< T [s]
  double delta = 4.0;              ///< velocity exponent
  double acc_max = 6.0;            ///< command clip [m/s^2]
  // Departures from highway-env (its values are the defaults; the scenarios set them, see
  // actors/README.md):
  double brake_max = 6.0;          ///< lower command clip |a| [m/s^2] (highway-env: acc_max)
  bool no_reverse = false;         ///< speed stays >= 0 (highway-env lets IDM reverse)
  bool look_past_lane_end = false; ///< the leader may be on the next lane of the route
};

/// MOBIL parameters.
struct MobilParams {
  double politeness = 0.0;             ///< p in [0, 1]
  double min_acc_gain = 0.2;           ///< Delta a_th [m/s^2]
  double max_braking_imposed = 2.0;    ///< b_safe [m/s^2]
  double lane_change_delay = 1.0;      ///< decision period [s]
};

enum class Behaviour { kDefault, kAggressive, kModerate, kConservative };
const char* behaviour_name(Behaviour b);
/// The paper's presets (Table "Computed parameters"); kDefault is highway-env's constants.
void behaviour_params(Behaviour b, IdmParams* idm, MobilParams* mobil);

struct Vehicle {
  static constexpr double kMaxSpeed = 40.0;   // [m/s]
  static constexpr double kMinSpeed = -40.0;  // [m/s]

  VehicleKind kind = VehicleKind::kHuman;
  int id = 0;  ///< stable id within an episode (list position can change when vehicles leave)
  double length = 5.0, width = 2.0;  // [m]; obstacles are 2 x 2

  Vec2 position;         // [m]
  double heading = 0.0;  // [rad]
  double speed = 0.0;    // [m/s]
  LaneIndex lane_index;
  LaneIndex target_lane_index;
  double target_speed = 0.0;  // [m/s]
  Route route;

  double steering = 0.0;      ///< command [rad], integrated by step
  double acceleration = 0.0;  ///< command [m/s^2]
  bool crashed = false;
  bool has_impact = false;
  Vec2 impact;
  bool collidable = true, solid = true, check_collisions = true;

  // human drivers
  Behaviour behaviour = Behaviour::kDefault;
  IdmParams idm;
  MobilParams mobil;
  double timer = 0.0;  // [s]
  bool enable_lane_change = true;
  bool is_yielding = false;  // intersection right-of-way
  int yield_timer = 0;

  // AVs
  const std::vector<double>* target_speeds = nullptr;
  int speed_index = 0;

  // bookkeeping for events and metrics
  double distance_travelled = 0.0;  // [m]
  bool is_mission = false;

  double diagonal() const { return std::sqrt(length * length + width * width); }
  Vec2 direction() const { return {std::cos(heading), std::sin(heading)}; }
  Vec2 velocity() const { return direction() * speed; }
  bool is_vehicle() const { return kind != VehicleKind::kObstacle; }
};

}  // namespace foresight::sim
