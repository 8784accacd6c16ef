// Observations, social reward and the multi-agent environment.
#include "foresight/env/env.hpp"

#include <gtest/gtest.h>

#include <memory>

using namespace foresight;
using namespace foresight::env;
using namespace foresight::sim;

namespace {

// Builder: a 4-lane straight road with vehicles placed by hand.
struct Scene {
  std::unique_ptr<Road> road;
  std::vector<double> grid{20, 25, 30};
  Scene() {
    auto net = std::make_shared<RoadNetwork>();
    net->add_straight_road(4, 0, 1000, 30, "0", "1");
    road = std::make_unique<Road>(net);
  }
  int av(Vec2 p, double speed, double heading = 0) { return road->add_vehicle(road->make_controlled(p, heading, speed, &grid)); }
  int hv(Vec2 p, double speed, double heading = 0) { return road->add_vehicle(road->make_human(p, heading, speed)); }
};

float at(const ObservationConfig& c, const std::vector<float>& vm, int layer, int row, int col) {
  return vm[(static_cast<size_t>(layer) * c.height + row) * c.width + col];
}

}  // namespace

TEST(VelocityMap, vehicleAheadLandsAtExpectedPixelsWithRelativeSpeedValue) {
  // Generate: ego at 20 m/s, an HV 10 m ahead in the same lane at 25 m/s (+5 m/s)
  Scene s;
  const int ego = s.av({100, 4}, 20);
  s.hv({110, 4}, 25);
  const ObservationConfig c = observation_preset("paper");
  std::vector<unsigned char> visible;
  perceived_vehicles(*s.road, c, ego, {ego}, &visible);
  std::vector<float> vm(c.frame_floats());
  render_velocity_map(*s.road, c, ego, visible, vm.data());
  // Check: ego at column 250 (half behind), row 32; 10 m ahead at 2 px/m is column 270
  EXPECT_FLOAT_EQ(at(c, vm, kHvLayer, 32, 270), 0.625f);  // lmap(5, [-20, 20] -> [0, 1])
  EXPECT_FLOAT_EQ(at(c, vm, kHvLayer, 31, 266), 0.625f);  // its 5 x 2 m footprint: cols 265..274, rows 30..33
  EXPECT_FLOAT_EQ(at(c, vm, kHvLayer, 32, 277), 0.0f);
  EXPECT_FLOAT_EQ(at(c, vm, kHvLayer, 35, 270), 0.0f);
  EXPECT_FLOAT_EQ(at(c, vm, kAvLayer, 32, 250), 0.5f);    // the ego itself, relative speed 0
  EXPECT_FLOAT_EQ(at(c, vm, kAvLayer, 32, 270), 0.0f);    // layers are kept apart
  EXPECT_FLOAT_EQ(at(c, vm, kRoadLayer, 32, 270), 0.0f);
  // lane markings: the lane boundaries 2 m to each side of the ego's lane centre are 1
  int marked = 0;
  for (int col = 0; col < c.width; ++col) marked += at(c, vm, kRoadLayer, 28, col) == 1.0f;
  EXPECT_GT(marked, 50);
}

TEST(VelocityMap, summedLayersAddUp) {
  Scene s;
  const int ego = s.av({100, 4}, 20);
  s.hv({110, 4}, 25);
  ObservationConfig c = observation_preset("paper");
  c.summed = true;
  EXPECT_EQ(c.channels(), 1);
  std::vector<unsigned char> visible;
  perceived_vehicles(*s.road, c, ego, {ego}, &visible);
  std::vector<float> vm(c.frame_floats());
  render_velocity_map(*s.road, c, ego, visible, vm.data());
  EXPECT_FLOAT_EQ(at(c, vm, 0, 32, 270), 0.625f);
  EXPECT_FLOAT_EQ(at(c, vm, 0, 32, 250), 0.5f);
}

