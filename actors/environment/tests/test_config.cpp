#include "foresight/common/config.hpp"
#include "foresight/env/reward.hpp"
#include "foresight/sim/scenario.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>

using namespace foresight;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, readsValuesAndDefaults) {
  const auto j = nlohmann::json::parse(R"({"a": 2.5, "n": 3, "flag": true, "mode": "fast", "v": [1, 2]})");
  ConfigSection s(&j, "cfg.json");
  EXPECT_DOUBLE_EQ(s.number("a", 0, 0, 10), 2.5);
  EXPECT_EQ(s.integer("n", 0, 0, 10), 3);
  EXPECT_TRUE(s.boolean("flag", false));
  EXPECT_EQ(s.choice("mode", "paper", {"paper", "fast"}), "fast");
  EXPECT_EQ(s.numbers("v", {}, 0, 5).size(), 2u);
  EXPECT_DOUBLE_EQ(s.number("absent", 7, 0, 10), 7);
  EXPECT_NO_THROW(s.finish());
}

TEST(Config, errorsNameFileKeyAndRange) {
  const auto j = nlohmann::json::parse(R"({"highway": {"lanes": 12, "lanse": 3, "duration": "long"}})");
  ConfigSection root(&j, "cfg.json");
  auto hw = root.section("highway");
  EXPECT_EQ(error_of([&] { hw.integer("lanes", 4, 1, 8); }),
            "cfg.json: key 'highway.lanes': value 12 is outside the allowed range [1, 8]");
  EXPECT_EQ(error_of([&] { hw.number("duration", 18, 1, 600); }),
            "cfg.json: key 'highway.duration': expected a number in [1, 600], got \"long\"");
  EXPECT_NE(error_of([&] { hw.finish(); }).find("unknown key 'highway.lanse'"), std::string::npos);
}

// Keys carry their units (issue 24); the names before the convention are still read, with a
// warning, and giving both is an error naming them.
TEST(Config, renamedKeysReadTheOldNameAndRefuseBoth) {
  using namespace foresight::sim;
  const auto fresh = nlohmann::json::parse(R"({"duration_s": 12, "speed_limit_m_per_s": 25, "policy_frequency_hz": 3,
                                               "av_target_speeds_m_per_s": [20, 30]})");
  const ScenarioConfig a = read_scenario_config(ScenarioKind::kHighway, ConfigSection(&fresh, "f.json", "highway"));
  EXPECT_EQ(a.duration, 12);
  EXPECT_EQ(a.speed_limit, 25);
  EXPECT_EQ(a.policy_frequency, 3);
  EXPECT_EQ(a.av_target_speeds.size(), 2u);
  const auto old = nlohmann::json::parse(R"({"duration": 12, "speed_limit": 25, "policy_frequency": 3, "road_length": 900})");
  ConfigSection os(&old, "f.json", "highway");
  EXPECT_EQ(os.given_name("duration_s", "duration"), "duration");
  EXPECT_EQ(os.given_name("road_length_m", "road_length"), "road_length");
  EXPECT_EQ(os.given_name("gap_min_m", "gap_min"), "gap_min_m");  // neither given: the new name
  const ScenarioConfig b = read_scenario_config(ScenarioKind::kHighway, ConfigSection(&old, "f.json", "highway"));
  EXPECT_EQ(b.duration, 12);
  EXPECT_EQ(b.speed_limit, 25);
  EXPECT_EQ(b.policy_frequency, 3);
  EXPECT_EQ(b.road_length, 900);
  const auto both = nlohmann::json::parse(R"({"duration": 12, "duration_s": 12})");
  EXPECT_EQ(error_of([&] { read_scenario_config(ScenarioKind::kHighway, ConfigSection(&both, "f.json", "highway")); }),
            "f.json: key 'highway.duration': given together with its new name 'duration_s': keep only 'duration_s'");
  const auto reward = nlohmann::json::parse(R"({"social_range": 80, "d_min_m": 2})");
  const foresight::env::RewardConfig r = foresight::env::read_reward_config(ConfigSection(&reward, "f.json", "reward"), 20, 30);
  EXPECT_EQ(r.social_range, 80);
  EXPECT_EQ(r.d_min, 2);
}

TEST(Config, scenarioReaderRejectsTyposAndBadValues) {
  using namespace foresight::sim;
  const auto typo = nlohmann::json::parse(R"({"n_avz": 3})");
  EXPECT_NE(error_of([&] { read_scenario_config(ScenarioKind::kHighway, ConfigSection(&typo, "f.json", "highway")); })
                .find("unknown key 'highway.n_avz'"),
            std::string::npos);
  const auto bad = nlohmann::json::parse(R"({"behaviour": "reckless"})");
  EXPECT_NE(error_of([&] { read_scenario_config(ScenarioKind::kMerge, ConfigSection(&bad, "f.json", "merge")); })
                .find("'reckless' is not one of"),
            std::string::npos);
  const auto ok = nlohmann::json::parse(R"({"n_avs": 3, "lanes": 3})");
  const auto c = read_scenario_config(ScenarioKind::kHighway, ConfigSection(&ok, "f.json", "highway"));
  EXPECT_EQ(c.n_avs, 3);
  EXPECT_EQ(c.lanes, 3);
}

TEST(Config, malformedFileIsAConfigError) {
  const std::string path = ::testing::TempDir() + "/malformed.json";
  std::ofstream(path) << "{\"a\": 1,";
  EXPECT_NE(error_of([&] { load_json_file(path); }).find("malformed JSON"), std::string::npos);
  EXPECT_NE(error_of([&] { load_json_file(path + ".missing"); }).find("cannot open"), std::string::npos);
}

// Issue 12, item 5: a value nested 100,000 deep overflowed the stack of every program that read it
TEST(Config, deepNestingIsRefusedBeforeParsing) {
  const std::string path = ::testing::TempDir() + "/deep.json";
  {
    std::ofstream out(path);
    out << "{\"highway\": {\"lanes\": " << std::string(100000, '[') << std::string(100000, ']') << "}}";
  }
  const std::string e = error_of([&] { load_json_file(path); });
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("nested deeper than 64"), std::string::npos) << e;
  // brackets inside strings do not count, and 64 levels are accepted
  const std::string ok = "{\"s\": \"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\\\"{{\", \"v\": " +
                         std::string(63, '[') + std::string(63, ']') + "}";
  EXPECT_EQ(parse_json_bounded(ok, "ok").at("v").size(), 1u);  // 63 + the root object = 64
  EXPECT_NE(error_of([] { parse_json_bounded("{\"v\": " + std::string(64, '[') + std::string(64, ']') + "}", "x"); })
                .find("x: JSON nested deeper"),
            std::string::npos);
  // a directory is named as such, not as a libstdc++ underflow
  EXPECT_NE(error_of([] { load_json_file(::testing::TempDir()); }).find("is a directory"), std::string::npos);
}

// Found by tests/fuzz/fuzz_config: a number beyond double escaped as nlohmann's out_of_range, and
// an unsigned integer above LLONG_MAX wrapped to -1
TEST(Config, hugeNumbersAreConfigErrorsNamingTheFile) {
  EXPECT_NE(error_of([] { parse_json_bounded(R"({"x": 9.99e4615152302909})", "cfg.json"); }).find("cfg.json: malformed JSON"),
            std::string::npos);
  const auto j = nlohmann::json::parse(R"({"n": 18446744073709551615})");
  ConfigSection s(&j, "cfg.json");
  EXPECT_NE(error_of([&] { s.integer("n", 1, -5, 5); }).find("outside the allowed range"), std::string::npos);
}
