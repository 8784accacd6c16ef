// The safety prioritizer's core (paper Algorithms 2 and 3): the ego rollout against the real
// simulation, the TTC of oriented boxes, the look-ahead, the safe_score and the action selection,
// the config reader, and the crash rate of highway episodes with and without the prioritizer.
// The replaced operator new/delete below pair malloc with free; GCC 12 flags the pairing in
// inlined standard-library code as mismatched.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include "foresight/predictor/look_ahead.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/safety/prioritizer.hpp"
#include "foresight/safety/ttc.hpp"
#include "foresight/sim/rollout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>

// Counts operator new, to check that the per-action path does not allocate once warm.
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace foresight;
using namespace foresight::safety;
using sim::MetaAction;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Scenes: a highway environment whose vehicles are then placed by hand (after reset a vehicle
// has one track sample, so every look-ahead moves it at constant speed from the placed state).

env::EnvConfig scene_config(int n_avs, int n_hvs) {
  env::EnvConfig c = env::default_env_config(sim::ScenarioKind::kHighway);
  c.scenario.n_avs = n_avs;
  c.scenario.n_hvs = n_hvs;
  return c;
}

/// Puts vehicle `role` (0: agent 0's AV, r >= 1: the r-th other vehicle in list order) at
/// longitudinal `x` [m] on lane `lane` with `speed` [m/s] (target speed the same, so that an AV at
/// a grid speed holds it exactly).
void place(env::MultiAgentEnv& e, int role, double x, int lane, double speed) {
  sim::Road& road = const_cast<sim::Simulation&>(e.simulation()).road();  // the env itself is not const
  const int ego = e.simulation().av_index(0);
  int index = ego;
  for (int i = 0, r = 0; role > 0 && i < road.vehicle_count(); ++i) {
    if (i != ego && ++r == role) index = i;
  }
  ASSERT_TRUE(role == 0 || index != ego) << "no vehicle " << role;
  sim::Vehicle& v = road.vehicles()[static_cast<size_t>(index)];
  sim::LaneIndex li{road.vehicles()[0].lane_index.from, road.vehicles()[0].lane_index.to, lane};
  const sim::Lane& l = road.network().lane(li);
  v.position = l.position(x, 0);
  v.heading = l.heading_at(x);
  v.speed = speed;
  v.lane_index = v.target_lane_index = li;
  v.target_speed = speed;
  if (v.kind == sim::VehicleKind::kControlled) {
    v.speed_index = sim::speed_to_index(*v.target_speeds, speed);
    v.target_speed = (*v.target_speeds)[static_cast<size_t>(v.speed_index)];
  }
  road.invalidate();
}

/// Every vehicle of a small scene must be in the ego's K rows for the scene to mean anything.
void expect_all_perceived(const env::MultiAgentEnv& e, int agent) {
  const int* ids = e.k_row_ids(agent);
  int rows = 0;
  for (int r = 1; r < e.config().observation.k_rows(); ++r) rows += ids[r] >= 0;
  ASSERT_EQ(rows, e.simulation().road().vehicle_count() - 1);
}

SafetyConfig cs_config() {
  SafetyConfig c;
  c.enabled = true;
  c.look_ahead = "cs";
  return c;
}

// ---------------------------------------------------------------------------------------------
// Ego rollout

sim::ScenarioConfig lone_av_config() {
  sim::ScenarioConfig c = sim::default_scenario_config(sim::ScenarioKind::kHighway);
  c.n_avs = 1;
  c.n_hvs = 0;
  return c;
}

/// Rolls the lone AV out under `action`, then steps the real simulation with `action` and IDLE
/// afterwards, and compares the poses at every policy step.
void expect_rollout_matches_simulation(MetaAction action, double speed, int lane) {
  sim::Simulation s(lone_av_config());
  s.reset(3);
  sim::Road& road = s.road();
  ASSERT_EQ(road.vehicle_count(), 1);
  sim::Vehicle& v = road.vehicles()[0];
  sim::LaneIndex li = v.lane_index;
  li.id = lane;
  v.position = road.network().lane(li).position(v.position.x, 0.3);  // slightly off centre
  v.lane_index = v.target_lane_index = li;
  v.speed = speed;
  road.invalidate();

  sim::EgoRollout rollout = sim::EgoRollout::for_scenario(s.config(), 4);
  EXPECT_EQ(rollout.frames_per_step(), 15);
  const std::vector<sim::RolloutPose> poses = rollout.run(road, 0, action);
  ASSERT_EQ(poses.size(), 4u);
  for (int m = 0; m < 4; ++m) {
    const MetaAction a = m == 0 ? action : MetaAction::kIdle;
    s.step(&a);
    const sim::Vehicle& real = s.road().vehicles()[0];
    EXPECT_NEAR(poses[m].x, real.position.x, 1e-9) << action_name(action) << " step " << m + 1;
    EXPECT_NEAR(poses[m].y, real.position.y, 1e-9) << action_name(action) << " step " << m + 1;
    EXPECT_NEAR(poses[m].v, real.speed, 1e-9) << action_name(action) << " step " << m + 1;
    EXPECT_NEAR(poses[m].psi, real.heading, 1e-9) << action_name(action) << " step " << m + 1;
    EXPECT_EQ(poses[m].length, real.length);
    EXPECT_EQ(poses[m].width, real.width);
  }
}

TEST(EgoRollout, idleOnAStraightLaneMatchesTheSimulation) {
  expect_rollout_matches_simulation(MetaAction::kIdle, 22.0, 1);
}
TEST(EgoRollout, everyActionMatchesTheSimulationWithoutOtherVehicles) {
  for (MetaAction a : {MetaAction::kLaneLeft, MetaAction::kLaneRight, MetaAction::kFaster, MetaAction::kSlower}) {
    expect_rollout_matches_simulation(a, 26.0, 2);
  }
}

TEST(EgoRollout, laneLeftMovesTheEgoToTheNextLane) {
  sim::Simulation s(lone_av_config());
  s.reset(3);
  sim::Road& road = s.road();
  sim::Vehicle& v = road.vehicles()[0];
  sim::LaneIndex li = v.lane_index;
  li.id = 2;
  v.position = road.network().lane(li).position(v.position.x, 0);
  v.heading = 0;
  v.lane_index = v.target_lane_index = li;
  road.invalidate();
  sim::EgoRollout rollout = sim::EgoRollout::for_scenario(s.config(), 4);
  const auto& poses = rollout.run(road, 0, MetaAction::kLaneLeft);
  const sim::LaneIndex end = road.network().closest_lane_index({poses.back().x, poses.back().y}, poses.back().psi);
  EXPECT_EQ(end.id, 1);
  const sim::Lane& target = road.network().lane(end);
  EXPECT_LT(std::abs(target.local_coordinates({poses.back().x, poses.back().y}).r), 0.3);
  EXPECT_LT(poses.front().y, v.position.y - 1.0) << "half way after one policy step";
  // the scratch road is reused: IDLE again gives the same poses as a fresh rollout
  const std::vector<sim::RolloutPose> idle = rollout.run(road, 0, MetaAction::kIdle);
  sim::EgoRollout fresh = sim::EgoRollout::for_scenario(s.config(), 4);
  const auto& idle2 = fresh.run(road, 0, MetaAction::kIdle);
  for (int m = 0; m < 4; ++m) {
    EXPECT_EQ(idle[m].x, idle2[m].x);
    EXPECT_EQ(idle[m].y, idle2[m].y);
  }
  EXPECT_NEAR(idle.back().y, v.position.y, 1e-9);
}

TEST(EgoRollout, samplesWithinAStepEndOnTheStepsPoses) {
  sim::Simulation s(lone_av_config());
  s.reset(3);
  sim::EgoRollout one = sim::EgoRollout::for_scenario(s.config(), 4, 1);
  sim::EgoRollout five = sim::EgoRollout::for_scenario(s.config(), 4, 5);
  const std::vector<sim::RolloutPose> a = one.run(s.road(), 0, MetaAction::kFaster);
  const std::vector<sim::RolloutPose> b = five.run(s.road(), 0, MetaAction::kFaster);
  ASSERT_EQ(b.size(), 20u);
  for (int m = 0; m < 4; ++m) {
    EXPECT_EQ(b[5 * m + 4].x, a[m].x);
    EXPECT_EQ(b[5 * m + 4].v, a[m].v);
  }
  for (size_t j = 1; j < b.size(); ++j) EXPECT_GT(b[j].x, b[j - 1].x);
  EXPECT_THROW(sim::EgoRollout(4, 15, 1.0 / 15, 4), std::invalid_argument);
}

TEST(EgoRollout, rejectsBadArguments) {
  EXPECT_THROW(sim::EgoRollout(0, 15, 1.0 / 15), std::invalid_argument);
  EXPECT_THROW(sim::EgoRollout(4, 0, 1.0 / 15), std::invalid_argument);
  EXPECT_THROW(sim::EgoRollout(4, 15, 0), std::invalid_argument);
  sim::Simulation s(sim::default_scenario_config(sim::ScenarioKind::kHighway));
  s.reset(1);
  sim::EgoRollout r(4, 15, 1.0 / 15);
  int human = -1;
  for (int i = 0; i < s.road().vehicle_count(); ++i) {
    if (s.road().vehicles()[i].kind == sim::VehicleKind::kHuman) human = i;
  }
  ASSERT_GE(human, 0);
  EXPECT_THROW(r.run(s.road(), human, MetaAction::kIdle), std::invalid_argument);
  EXPECT_THROW(r.run(s.road(), 1000, MetaAction::kIdle), std::out_of_range);
}

// ---------------------------------------------------------------------------------------------
// TTC

BoxState box(double x, double y, double v, double psi = 0) { return BoxState{x, y, psi, v, 5.0, 2.0}; }

TEST(Ttc, rearEndApproachIsTheGapOverTheClosingSpeed) {
  // gap bumper to bumper 30 - 5 = 25 m, closing 30 - 25 = 5 m/s
  EXPECT_DOUBLE_EQ(time_to_collision(box(0, 0, 30), box(30, 0, 25)), 5.0);
  EXPECT_DOUBLE_EQ(time_to_collision(box(30, 0, 25), box(0, 0, 30)), 5.0);            // symmetric
  EXPECT_DOUBLE_EQ(time_to_collision(box(100, 8, 20), box(117, 8, 0)), 12.0 / 20.0);  // a stopped car
  // the same on a road heading 30 degrees: the boxes are rotated, TTC is unchanged
  const double c = std::cos(0.5236), s = std::sin(0.5236);
  EXPECT_NEAR(time_to_collision(box(0, 0, 30, 0.5236), box(30 * c, 30 * s, 25, 0.5236)), 5.0, 1e-9);
}

TEST(Ttc, pullingAwayIsInfinite) {
  EXPECT_EQ(time_to_collision(box(0, 0, 25), box(30, 0, 30)), kInf);
  EXPECT_EQ(time_to_collision(box(0, 0, 25), box(30, 0, 25)), kInf);  // same speed: the gap stays
}

TEST(Ttc, parallelVehicleInTheNextLaneIsInfinite) {
  // lanes 4 m apart, widths 2 m: 2 m lateral gap, whatever the longitudinal speeds
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(10, 4, 20)), kInf);
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(0, 4, 30)), kInf);
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(-10, -4, 35)), kInf);
  // a lateral margin of 2.5 m makes the 2 m gap count as touching
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(0, 4, 30), 2.5), 0.0);
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(0, 4, 30), 1.5), kInf);
}

