// The five scenarios: where vehicles spawn, missions, determinism, independent AVs.
#include "foresight/common/config.hpp"
#include "foresight/sim/scenario.hpp"

#include <gtest/gtest.h>

#include <map>

#include <vector>

using namespace foresight;
using namespace foresight::sim;

namespace {

Simulation make(ScenarioKind kind) { return Simulation(default_scenario_config(kind)); }

void run_idle(Simulation& sim) {
  std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
  while (!sim.done()) sim.step(idle.data());
}

class EveryScenario : public ::testing::TestWithParam<ScenarioKind> {};

}  // namespace

TEST_P(EveryScenario, vehiclesSpawnOnTheRoadApartFromEachOther) {
  Simulation sim = make(GetParam());
  for (uint64_t seed = 0; seed < 5; ++seed) {
    sim.reset(seed);
    const Road& road = sim.road();
    EXPECT_EQ(sim.av_count(), sim.config().n_avs);
    ASSERT_GT(road.vehicle_count(), sim.av_count());
    for (int i = 0; i < road.vehicle_count(); ++i) {
      const Vehicle& v = road.vehicles()[i];
      EXPECT_TRUE(road.on_road(i)) << sim.config().name << " seed " << seed << " vehicle " << v.id;
      EXPECT_FALSE(v.crashed);
      for (int j = i + 1; j < road.vehicle_count(); ++j) {
        const Vehicle& o = road.vehicles()[j];
        const auto contact = polygons_intersect(rectangle_corners(v.position, v.length, v.width, v.heading),
                                                rectangle_corners(o.position, o.length, o.width, o.heading), {}, {});
        EXPECT_FALSE(contact.intersecting)
            << sim.config().name << " seed " << seed << ": vehicles " << v.id << " and " << road.vehicles()[j].id;
      }
    }
    for (int k = 0; k < sim.av_count(); ++k) {
      EXPECT_EQ(road.vehicles()[sim.av_index(k)].kind, VehicleKind::kControlled);
    }
  }
}

TEST_P(EveryScenario, sameSeedGivesTheSameEpisode) {
  Simulation a = make(GetParam()), b = make(GetParam());
  a.reset(11);
  b.reset(11);
  run_idle(a);
  run_idle(b);
  ASSERT_EQ(a.road().vehicle_count(), b.road().vehicle_count());
  for (int i = 0; i < a.road().vehicle_count(); ++i) {
    EXPECT_EQ(a.road().vehicles()[i].position.x, b.road().vehicles()[i].position.x);
    EXPECT_EQ(a.road().vehicles()[i].position.y, b.road().vehicles()[i].position.y);
    EXPECT_EQ(a.road().vehicles()[i].crashed, b.road().vehicles()[i].crashed);
  }
  // and another seed gives another episode
  Simulation c = make(GetParam());
  c.reset(12);
  bool differs = c.road().vehicle_count() != a.road().vehicle_count();
  run_idle(c);
  for (int i = 0; !differs && i < c.road().vehicle_count(); ++i) {
    differs = c.road().vehicles()[i].position.x != a.road().vehicles()[i].position.x;
  }
  EXPECT_TRUE(differs);
}

