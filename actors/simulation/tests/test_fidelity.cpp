// Fidelity of the simulator against trajectories recorded from highway-env v1.7.1: every
// vehicle's position within 0.01 m at every step, crash flags and lane indices equal.
#include "foresight/common/config.hpp"
#include "foresight/sim/fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace foresight;
using namespace foresight::sim;

namespace {

struct Divergence {
  double max_position_error = 0;
  int crash_mismatches = 0;
  int lane_mismatches = 0;
  int first_bad_step = -1;
  std::string first_bad;
};

Divergence replay_against(const std::string& path) {
  const auto scene = load_json_file(path);
  Fixture f = load_fixture(scene, path);
  const auto& steps = scene.at("steps");
  Divergence d;
  Road& road = *f.road;
  const auto& net = road.network();
  for (size_t k = 0; k < steps.size(); ++k) {
    if (k > 0) {
      road.act();
      road.step(f.dt);
    }
    const auto& expected = steps[k];
    EXPECT_EQ(expected.size(), road.vehicles().size());
    for (size_t i = 0; i < expected.size(); ++i) {
      const auto& e = expected[i];
      const Vehicle& v = road.vehicles()[i];
      const double err = std::hypot(v.position.x - e.at("x").get<double>(), v.position.y - e.at("y").get<double>());
      const bool crash_bad = v.crashed != e.at("crashed").get<bool>();
      const auto& lane = e.at("target_lane");
      const bool lane_bad = net.node_name(v.target_lane_index.from) != lane[0].get<std::string>() ||
                            v.target_lane_index.id != lane[2].get<int>();
      d.max_position_error = std::max(d.max_position_error, err);
      d.crash_mismatches += crash_bad;
      d.lane_mismatches += lane_bad;
      if ((err > 0.01 || crash_bad || lane_bad) && d.first_bad_step < 0) {
        d.first_bad_step = static_cast<int>(k);
        d.first_bad = "vehicle " + std::to_string(i) + " error " + std::to_string(err) + " m";
      }
    }
  }
  return d;
}

void expect_faithful(const std::string& path) {
  const Divergence d = replay_against(path);
  EXPECT_LT(d.max_position_error, 0.01) << path << ": first divergence at step " << d.first_bad_step << ", "
                                        << d.first_bad;
  EXPECT_EQ(d.crash_mismatches, 0) << path << ": first divergence at step " << d.first_bad_step;
  EXPECT_EQ(d.lane_mismatches, 0) << path << ": first divergence at step " << d.first_bad_step;
}

}  // namespace

TEST(Fidelity, freeFourLaneSixteenVehiclesMatchesHighwayEnv) {
  expect_faithful(std::string(FORESIGHT_REFERENCE_DIR) + "/s1_free_4lane_16veh.json");
}

TEST(Fidelity, denseIdmOnlyMatchesHighwayEnv) {
  expect_faithful(std::string(FORESIGHT_REFERENCE_DIR) + "/s3_dense_idm_only_20veh.json");
}

class ExtraScene : public ::testing::TestWithParam<const char*> {};

TEST_P(ExtraScene, matchesHighwayEnv) {
  expect_faithful(std::string(FORESIGHT_TEST_DATA_DIR) + "/highway_env_extra/" + GetParam() + ".json");
}

INSTANTIATE_TEST_SUITE_P(Fidelity, ExtraScene,
                         ::testing::Values("c1_rear_end_crash", "c2_lane_change_crash", "c3_cascade", "c4_list_order",
                                           "c4_list_order_reversed", "d1_dense_51veh", "s2_heading_offset"));

TEST(Fidelity, crashSceneReallyCrashes) {
  // Guards the guard: the crash scene must contain crashes, or the test above would prove nothing.
  const std::string path = std::string(FORESIGHT_TEST_DATA_DIR) + "/highway_env_extra/c1_rear_end_crash.json";
  Fixture f = load_fixture_file(path);
  for (int k = 0; k < f.n_steps; ++k) {
    f.road->act();
    f.road->step(f.dt);
  }
  int crashed = 0;
  for (const auto& v : f.road->vehicles()) crashed += v.crashed;
  EXPECT_EQ(crashed, 3);
}

TEST(Fixture, rejectsMalformedScenes) {
  auto parse = [](const char* text) { return nlohmann::json::parse(text); };
  EXPECT_THROW(load_fixture(parse(R"({"lanes": 2})"), "t"), std::runtime_error);                       // no dt
  EXPECT_THROW(load_fixture(parse(R"({"dt": 0.1, "lanes": 2})"), "t"), std::runtime_error);            // no initial
  // n_steps beyond int was undefined behaviour in the cast (tests/fuzz/fuzz_fixture, UBSan)
  EXPECT_THROW(load_fixture(parse(R"({"dt": 0.1, "lanes": 2, "n_steps": 1e300, "initial": []})"), "t"), std::runtime_error);
  EXPECT_THROW(load_fixture(parse(R"({"dt": 0.1, "lanes": 2, "initial": [{"x": 1}]})"), "t"), std::runtime_error);
  EXPECT_THROW(load_fixture(parse(R"({"dt": 0.1, "lanes": 2, "initial": [{"x": 0, "y": 0, "speed": "fast"}]})"), "t"),
               std::runtime_error);
  EXPECT_THROW(load_fixture(parse(R"({"dt": 0.1, "lanes": 2, "initial": [{"x": 0, "y": 0, "speed": 1,
                                      "lane": ["0", "1", 5]}]})"), "t"), std::runtime_error);
  try {
    load_fixture(parse(R"({"dt": 0.1, "lanes": 2, "initial": [{"x": 0, "y": 0, "speed": 1}, {"y": 0}]})"), "scene.json");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json: initial[1]: missing 'x'"), std::string::npos) << e.what();
  }
}