TEST(Ttc, convergingLaneChangeIsFinite) {
  // a vehicle alongside in the next lane steering 0.1 rad towards the ego at the same speed
  const double psi = -0.1;
  const BoxState changer{0, 4, psi, 25, 5, 2};
  const double ttc = time_to_collision(box(0, 0, 25 * std::cos(psi)), changer);
  ASSERT_TRUE(std::isfinite(ttc));
  // its near corner closes 4 - 1 - (2.5 sin 0.1 + 1 cos 0.1) m at 25 sin 0.1 m/s
  const double gap = 4 - 1 - (2.5 * std::sin(0.1) + 1 * std::cos(0.1));
  EXPECT_NEAR(ttc, gap / (25 * std::sin(0.1)), 1e-9);
  // the ego changing lanes into a slower vehicle ahead in the target lane
  EXPECT_TRUE(std::isfinite(time_to_collision(BoxState{0, 0, 0.05, 30, 5, 2}, box(20, 4, 20))));
}

TEST(Ttc, overlappingNowIsZero) {
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(3, 0.5, 10)), 0.0);
  EXPECT_EQ(time_to_collision(box(0, 0, 30), box(0, 0, 30)), 0.0);
}

TEST(Ttc, crossingPathsMeetOnlyIfBothAreThereAtOnce) {
  // perpendicular: b crosses a's path 20 m ahead; a arrives in time -> finite, too late -> infinite
  const BoxState b{20, -20, kPi / 2, 10, 5, 2};
  const double t = time_to_collision(box(0, 0, 10), b);
  EXPECT_NEAR(t, (20 - 2.5 - 1) / 10.0, 1e-9);
  EXPECT_EQ(time_to_collision(box(-100, 0, 10), b), kInf);
}