TEST_P(EveryScenario, episodeLastsTheConfiguredDuration) {
  Simulation sim = make(GetParam());
  run_idle(sim);
  EXPECT_EQ(sim.steps(), static_cast<int>(sim.config().duration * sim.config().policy_frequency + 0.5));
  // AVs moved forward
  for (int k = 0; k < sim.av_count(); ++k) {
    const int i = sim.av_index(k);
    ASSERT_GE(i, 0);
    EXPECT_GT(sim.road().vehicles()[i].distance_travelled, 20.0) << sim.config().name << " AV " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Scenarios, EveryScenario,
                         ::testing::Values(ScenarioKind::kHighway, ScenarioKind::kMerge, ScenarioKind::kExit,
                                           ScenarioKind::kIntersection, ScenarioKind::kRoundabout),
                         [](const ::testing::TestParamInfo<ScenarioKind>& p) { return scenario_names()[static_cast<int>(p.param)]; });

// "Left alone": one idle AV and no other HV, so that nothing but the road stands in the way.
// (With the default traffic, idle AVs track their target speed without looking ahead, as
// highway-env's MDPVehicle does, and rear-end slower HVs: that is for the policy to learn.)
class MissionScenario : public ::testing::TestWithParam<ScenarioKind> {};

TEST_P(MissionScenario, missionVehicleReachesItsGoalWhenLeftAlone) {
  auto cfg = default_scenario_config(GetParam());
  cfg.n_avs = 1;
  cfg.n_hvs = 0;
  Simulation sim(cfg);
  for (int seed = 0; seed < 5; ++seed) {
    sim.reset(seed);
    ASSERT_GE(sim.mission_id(), 0);
    EXPECT_FALSE(sim.mission_done());
    run_idle(sim);
    EXPECT_TRUE(sim.mission_done()) << cfg.name << " seed " << seed;
    EXPECT_FALSE(sim.any_crash()) << cfg.name << " seed " << seed;
  }
}

INSTANTIATE_TEST_SUITE_P(Scenarios, MissionScenario, ::testing::Values(ScenarioKind::kMerge, ScenarioKind::kExit),
                         [](const ::testing::TestParamInfo<ScenarioKind>& p) {
                           return scenario_names()[static_cast<int>(p.param)];
                         });

TEST(Scenarios, exitingVehicleExitsAmongDefaultTraffic) {
  // The exiting HV changes lanes with MOBIL's route rule; HVs keep their lanes (highway-env).
  Simulation sim = make(ScenarioKind::kExit);
  int success = 0;
  const int episodes = 10;
  for (int seed = 0; seed < episodes; ++seed) {
    sim.reset(seed);
    run_idle(sim);
    success += sim.mission_done();
  }
  EXPECT_GE(success, 7) << "exiting vehicle exited in " << success << "/" << episodes << " episodes";
}

TEST(Scenarios, intersectionAvsCrossWhenAlone) {
  auto cfg = default_scenario_config(ScenarioKind::kIntersection);
  cfg.spawn_probability = 0;
  cfg.initial_vehicles = 0;
  Simulation sim(cfg);
  sim.reset(3);
  run_idle(sim);
  // with the challenger as the only HV, both AVs drive through the intersection
  for (int k = 0; k < sim.av_count(); ++k) {
    const Vehicle& v = sim.road().vehicles()[sim.av_index(k)];
    if (!v.crashed) {
      EXPECT_TRUE(sim.reached_goal(v)) << "AV " << k;
    }
  }
}

TEST(Scenarios, severalAvsActIndependently) {
  auto cfg = default_scenario_config(ScenarioKind::kHighway);
  cfg.n_hvs = 0;  // keep the AVs alone so that only the actions matter
  Simulation sim(cfg);
  sim.reset(5);
  const int n = sim.av_count();
  ASSERT_EQ(n, 6);
  std::vector<double> target_speed(n);
  std::vector<LaneIndex> lane(n);
  for (int k = 0; k < n; ++k) {
    target_speed[k] = sim.road().vehicles()[sim.av_index(k)].target_speed;
    lane[k] = sim.road().vehicles()[sim.av_index(k)].target_lane_index;
  }
  std::vector<MetaAction> actions(n, MetaAction::kIdle);
  const int lane_changer = lane[0].id > 0 ? 0 : 1;
  actions[lane_changer] = lane[lane_changer].id > 0 ? MetaAction::kLaneLeft : MetaAction::kLaneRight;
  actions[2] = MetaAction::kFaster;
  actions[3] = MetaAction::kSlower;
  sim.step(actions.data());
  for (int k = 0; k < n; ++k) {
    const Vehicle& v = sim.road().vehicles()[sim.av_index(k)];
    if (k == lane_changer) {
      EXPECT_NE(v.target_lane_index.id, lane[k].id);
    } else {
      EXPECT_EQ(v.target_lane_index.id, lane[k].id) << "AV " << k;
    }
    if (k == 2) {
      EXPECT_GT(v.target_speed, target_speed[k]);
    } else if (k == 3) {
      EXPECT_LT(v.target_speed, target_speed[k]);
    } else {
      EXPECT_EQ(v.target_speed, target_speed[k]) << "AV " << k;
    }
  }
}

TEST(Scenarios, mixedBehaviourSamplesAllThreePresets) {
  auto cfg = default_scenario_config(ScenarioKind::kHighway);
  cfg.n_hvs = 60;
  Simulation sim(cfg);
  int count[4] = {0, 0, 0, 0};
  for (const auto& v : sim.road().vehicles()) {
    if (v.kind == VehicleKind::kHuman) ++count[static_cast<int>(v.behaviour)];
  }
  EXPECT_EQ(count[0], 0);
  EXPECT_GT(count[1], 5);
  EXPECT_GT(count[2], 5);
  EXPECT_GT(count[3], 5);
}

TEST(Behaviour, presetsMatchThePaperTable) {
  IdmParams idm;
  MobilParams mobil;
  behaviour_params(Behaviour::kAggressive, &idm, &mobil);
  EXPECT_EQ(mobil.politeness, 0);
  EXPECT_EQ(mobil.max_braking_imposed, 12);
  EXPECT_EQ(idm.time_wanted, 0.5);
  EXPECT_EQ(idm.distance_wanted, 1 + 5.0);  // bumper to bumper + one vehicle length
  EXPECT_EQ(idm.comfort_acc_max, 7);
  EXPECT_EQ(idm.comfort_acc_min, -12);
  behaviour_params(Behaviour::kConservative, &idm, &mobil);
  EXPECT_EQ(mobil.politeness, 1);
  EXPECT_EQ(mobil.min_acc_gain, 0.4);
  EXPECT_EQ(idm.time_wanted, 3);
  EXPECT_EQ(idm.distance_wanted, 6 + 5.0);
}

TEST(Scenarios, idmDeparturesFromHighwayEnvAreConfigKeysAndReachEveryIdmDriver) {
  auto cfg = default_scenario_config(ScenarioKind::kMerge);
  EXPECT_EQ(cfg.downstream_length, 1000);
  EXPECT_TRUE(default_scenario_config(ScenarioKind::kRoundabout).right_of_way);
  cfg.av_driver = "idm";
  Simulation sim(cfg);
  for (const auto& v : sim.road().vehicles()) {
    EXPECT_EQ(v.kind, VehicleKind::kHuman);  // the AVs too, as conservative IDM drivers
    EXPECT_EQ(v.idm.brake_max, 9);
    EXPECT_TRUE(v.idm.no_reverse);
    EXPECT_TRUE(v.idm.look_past_lane_end);
  }
  nlohmann::json j = {{"idm_brake_limit", 6}, {"idm_no_reverse", false}, {"downstream_length", 150}};
  const auto old = read_scenario_config(ScenarioKind::kMerge, ConfigSection(&j, "test"));
  EXPECT_EQ(old.idm_brake_limit, 6);
  EXPECT_FALSE(old.idm_no_reverse);
  EXPECT_TRUE(old.idm_look_past_lane_end);
  EXPECT_EQ(old.downstream_length, 150);
  // the model's own defaults stay highway-env's (the reference scenes use them)
  const IdmParams plain;
  EXPECT_EQ(plain.brake_max, 6);
  EXPECT_FALSE(plain.no_reverse);
  EXPECT_FALSE(plain.look_past_lane_end);
}

TEST(Scenarios, rightOfWayDeparturesAreScenarioKeysAndOffOnAPlainRoad) {
  const auto rb = default_scenario_config(ScenarioKind::kRoundabout);
  EXPECT_TRUE(rb.exit_from_outer_lane);
  EXPECT_EQ(rb.exit_lookahead, 2);
  EXPECT_FALSE(rb.yield_until_clear);
  const auto is = default_scenario_config(ScenarioKind::kIntersection);
  EXPECT_TRUE(is.committed_keep_going);
  EXPECT_FALSE(is.yield_until_clear);
  nlohmann::json j = {{"exit_from_outer_lane", false}, {"exit_lookahead", 3}, {"yield_until_clear", true}};
  const auto c = read_scenario_config(ScenarioKind::kRoundabout, ConfigSection(&j, "test"));
  EXPECT_FALSE(c.exit_from_outer_lane);
  EXPECT_EQ(c.exit_lookahead, 3);
  EXPECT_TRUE(c.yield_until_clear);
  Simulation sim(rb);
  EXPECT_TRUE(sim.road().rules().exit_from_nearest_lane);
  Simulation sim_is(is);
  EXPECT_TRUE(sim_is.road().rules().committed_keep_going);
  // the reference scenes' Road keeps highway-env's rules
  const RoadRules plain;
  EXPECT_FALSE(plain.exit_from_nearest_lane || plain.committed_keep_going || plain.yield_until_clear);
}

TEST(Scenarios, roundaboutCarsLeaveTheRingFromTheOuterLaneOnly) {
  auto cfg = default_scenario_config(ScenarioKind::kRoundabout);
  cfg.av_driver = "idm";
  Simulation sim(cfg);
  const RoadNetwork& net = sim.road().network();
  int exits = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    sim.reset(seed);
    std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
    std::map<int, LaneIndex> last;
    while (!sim.done()) {
      sim.step(idle.data());
      for (const auto& v : sim.road().vehicles()) {
        auto it = last.find(v.id);
        if (it != last.end() && net.lanes_on_road(it->second.from, it->second.to) == 2 &&
            net.lanes_on_road(v.lane_index.from, v.lane_index.to) == 1 && net.node_name(v.lane_index.to).size() == 3) {
          ++exits;
          EXPECT_EQ(it->second.id, 1) << "vehicle " << v.id << " left the ring from the inner lane";
        }
        last[v.id] = v.lane_index;
      }
    }
  }
  EXPECT_GT(exits, 5);
}

TEST(Scenarios, mergeHumanDriversDoNotCrashAmongThemselvesBehindCarefulAvs) {
  for (const char* behaviour : {"mixed", "aggressive"}) {
    auto cfg = default_scenario_config(ScenarioKind::kMerge);
    cfg.behaviour = behaviour;
    cfg.av_driver = "idm";
    Simulation sim(cfg);
    for (uint64_t seed = 1000; seed < 1020; ++seed) {
      sim.reset(seed);
      std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
      while (!sim.done()) {
        for (const auto& c : sim.step(idle.data()).frames.crashes) {
          bool av = false;
          for (int k = 0; k < sim.av_count(); ++k) av |= sim.av_id(k) == c.a || sim.av_id(k) == c.b;
          EXPECT_TRUE(av) << behaviour << " seed " << seed << ": HVs " << c.a << " and " << c.b << " crashed";
        }
      }
    }
  }
}
