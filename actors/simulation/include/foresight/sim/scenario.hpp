// The paper's five scenarios (highway, merge, exit, intersection, roundabout) with several AVs
// among IDM/MOBIL human drivers, and the policy-step loop over them. Geometry follows
// highway-env v1.7.1's environments; every count, speed and distance is a ScenarioConfig entry
// read from JSON with its default and allowed range (see actors/README.md).
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"
#include "foresight/sim/road.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace foresight::sim {

enum class ScenarioKind { kHighway, kMerge, kExit, kIntersection, kRoundabout };
const std::vector<std::string>& scenario_names();
/// The human drivers' behaviours a scenario section may name ("behaviour"), "default" first.
const std::vector<std::string>& behaviour_names();
ScenarioKind scenario_kind(const std::string& name);  ///< throws std::invalid_argument

struct ScenarioConfig {
  ScenarioKind kind = ScenarioKind::kHighway;
  std::string name = "highway";
  double duration = 18.0;          ///< episode length [s]
  int policy_frequency = 1;        ///< decisions per second [Hz]
  int simulation_frequency = 15;   ///< frames per second [Hz]
  int n_avs = 6;
  int n_hvs = 14;
  std::string behaviour = "mixed"; ///< default | aggressive | moderate | conservative | mixed
  bool randomize_delta = true;     ///< IDM exponent uniform in [3.5, 4.5] per HV (highway-env)
  std::vector<double> av_target_speeds{20, 25, 30};  ///< FASTER/SLOWER grid [m/s]
  double av_speed = 25.0;          ///< initial AV speed [m/s]
  /// mdp: AVs follow meta-actions (highway-env's MDPVehicle); idm: every AV is an IDM/MOBIL
  /// driver of the conservative preset that ignores the actions (a careful reference policy)
  std::string av_driver = "mdp";
  // IDM departures from highway-env for every IDM/MOBIL driver of a scenario (HVs and idm AVs);
  // highway-env's values are 6, false, false (the reference scenes use those).
  double idm_brake_limit = 9.0;     ///< lower clip of the IDM command [m/s^2] (highway-env 6)
  bool idm_no_reverse = true;       ///< IDM drivers stop at speed 0 instead of reversing
  bool idm_look_past_lane_end = true;  ///< IDM also follows a leader on the next lane of the route
  // straight roads (highway, merge, exit)
  int lanes = 4;                   ///< highway lanes; merge/exit main lanes
  double speed_limit = 30.0;       ///< [m/s]
  double road_length = 10000.0;    ///< [m]
  double ego_spacing = 2.0;        ///< highway: AV spacing ratio of create_random
  double vehicles_density = 1.0;   ///< highway: HV density ratio
  double approach_length = 0.0;   ///< merge: main road length before x = 0 [m]
  double downstream_length = 150.0;  ///< merge: main road length after the merge lane (highway-env 150) [m]
  double front_x = 200.0;          ///< merge/exit: x of the leading vehicle [m]
  double gap_min = 20.0, gap_max = 30.0;  ///< merge/exit: gap between consecutive vehicles [m]
  double hv_speed_min = 22.0, hv_speed_max = 27.0;  ///< merge: HV initial speed range [m/s]
  bool hv_lane_change = true;      ///< exit: other HVs change lanes (highway-env: false)
  double mission_position = 110.0; ///< merge: on the ramp; exit: x of the exiting HV [m]
  double mission_speed = 20.0;     ///< [m/s]
  double mission_target_speed = 30.0;  ///< [m/s]
  // intersection
  double spawn_probability = 0.6;  ///< per policy step
  /// a vehicle inside the junction never yields to one outside it (highway-env: the rule may stop
  /// it in the middle of the junction)
  bool committed_keep_going = false;
  /// intersection and roundabout right of way: a yielding vehicle waits until no conflict is
  /// predicted at the speed it resumes (highway-env: at its slowed-down speed)
  bool yield_until_clear = false;
  // roundabout
  bool right_of_way = false;       ///< roundabout: entering HVs yield to the ring (highway-env: no rule)
  /// roundabout: IDM/MOBIL drivers leave the ring only from the outer lane, changing to it in the
  /// last `exit_lookahead` arcs before their exit, else they go round once more (highway-env: from
  /// either lane, across the outer one)
  bool exit_from_outer_lane = false;
  int exit_lookahead = 2;          ///< ring arcs [1, 8]
  int initial_vehicles = 10;       ///< spawn attempts before the episode
};

/// Defaults of one scenario (the table in actors/README.md).
ScenarioConfig default_scenario_config(ScenarioKind kind);
/// Reads a scenario section over the defaults; unknown keys and bad values are ConfigErrors.
ScenarioConfig read_scenario_config(ScenarioKind kind, ConfigSection section);

/// What one policy step produced.
struct PolicyStepEvents {
  FrameEvents frames;           ///< crashes and lane changes of all its frames
  std::vector<int> offroad;     ///< ids of vehicles off their lane after the step
  bool mission_success = false; ///< the mission vehicle reached its goal during this step
};

class Simulation {
 public:
  explicit Simulation(ScenarioConfig config);

  void reset(uint64_t seed);
  /// One policy step: actions[k] for AV k (size av_count()), applied on the first frame.
  const PolicyStepEvents& step(const MetaAction* actions);

  const ScenarioConfig& config() const { return config_; }
  const Road& road() const { return *road_; }
  Road& road() { return *road_; }
  int av_count() const { return static_cast<int>(av_ids_.size()); }
  int av_id(int k) const { return av_ids_[k]; }
  int av_index(int k) const { return road_->index_of_id(av_ids_[k]); }
  int mission_id() const { return mission_id_; }  ///< -1 if the scenario has none
  bool mission_done() const { return mission_done_; }
  double time() const { return time_; }          ///< [s]
  int steps() const { return steps_; }
  bool done() const { return time_ >= config_.duration - 1e-9; }
  bool any_crash() const;
  /// Whether vehicle `id` is at its goal (merged / exited / through the intersection).
  bool reached_goal(const Vehicle& v) const;
  /// Called after every simulation frame (for videos); empty by default.
  void set_frame_callback(std::function<void(const Road&)> callback) { on_frame_ = std::move(callback); }

 private:
  void build();
  // build()'s parts, one per scenario kind (merge and exit share one)
  void build_highway();
  void build_merge_or_exit();
  void build_intersection();
  void build_roundabout();
  void add_av(Vehicle v);
  void spawn_intersection_vehicle(double longitudinal, double position_deviation, double speed_deviation,
                                  double probability, bool go_straight);
  void clear_intersection_vehicles();
  Vehicle make_hv(Vehicle v);
  /// The AV as built (an MDP vehicle), or with av_driver "idm" the same vehicle as a
  /// conservative IDM/MOBIL driver keeping its route and target speed.
  Vehicle make_av(Vehicle v) const;
  bool is_av(int id) const;
  void apply_idm_departures(IdmParams* idm) const;

  ScenarioConfig config_;
  std::shared_ptr<RoadNetwork> network_;
  std::unique_ptr<Road> road_;
  RandomStream rng_;
  std::vector<int> av_ids_;
  int mission_id_ = -1;
  bool mission_done_ = false;
  double time_ = 0.0;
  int steps_ = 0;
  PolicyStepEvents events_;
  std::function<void(const Road&)> on_frame_;
};

}  // namespace foresight::sim