// ---------------------------------------------------------------------------------------------
// Look-ahead

TEST(LookAhead, predictsTheKRowsAfterTheEgo) {
  env::MultiAgentEnv e(env::default_env_config(sim::ScenarioKind::kHighway));
  e.reset(5);
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  for (int k = 0; k < 3; ++k) e.step(idle.data());
  const double now = e.simulation().time();
  const std::vector<double> times{now + 1, now + 2, now + 3, now + 4};
  for (const std::string method : {"cs", "gp-indirect"}) {
    auto la = predictor::make_look_ahead(method);
    EXPECT_EQ(la->name(), method);
    std::vector<predictor::PerceivedFuture> out;
    la->predict(e, 0, times, &out);
    const int* ids = e.k_row_ids(0);
    size_t j = 0;
    for (int r = 1; r < e.config().observation.k_rows(); ++r) {
      if (ids[r] < 0) continue;
      ASSERT_LT(j, out.size());
      EXPECT_EQ(out[j].vehicle_id, ids[r]);
      ASSERT_EQ(out[j].states.size(), times.size());
      const sim::Vehicle& v = e.simulation().road().vehicles()[e.simulation().road().index_of_id(ids[r])];
      EXPECT_EQ(out[j].length, v.length);
      for (size_t m = 0; m < times.size(); ++m) EXPECT_DOUBLE_EQ(out[j].states[m].t, times[m]);
      // plausible: within 45 m of a constant-speed guess after 1 s
      EXPECT_NEAR(out[j].states[0].x, v.position.x + v.speed * std::cos(v.heading), 15.0) << method;
      if (method == std::string("cs")) {
        EXPECT_NEAR(out[j].states[3].x, v.position.x + 4 * v.speed * std::cos(v.heading), 1e-9);
        EXPECT_EQ(out[j].states[3].v, v.speed);
      }
      ++j;
    }
    EXPECT_EQ(j, out.size());
    EXPECT_GT(j, 0u);
    EXPECT_THROW(la->predict(e, 0, {now}, &out), std::invalid_argument);
    EXPECT_THROW(la->predict(e, 99, times, &out), std::invalid_argument);
  }
  EXPECT_THROW(predictor::make_look_ahead("hpn"), std::invalid_argument);
}