TEST(VelocityMap, rotationKeepsTheEgoPointingTheSameWayInTheRoundabout) {
  auto cfg = default_env_config(ScenarioKind::kRoundabout);
  cfg.observation = observation_preset("paper");
  MultiAgentEnv env(cfg);
  std::vector<MetaAction> idle(env.agent_count(), MetaAction::kIdle);
  const auto& road = env.simulation().road();
  const double initial_heading = road.vehicles()[env.simulation().av_index(0)].heading;
  auto turned = [&] { return std::abs(wrap_to_pi(road.vehicles()[env.simulation().av_index(0)].heading - initial_heading)); };
  while (!env.episode_done() && turned() < 0.5) env.step(idle.data());  // into the ring
  ASSERT_GE(turned(), 0.5) << "the ego should have turned";
  const auto& c = env.config().observation;
  const float* vm = env.vm_frame(0, 0);
  // the ego's own footprint stays horizontal: 5 m long, 2 m wide around (row 32, col 250)
  int rows = 0, cols = 0;
  for (int r = 20; r < 44; ++r) rows += vm[(kAvLayer * c.height + r) * c.width + 250] > 0;
  for (int col = 230; col < 270; ++col) cols += vm[(kAvLayer * c.height + 31) * c.width + col] > 0;
  EXPECT_NEAR(rows, 4, 1);
  EXPECT_NEAR(cols, 10, 1);
}

TEST(VelocityMap, vehicleAheadAlongARotatedHeadingIsStraightAhead) {
  Scene s;
  const double h = 0.3;
  const int ego = s.av({100, 6}, 20, h);
  s.hv({100 + 10 * std::cos(h), 6 + 10 * std::sin(h)}, 20, h);
  const ObservationConfig c = observation_preset("paper");
  std::vector<unsigned char> visible;
  perceived_vehicles(*s.road, c, ego, {ego}, &visible);
  std::vector<float> vm(c.frame_floats());
  render_velocity_map(*s.road, c, ego, visible, vm.data());
  EXPECT_FLOAT_EQ(at(c, vm, kHvLayer, 32, 270), 0.5f);
}

TEST(KinematicMatrix, padsMissingNeighboursWithFlaggedZeroRows) {
  Scene s;
  const int ego = s.av({100, 4}, 20);
  s.hv({130, 4}, 25);
  s.hv({90, 8}, 22);
  const ObservationConfig c = observation_preset("fast");
  std::vector<unsigned char> visible;
  perceived_vehicles(*s.road, c, ego, {ego}, &visible);
  std::vector<float> k(c.k_rows() * ObservationConfig::kColumns, -1.0f);
  kinematic_matrix(*s.road, c, ego, visible, k.data());
  auto cell = [&](int r, int col) { return k[r * ObservationConfig::kColumns + col]; };
  EXPECT_EQ(cell(0, 0), 1.0f);
  EXPECT_EQ(cell(0, 1), 0.0f);
  EXPECT_FLOAT_EQ(cell(0, 3), 20.0f / 40.0f);
  // nearest first: the HV 10 m behind and 4 m to the side, then the one 30 m ahead
  EXPECT_EQ(cell(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(cell(1, 1), -10.0f / 100.0f);
  EXPECT_FLOAT_EQ(cell(1, 2), 4.0f / 100.0f);
  EXPECT_FLOAT_EQ(cell(2, 1), 30.0f / 100.0f);
  for (int r = 3; r < c.k_rows(); ++r) {
    for (int col = 0; col < ObservationConfig::kColumns; ++col) EXPECT_EQ(cell(r, col), 0.0f) << r << "," << col;
  }
}

TEST(Perception, cooperativePerceptionSharesWhatOtherAvsSee) {
  Scene s;
  const int ego = s.av({100, 4}, 20);
  const int other_av = s.av({250, 4}, 20);
  const int far_hv = s.hv({320, 4}, 20);  // 220 m from the ego, 70 m from the other AV
  ObservationConfig c = observation_preset("fast");
  std::vector<unsigned char> visible;
  c.cooperative = false;
  perceived_vehicles(*s.road, c, ego, {ego, other_av}, &visible);
  EXPECT_FALSE(visible[far_hv]);
  c.cooperative = true;
  perceived_vehicles(*s.road, c, ego, {ego, other_av}, &visible);
  EXPECT_TRUE(visible[far_hv]);
}

TEST(Reward, egoisticAgentGetsItsOwnReward) {
  Scene s;
  const int ego = s.av({100, 4}, 25);
  s.hv({110, 4}, 30);
  RewardConfig r;
  r.phi = 0;
  StepMetrics m{{0, 0}, {25, 30}};
  EXPECT_DOUBLE_EQ(social_reward(r, *s.road, ego, m, false), own_reward(r, s.road->vehicles()[ego], false, 25));
  EXPECT_DOUBLE_EQ(own_reward(r, s.road->vehicles()[ego], false, 25), 0.5 + 0.01 * 25);
}

TEST(Reward, crashYieldsTheCrashWeight) {
  Scene s;
  const int ego = s.av({100, 4}, 25);
  RewardConfig r;
  const Vehicle& v = s.road->vehicles()[ego];
  EXPECT_DOUBLE_EQ(own_reward(r, v, true, 10) - own_reward(r, v, false, 10), r.w_crash);
  r.w_speed = r.w_distance = 0;
  r.phi = 0;
  StepMetrics m{{1}, {10}};
  EXPECT_DOUBLE_EQ(social_reward(r, *s.road, ego, m, false), -5.0);
}

TEST(Reward, socialTermFallsOffAsOneOverDistanceToTheLambda) {
  auto social_part = [](double d, double lambda) {
    Scene s;
    const int ego = s.av({100, 4}, 20);  // own speed term 0 on [20, 30]
    s.hv({100 + d, 4}, 30);              // its speed term 1
    RewardConfig r;
    r.lambda = lambda;
    r.w_distance = 0;
    StepMetrics m{{0, 0}, {0, 0}};
    return social_reward(r, *s.road, ego, m, false) / std::sin(r.phi);
  };
  EXPECT_NEAR(social_part(10, 1), 1.0 / 10, 1e-12);
  EXPECT_NEAR(social_part(20, 1), 1.0 / 20, 1e-12);
  EXPECT_NEAR(social_part(10, 2), 1.0 / 100, 1e-12);
  EXPECT_NEAR(social_part(0.5, 1), 1.0, 1e-12);  // d is bounded below by d_min = 1 m
}

TEST(MultiAgentEnv, stepsGiveEveryAgentItsOwnRewardAndHistory) {
  MultiAgentEnv env(default_env_config(ScenarioKind::kHighway));
  env.reset(3);
  ASSERT_EQ(env.agent_count(), 6);
  EXPECT_EQ(env.history_length(), 3);  // 2 s at 1 Hz plus the current frame
  const size_t frame = env.config().observation.frame_floats();
  const std::vector<float> first(env.vm_frame(0, 0), env.vm_frame(0, 0) + frame);
  std::vector<MetaAction> actions(6, MetaAction::kIdle);
  actions[0] = MetaAction::kFaster;
  env.step(actions.data());
  // the previous frame moved one slot back in the history
  EXPECT_TRUE(std::equal(first.begin(), first.end(), env.vm_frame(0, 1)));
  EXPECT_FALSE(std::equal(first.begin(), first.end(), env.vm_frame(0, 0)));
  std::vector<float> stack(frame * env.history_length());
  env.copy_vm_stack(0, stack.data());
  EXPECT_TRUE(std::equal(stack.end() - frame, stack.end(), env.vm_frame(0, 0)));
  bool rewards_differ = false;
  for (int k = 1; k < 6; ++k) rewards_differ |= env.agent(k).reward != env.agent(0).reward;
  EXPECT_TRUE(rewards_differ);
  // kinematic history at 5 Hz: the initial sample plus 5 per policy step
  KinematicSample track[32];
  const int n = env.kinematic_track(env.agent(0).vehicle_id, track, 32);
  EXPECT_EQ(n, 6);
  EXPECT_DOUBLE_EQ(track[n - 1].t, 1.0);
  while (!env.episode_done()) env.step(actions.data());
  const auto m = env.metrics();
  EXPECT_EQ(m.returns.size(), 6u);
  EXPECT_GT(m.dt_av, 0);
  EXPECT_THROW(env.step(actions.data()), std::logic_error);
}

TEST(MultiAgentEnv, sameSeedGivesTheSameObservations) {
  MultiAgentEnv a(default_env_config(ScenarioKind::kMerge)), b(default_env_config(ScenarioKind::kMerge));
  a.reset(9);
  b.reset(9);
  std::vector<MetaAction> idle(a.agent_count(), MetaAction::kIdle);
  for (int k = 0; k < 5; ++k) {
    a.step(idle.data());
    b.step(idle.data());
  }
  const size_t frame = a.config().observation.frame_floats();
  EXPECT_TRUE(std::equal(a.vm_frame(1, 0), a.vm_frame(1, 0) + frame, b.vm_frame(1, 0)));
  EXPECT_EQ(a.agent(1).reward, b.agent(1).reward);
}

TEST(Metrics, aggregatorGivesCrashPercentAndDistance) {
  MetricsAggregator agg;
  EpisodeMetrics m;
  m.scenario = "merge";
  m.behaviour = "mixed";
  m.returns = {1, 3};
  m.crashed = true;
  m.dt_av = 100;
  m.mission = 1;
  agg.add(m);
  m.crashed = false;
  m.dt_av = 200;
  m.mission = 0;
  agg.add(m);
  ASSERT_EQ(agg.rows().size(), 1u);
  EXPECT_DOUBLE_EQ(agg.rows()[0].crash_percent(), 50.0);
  EXPECT_DOUBLE_EQ(agg.rows()[0].dt_mean(), 150.0);
  EXPECT_DOUBLE_EQ(agg.rows()[0].mean_return(), 2.0);
  EXPECT_EQ(agg.to_json()[0]["mission_success_percent"], 50.0);
}

TEST(Metrics, crashesAreSplitIntoAvAndHvOnly) {
  // Always-IDLE episodes on merge crash often; every crashed episode is an AV crash, an HV-only
  // crash or both, and the split agrees with the crash events' vehicle ids.
  MultiAgentEnv env(default_env_config(ScenarioKind::kMerge));
  int crashed = 0, av = 0, hv = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    env.reset(seed);
    std::vector<MetaAction> idle(env.agent_count(), MetaAction::kIdle);
    bool saw_av = false, saw_hv = false;
    while (!env.episode_done()) {
      env.step(idle.data());
      for (const auto& c : env.events().frames.crashes) {
        bool involves_av = false;
        for (int k = 0; k < env.agent_count(); ++k)
          involves_av |= env.agent(k).vehicle_id == c.a || env.agent(k).vehicle_id == c.b;
        (involves_av ? saw_av : saw_hv) = true;
      }
    }
    const EpisodeMetrics m = env.metrics();
    EXPECT_EQ(m.av_crash, saw_av) << "seed " << seed;
    EXPECT_EQ(m.hv_only_crash, saw_hv) << "seed " << seed;
    if (m.crashed) {
      EXPECT_TRUE(m.av_crash || m.hv_only_crash) << "seed " << seed;
    }
    crashed += m.crashed;
    av += m.av_crash;
    hv += m.hv_only_crash;
  }
  EXPECT_GT(crashed, 0);
  MetricsAggregator agg;
  EpisodeMetrics m;
  m.scenario = "merge";
  m.behaviour = "mixed";
  m.crashed = m.hv_only_crash = true;
  m.dt_all = 50;
  m.masked = 3;
  agg.add(m);
  m.hv_only_crash = false;
  m.av_crash = true;
  m.dt_all = 150;
  m.masked = 1;
  agg.add(m);
  EXPECT_DOUBLE_EQ(agg.rows()[0].av_crash_percent(), 50.0);
  EXPECT_DOUBLE_EQ(agg.rows()[0].hv_only_crash_percent(), 50.0);
  EXPECT_EQ(agg.to_json()[0]["dt_all"], 100.0);
  EXPECT_EQ(agg.to_json()[0]["masked_per_episode"], 2.0);
}

TEST(Config, observationAndRewardSectionsAreValidated) {
  const auto bad = nlohmann::json::parse(R"({"observation": {"preset": "huge"}})");
  EXPECT_THROW(read_env_config(bad, "f.json", ScenarioKind::kHighway), ConfigError);
  const auto typo = nlohmann::json::parse(R"({"reward": {"phy": 0.1}})");
  EXPECT_THROW(read_env_config(typo, "f.json", ScenarioKind::kHighway), ConfigError);
  const auto top = nlohmann::json::parse(R"({"rewards": {}})");
  EXPECT_THROW(read_env_config(top, "f.json", ScenarioKind::kHighway), ConfigError);
  const auto ok = nlohmann::json::parse(R"({"observation": {"preset": "paper", "layers": "summed"}, "reward": {"phi": 0}})");
  const auto c = read_env_config(ok, "f.json", ScenarioKind::kHighway);
  EXPECT_EQ(c.observation.width, 500);
  EXPECT_TRUE(c.observation.summed);
  EXPECT_EQ(c.reward.phi, 0);
}