// "A+B": every vehicle as each look-ahead predicts it, so the prioritizer's time to collision is the
// smaller of the two predictions' (an action is safe only if safe under both).
TEST(LookAhead, aUnionGivesBothPredictionsSoTheSmallerTtcCounts) {
  env::MultiAgentEnv e(env::default_env_config(sim::ScenarioKind::kHighway));
  e.reset(5);
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  for (int k = 0; k < 3; ++k) e.step(idle.data());
  const double now = e.simulation().time();
  const std::vector<double> times{now + 1, now + 2};
  auto both = predictor::make_look_ahead("cs+gp-indirect");
  EXPECT_STREQ(both->name(), "cs+gp-indirect");
  std::vector<predictor::PerceivedFuture> u, a, b;
  both->predict(e, 0, times, &u);
  predictor::make_look_ahead("cs")->predict(e, 0, times, &a);
  predictor::make_look_ahead("gp-indirect")->predict(e, 0, times, &b);
  ASSERT_GT(a.size(), 0u);
  ASSERT_EQ(u.size(), a.size() + b.size());
  for (size_t j = 0; j < a.size(); ++j) {
    EXPECT_EQ(u[j].vehicle_id, a[j].vehicle_id);
    EXPECT_DOUBLE_EQ(u[j].states[1].x, a[j].states[1].x);
    EXPECT_EQ(u[a.size() + j].vehicle_id, b[j].vehicle_id);
    EXPECT_DOUBLE_EQ(u[a.size() + j].states[1].x, b[j].states[1].x);
  }
  EXPECT_THROW(predictor::make_look_ahead("cs+cs"), std::invalid_argument);
  EXPECT_THROW(predictor::make_look_ahead("cs+hpn"), std::invalid_argument);
  EXPECT_THROW(predictor::make_look_ahead("hpn-gp+gp-indirect"), std::invalid_argument);  // no chain
  // which look-aheads need the HPN chain: hpn-gp, alone or on either side of a union
  EXPECT_TRUE(predictor::look_ahead_reads_chain("hpn-gp"));
  EXPECT_TRUE(predictor::look_ahead_reads_chain("hpn-gp+gp-indirect"));
  EXPECT_TRUE(predictor::look_ahead_reads_chain("gp-indirect+hpn-gp"));
  EXPECT_FALSE(predictor::look_ahead_reads_chain("cs+gp-indirect"));
  EXPECT_FALSE(predictor::look_ahead_reads_chain("hpn-gpx"));
  EXPECT_FALSE(predictor::look_ahead_reads_chain("gp-indirect"));
  // the config accepts the union VFN+P can use
  const auto j = nlohmann::json::parse(R"({"look_ahead": "hpn-gp+gp-indirect"})");
  EXPECT_EQ(safety::read_safety_config(ConfigSection(&j, "f.json", "safety")).look_ahead, "hpn-gp+gp-indirect");
}

TEST(LookAhead, gpUsesTheFittedDefaultsAndTheTrackHistory) {
  const predictor::PredictorOptions d = predictor::default_look_ahead_options();
  ASSERT_TRUE(d.speed && d.heading);
  // the code's defaults are those of the committed fit (4 significant digits)
  const nlohmann::json fit = load_json_file(std::string(FORESIGHT_SOURCE_DIR) + "/predictor/config/look_ahead_gp.json");
  auto near = [](double a, double b) { return std::abs(a - b) <= 1e-3 * std::abs(b); };
  for (const auto& [name, h] :
       {std::pair<const char*, predictor::GpHyperparameters>{"speed", *d.speed}, {"heading", *d.heading}}) {
    const auto& f = fit.at("fixed").at(name);
    EXPECT_TRUE(near(h.linear_variance, f.at("linear_variance").get<double>())) << name;
    EXPECT_TRUE(near(h.signal_variance, f.at("signal_variance").get<double>())) << name;
    EXPECT_TRUE(near(h.length_scale, f.at("length_scale").get<double>())) << name;
    EXPECT_TRUE(near(h.noise_variance, f.at("noise_variance").get<double>())) << name;
  }
  // a braking vehicle: GP-indirect extrapolates the deceleration, constant speed does not
  env::MultiAgentEnv e(scene_config(1, 1));
  e.reset(2);
  place(e, 0, 100, 1, 25);
  place(e, 1, 160, 1, 25);
  ASSERT_NO_FATAL_FAILURE(expect_all_perceived(e, 0));
  auto cs = predictor::make_look_ahead("cs");
  auto gp = predictor::make_look_ahead("gp-indirect");
  std::vector<predictor::PerceivedFuture> a, b;
  const std::vector<double> times{1, 2};
  cs->predict(e, 0, times, &a);  // one track sample: both move at constant speed
  gp->predict(e, 0, times, &b);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_DOUBLE_EQ(a[0].states[1].x, 210.0);
  EXPECT_DOUBLE_EQ(b[0].states[1].x, 210.0);
}

// ---------------------------------------------------------------------------------------------
// Algorithm 2: safe_score

TEST(SafetyPrioritizer, safeScoreIsTheDecayWeightedMeanOfThePerStepTtcs) {
  env::MultiAgentEnv e(scene_config(1, 1));
  e.reset(2);
  place(e, 0, 100, 1, 25);  // the ego, steady at 25 m/s (a grid speed)
  place(e, 1, 150, 1, 20);  // 45 m bumper to bumper ahead, 5 m/s slower
  ASSERT_NO_FATAL_FAILURE(expect_all_perceived(e, 0));
  SafetyPrioritizer p(cs_config());
  p.observe(e, 0);
  EXPECT_EQ(p.steps(), 4);
  ASSERT_EQ(p.weights(), (std::vector<double>{1, 0.8, 0.8 * 0.8, 0.8 * 0.8 * 0.8}));
  const ActionCheck c = p.check(e, 0, MetaAction::kIdle);
  // at t+i the gap is 45 - 5 i m, closing at 5 m/s: ttc_i = 9 - i = 8, 7, 6, 5 s
  const std::vector<double> ttc = p.last_ttcs();
  ASSERT_EQ(ttc.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ttc[i], 8.0 - i, 1e-9) << "step " << i + 1;
  const double expected = (8 + 0.8 * 7 + 0.64 * 6 + 0.512 * 5) / (1 + 0.8 + 0.64 + 0.512);  // 20 / 2.952
  EXPECT_NEAR(c.safe_score, expected, 1e-9);
  EXPECT_NEAR(c.safe_score, 6.775067750677507, 1e-9);
  EXPECT_NEAR(c.min_ttc, 5.0, 1e-9);
  EXPECT_TRUE(c.safe);
  // a repeated check returns the kept result and its ttcs
  const ActionCheck faster = p.check(e, 0, MetaAction::kFaster);
  EXPECT_LT(faster.safe_score, c.safe_score);
  EXPECT_NE(p.last_ttcs(), ttc);
  const ActionCheck again = p.check(e, 0, MetaAction::kIdle);
  EXPECT_EQ(again.safe_score, c.safe_score);
  EXPECT_EQ(p.last_ttcs(), ttc);

  // the cap: 20 s ttcs count as 10 s; a threshold above the score makes it unsafe
  SafetyConfig strict = cs_config();
  strict.safe_th_s = 6.8;
  SafetyPrioritizer q(strict);
  EXPECT_FALSE(q.check(e, 0, MetaAction::kIdle).safe);
  SafetyConfig critical = cs_config();
  critical.critical_th_s = 5.5;  // ttc_4 = 5 s
  SafetyPrioritizer r(critical);
  const ActionCheck rc = r.check(e, 0, MetaAction::kIdle);
  EXPECT_NEAR(rc.safe_score, expected, 1e-9);
  EXPECT_FALSE(rc.safe);

  place(e, 1, 150, 1, 24);  // closing at 1 m/s: ttc_i = 45 - i > cap
  SafetyPrioritizer s(cs_config());
  const ActionCheck sc = s.check(e, 0, MetaAction::kIdle);
  EXPECT_DOUBLE_EQ(sc.safe_score, 10.0);
  EXPECT_NEAR(sc.min_ttc, 41.0, 1e-9);
}

TEST(SafetyPrioritizer, samplesWithinTheFirstStepSeeAStoppedCarTheEgoWouldPassThrough) {
  // a stopped car 12 m ahead: after 1 s the accelerating ego is already past it (the boxes never
  // overlap at t+1, t+2, ...), so one TTC instant per step calls FASTER safe; 5 per step do not
  env::MultiAgentEnv e(scene_config(1, 1));
  e.reset(2);
  place(e, 0, 100, 1, 25);
  place(e, 1, 117, 1, 0);
  ASSERT_NO_FATAL_FAILURE(expect_all_perceived(e, 0));
  SafetyConfig literal = cs_config();
  literal.samples_per_step = 1;
  SafetyPrioritizer p1(literal);
  EXPECT_TRUE(p1.check(e, 0, MetaAction::kFaster).safe);
  SafetyPrioritizer p5(cs_config());
  const ActionCheck c = p5.check(e, 0, MetaAction::kFaster);
  EXPECT_FALSE(c.safe);
  EXPECT_LT(c.min_ttc, 0.5);
  EXPECT_LT(p5.last_ttcs()[0], 0.5);
  SafetyConfig bad = cs_config();
  bad.samples_per_step = 4;  // does not divide 15 frames
  SafetyPrioritizer p4(bad);
  EXPECT_THROW(p4.observe(e, 0), std::invalid_argument);
}

TEST(SafetyPrioritizer, emptyRoadIsSafeAtTheCap) {
  env::MultiAgentEnv e(scene_config(1, 0));
  e.reset(2);
  SafetyPrioritizer p(cs_config());
  for (int a = 0; a < sim::kActionCount; ++a) {
    const ActionCheck c = p.check(e, 0, static_cast<MetaAction>(a));
    EXPECT_TRUE(c.safe);
    EXPECT_EQ(c.safe_score, 10.0);
    EXPECT_EQ(c.min_ttc, kInf);
  }
}

// ---------------------------------------------------------------------------------------------
// Algorithm 3: selection

const std::array<MetaAction, 5> kFasterFirst{MetaAction::kFaster, MetaAction::kIdle, MetaAction::kSlower,
                                             MetaAction::kLaneLeft, MetaAction::kLaneRight};

TEST(SafetyPrioritizer, takesTheFirstSafeActionInQOrderAndMasksTheEarlierOnes) {
  env::MultiAgentEnv e(scene_config(1, 1));
  e.reset(2);
  place(e, 0, 100, 0, 25);  // leftmost lane
  place(e, 1, 140, 0, 15);  // 35 m ahead, 10 m/s slower: FASTER and IDLE close too fast
  ASSERT_NO_FATAL_FAILURE(expect_all_perceived(e, 0));
  SafetyPrioritizer p(cs_config());
  const SafeChoice c = p.choose(e, 0, kFasterFirst);
  EXPECT_FALSE(c.fallback);
  EXPECT_EQ(c.action, MetaAction::kSlower);
  EXPECT_EQ(c.masked, (std::vector<MetaAction>{MetaAction::kFaster, MetaAction::kIdle}));
  EXPECT_TRUE(c.checked[3] && c.checked[1] && c.checked[4]);
  EXPECT_FALSE(c.checked[0] || c.checked[2]);
  EXPECT_FALSE(c.checks[3].safe);
  EXPECT_FALSE(c.checks[1].safe);
  EXPECT_TRUE(c.checks[4].safe);
  // the first action safe: nothing masked
  const SafeChoice d = p.choose(
      e, 0,
      {MetaAction::kLaneRight, MetaAction::kIdle, MetaAction::kSlower, MetaAction::kLaneLeft, MetaAction::kFaster});
  EXPECT_EQ(d.action, MetaAction::kLaneRight);
  EXPECT_TRUE(d.masked.empty());
  EXPECT_FALSE(d.fallback);
  EXPECT_THROW(
      p.choose(e, 0,
               {MetaAction::kIdle, MetaAction::kIdle, MetaAction::kSlower, MetaAction::kLaneLeft, MetaAction::kFaster}),
      std::invalid_argument);
}

TEST(SafetyPrioritizer, fallbackTakesTheHighestSafeScoreWhenNothingIsSafe) {
  // boxed in: a stopped vehicle 12 m ahead, a vehicle alongside in each neighbouring lane
  env::MultiAgentEnv e(scene_config(1, 3));
  e.reset(2);
  place(e, 0, 100, 1, 25);
  place(e, 1, 117, 1, 0);
  place(e, 2, 100, 0, 25);
  place(e, 3, 100, 2, 25);
  ASSERT_NO_FATAL_FAILURE(expect_all_perceived(e, 0));
  SafetyPrioritizer p(cs_config());
  SafeChoice c;
  p.choose(e, 0, kFasterFirst, &c);
  EXPECT_TRUE(c.fallback);
  ASSERT_EQ(c.masked.size(), 4u);
  double best = -1;
  for (int a = 0; a < 5; ++a) {
    EXPECT_TRUE(c.checked[a]);
    EXPECT_FALSE(c.checks[a].safe) << action_name(static_cast<MetaAction>(a));
    best = std::max(best, c.checks[a].safe_score);
  }
  EXPECT_EQ(c.checks[static_cast<int>(c.action)].safe_score, best);
  // masked: the other four, in the order tried
  std::vector<MetaAction> others;
  for (MetaAction a : kFasterFirst) {
    if (a != c.action) others.push_back(a);
  }
  EXPECT_EQ(c.masked, others);
}

TEST(SafetyPrioritizer, reobservesAfterAStepOrAReset) {
  env::MultiAgentEnv e(env::default_env_config(sim::ScenarioKind::kHighway));
  e.reset(4);
  SafetyPrioritizer p(cs_config());
  p.observe(e, 0);
  const double x0 = p.futures(0).at(0).states[0].x;
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  e.step(idle.data());
  p.check(e, 0, MetaAction::kIdle);  // observes again by itself
  EXPECT_NE(p.futures(0).at(0).states[0].x, x0);
  ASSERT_EQ(p.futures(0).at(0).states.size(), 20u);  // 4 steps x 5 samples
  EXPECT_DOUBLE_EQ(p.futures(0).at(0).states[0].t, e.simulation().time() + 0.2);
  EXPECT_DOUBLE_EQ(p.futures(0).at(0).states[4].t, e.simulation().time() + 1);
  e.reset(9);
  p.check(e, 0, MetaAction::kIdle);
  EXPECT_DOUBLE_EQ(p.futures(0).at(0).states[4].t, 1.0);
  EXPECT_THROW(p.observe(e, 99), std::invalid_argument);
}

TEST(SafetyPrioritizer, checksDoNotAllocateOnceWarm) {
  for (const char* method : {"cs", "gp-indirect"}) {
    env::MultiAgentEnv e(env::default_env_config(sim::ScenarioKind::kHighway));
    e.reset(6);
    std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
    e.step(idle.data());
    SafetyConfig cfg = cs_config();
    cfg.look_ahead = method;
    SafetyPrioritizer p(cfg);
    SafeChoice c;
    for (int k = 0; k < e.agent_count(); ++k) {
      p.observe(e, k);
      p.choose(e, k, kFasterFirst, &c);
      for (int a = 0; a < 5; ++a) p.check(e, k, static_cast<MetaAction>(a));
    }
    const long before = g_allocations.load();
    for (int k = 0; k < e.agent_count(); ++k) {
      for (int a = 0; a < 5; ++a) p.check(e, k, static_cast<MetaAction>(a));
      p.choose(e, k, kFasterFirst, &c);
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << method;
  }
}

TEST(ExplorationOrder, epsilonZeroIsTheQOrder) {
  RandomStream rng(1);
  const float q[5] = {0.5f, 2.0f, -1.0f, 2.0f, 0.0f};  // ties: the lower index first
  const auto order = exploration_order(q, 0.0, rng);
  EXPECT_EQ(order, (std::array<MetaAction, 5>{MetaAction::kIdle, MetaAction::kFaster, MetaAction::kLaneLeft,
                                              MetaAction::kSlower, MetaAction::kLaneRight}));
}

TEST(ExplorationOrder, epsilonOneIsAUniformPermutation) {
  RandomStream rng(7);
  const float q[5] = {5, 4, 3, 2, 1};
  int first[5] = {0, 0, 0, 0, 0};
  int q_order = 0;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    const auto order = exploration_order(q, 1.0, rng);
    std::array<bool, 5> seen{};
    for (MetaAction a : order) {
      ASSERT_FALSE(seen[static_cast<int>(a)]);
      seen[static_cast<int>(a)] = true;
    }
    ++first[static_cast<int>(order[0])];
    bool sorted = true;
    for (int k = 0; k < 5; ++k) sorted &= static_cast<int>(order[k]) == k;
    q_order += sorted;
  }
  for (int a = 0; a < 5; ++a) EXPECT_NEAR(first[a], n / 5, 150) << "action " << a;  // ~5 sigma
  EXPECT_LT(q_order, 3 * n / 120 + 20);  // the Q order is one of the 120 permutations
}

// ---------------------------------------------------------------------------------------------
// Config

TEST(SafetyConfig, readsEveryKeyWithItsRangeAndRoundTrips) {
  const SafetyConfig d = read_safety_config(ConfigSection(nullptr, "f.json"));
  EXPECT_FALSE(d.enabled);
  EXPECT_EQ(d.safe_th_s, 3);
  EXPECT_EQ(d.critical_th_s, 1);
  EXPECT_EQ(d.decay, 0.8);
  EXPECT_EQ(d.horizon_s, 4);
  EXPECT_EQ(d.ttc_cap_s, 10);
  EXPECT_EQ(d.lateral_margin_m, 0);
  EXPECT_EQ(d.samples_per_step, 5);
  EXPECT_EQ(d.look_ahead, "cs");
  ASSERT_TRUE(d.gp.speed && d.gp.heading);
  EXPECT_EQ(d.gp.speed->length_scale, predictor::default_look_ahead_options().speed->length_scale);

  const nlohmann::json j = nlohmann::json::parse(R"({"enabled": true, "safe_th_s": 2.5, "critical_th_s": 0.5,
      "decay": 0.9, "horizon_s": 3, "ttc_cap_s": 8, "lateral_margin_m": 0.4, "samples_per_step": 3, "look_ahead": "gp-indirect",
      "gp": {"history": 6}})");
  const SafetyConfig c = read_safety_config(ConfigSection(&j, "f.json"));
  EXPECT_TRUE(c.enabled);
  EXPECT_EQ(c.safe_th_s, 2.5);
  EXPECT_EQ(c.critical_th_s, 0.5);
  EXPECT_EQ(c.decay, 0.9);
  EXPECT_EQ(c.horizon_s, 3);
  EXPECT_EQ(c.ttc_cap_s, 8);
  EXPECT_EQ(c.lateral_margin_m, 0.4);
  EXPECT_EQ(c.samples_per_step, 3);
  EXPECT_EQ(c.look_ahead, "gp-indirect");
  EXPECT_EQ(c.gp.history, 6);
  EXPECT_TRUE(c.gp.speed && c.gp.heading) << "a gp section without `fixed` keeps the fitted defaults";

  const nlohmann::json per_vehicle = nlohmann::json::parse(R"({"gp": {"fixed": {}}})");
  const SafetyConfig pv = read_safety_config(ConfigSection(&per_vehicle, "f.json"));
  EXPECT_FALSE(pv.gp.speed || pv.gp.heading);

  for (const SafetyConfig& x : {d, c, pv}) {
    const nlohmann::json out = to_json(x);
    const SafetyConfig back = read_safety_config(ConfigSection(&out, "f.json"));
    EXPECT_EQ(to_json(back), out);
    EXPECT_EQ(back.gp.speed.has_value(), x.gp.speed.has_value());
  }
}

TEST(SafetyConfig, rejectsBadValuesNamingTheKey) {
  auto error_of = [](const char* text) {
    const nlohmann::json j = nlohmann::json::parse(text);
    try {
      read_safety_config(ConfigSection(&j, "fleet.json", "safety"));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of(R"({"decay": 0})").find("safety.decay"), std::string::npos);
  EXPECT_NE(error_of(R"({"decay": 1.5})").find("safety.decay"), std::string::npos);
  EXPECT_NE(error_of(R"({"safe_th_s": -1})").find("safety.safe_th_s"), std::string::npos);
  EXPECT_NE(error_of(R"({"look_ahead": "hpn"})").find("safety.look_ahead"), std::string::npos);
  EXPECT_NE(error_of(R"({"ttc_cap_s": 2})").find("safety.ttc_cap_s"), std::string::npos);
  EXPECT_NE(error_of(R"({"horizon": 4})").find("horizon"), std::string::npos);
  EXPECT_NE(error_of(R"({"gp": {"histroy": 4}})").find("histroy"), std::string::npos);
  EXPECT_NE(error_of(R"({"lateral_margin_m": 11})").find("fleet.json"), std::string::npos);
  EXPECT_NE(error_of(R"({"samples_per_step": 0})").find("safety.samples_per_step"), std::string::npos);
  EXPECT_EQ(error_of(R"({"enabled": true})"), "");
}

TEST(SafetyPrioritizer, horizonShorterThanAPolicyStepIsRejected) {
  SafetyConfig c = cs_config();
  c.horizon_s = 0.2;
  SafetyPrioritizer p(c);
  env::MultiAgentEnv e(scene_config(1, 0));
  EXPECT_THROW(p.observe(e, 0), std::invalid_argument);
  c.look_ahead = "hpn";
  EXPECT_THROW(SafetyPrioritizer{c}, std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Real scenes: highway episodes (6 AVs among 20 vehicles, mixed behaviours), every AV proposing
// IDLE, with and without the prioritizer (then the fixed preference order below).

struct Outcome {
  int episodes_crashed = 0, av_crashes = 0, fallbacks = 0, masked = 0, decisions = 0;
};

Outcome run_episodes(sim::ScenarioKind kind, bool prioritized, const char* look_ahead, int episodes) {
  env::MultiAgentEnv e(env::default_env_config(kind));
  SafetyConfig cfg = cs_config();
  cfg.look_ahead = look_ahead;
  SafetyPrioritizer p(cfg);
  const std::array<MetaAction, 5> order{MetaAction::kIdle, MetaAction::kSlower, MetaAction::kLaneRight,
                                        MetaAction::kLaneLeft, MetaAction::kFaster};
  Outcome o;
  SafeChoice c;
  std::vector<MetaAction> actions;
  for (int ep = 0; ep < episodes; ++ep) {
    e.reset(static_cast<uint64_t>(1000 + ep));
    actions.assign(e.agent_count(), MetaAction::kIdle);
    while (!e.episode_done()) {
      if (prioritized) {
        for (int k = 0; k < e.agent_count(); ++k) {
          if (e.agent(k).done) continue;
          p.observe(e, k);
          p.choose(e, k, order, &c);
          actions[k] = c.action;
          o.fallbacks += c.fallback;
          o.masked += static_cast<int>(c.masked.size());
          ++o.decisions;
        }
      }
      e.step(actions.data());
    }
    const env::EpisodeMetrics m = e.metrics();
    o.episodes_crashed += m.crashed;
    o.av_crashes += m.av_crashes;
  }
  return o;
}

TEST(SafetyPrioritizer, highwayEpisodesCrashClearlyLessOftenThanPlainIdle) {
  const int n = 20;
  const Outcome idle = run_episodes(sim::ScenarioKind::kHighway, false, "cs", n);
  const Outcome cs = run_episodes(sim::ScenarioKind::kHighway, true, "cs", n);
  const Outcome gp = run_episodes(sim::ScenarioKind::kHighway, true, "gp-indirect", n);
  auto report = [](const char* name, const Outcome& o) {
    std::printf(
        "[ highway ] %-22s episodes with a crash %2d/20, AV crashes %3d, decisions %4d, masked %4d, fallbacks %3d\n",
        name, o.episodes_crashed, o.av_crashes, o.decisions, o.masked, o.fallbacks);
  };
  report("IDLE", idle);
  report("prioritizer (cs)", cs);
  report("prioritizer (gp)", gp);
  EXPECT_GE(idle.av_crashes, 10) << "the scene must be dangerous for the comparison to mean anything";
  EXPECT_LE(2 * cs.av_crashes, idle.av_crashes);
  EXPECT_LE(2 * gp.av_crashes, idle.av_crashes);
  EXPECT_LT(cs.episodes_crashed, idle.episodes_crashed);
  EXPECT_LT(gp.episodes_crashed, idle.episodes_crashed);
}

TEST(SafetyPrioritizer, runsOnEveryScenario) {
  // routes, ramps, arrivals and spawned vehicles (intersection): the prioritizer keeps working
  for (auto kind : {sim::ScenarioKind::kMerge, sim::ScenarioKind::kExit, sim::ScenarioKind::kIntersection,
                    sim::ScenarioKind::kRoundabout}) {
    for (const char* la : {"cs", "gp-indirect"}) {
      Outcome o;
      ASSERT_NO_THROW(o = run_episodes(kind, true, la, 3)) << sim::scenario_names()[static_cast<int>(kind)];
      EXPECT_GT(o.decisions, 0);
    }
  }
}

}  // namespace
