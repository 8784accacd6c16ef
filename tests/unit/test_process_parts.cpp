// The named parts of the actor and learner processes that need no DDS participant: the
// transition publisher's batching and held queue, the policy runner's w+/w- rule, and the one
// fleet config reader (every section validated, renamed keys, defaults).
#include "transition_publisher.hpp"
#include "policy_runner.hpp"

#include "foresight/common/config.hpp"
#include "foresight/fleet/fleet_config.hpp"

#include <gtest/gtest.h>

#include <vector>

using namespace foresight;

namespace {
msg::AgentStep step_with_frame(size_t bytes, uint32_t t) {
  msg::AgentStep s;
  s.t(t);
  s.frame().assign(bytes, 7);
  return s;
}

struct FakeLearner {
  bool matched = false;
  bool accepting = true;
  std::vector<msg::TransitionBatch> received;
  actor::TransitionSink sink() {
    return {[this] { return matched; },
            [this](const msg::TransitionBatch& b) {
              if (!accepting) return false;
              received.push_back(b);
              return true;
            }};
  }
};

actor::PublisherConfig small_batches(size_t buffer) {
  actor::PublisherConfig c;
  c.actor = 3;
  c.channels = 1;
  c.height = 2;
  c.width = 5;
  c.frame_value_max = 4.0f;
  c.batch_bytes = 20;  // two 10-byte frames per batch
  c.buffer_batches = buffer;
  return c;
}
}  // namespace

TEST(TransitionPublisher, batchesBySizeAndNumbersTheBatches) {
  FakeLearner l;
  l.matched = true;
  actor::TransitionPublisher p(small_batches(8), l.sink());
  for (uint32_t t = 0; t < 5; ++t) p.add(step_with_frame(10, t));
  ASSERT_EQ(l.received.size(), 2u);  // the fifth step waits in the open batch
  EXPECT_EQ(l.received[0].steps().size(), 2u);
  EXPECT_EQ(l.received[0].sequence_number(), 0u);
  EXPECT_EQ(l.received[1].sequence_number(), 1u);
  EXPECT_EQ(l.received[1].actor(), 3u);
  EXPECT_EQ(l.received[1].frame_value_max(), 4.0f);
  p.close_batch();
  ASSERT_EQ(l.received.size(), 3u);
  EXPECT_EQ(l.received[2].steps().size(), 1u);
  EXPECT_EQ(p.sent_steps(), 5u);
}

TEST(TransitionPublisher, holdsBatchesWhileNoLearnerIsMatchedThenSendsThemInOrder) {
  FakeLearner l;
  actor::TransitionPublisher p(small_batches(8), l.sink());
  for (uint32_t t = 0; t < 6; ++t) p.add(step_with_frame(10, t));
  EXPECT_TRUE(l.received.empty());
  EXPECT_EQ(p.held(), 3u);
  l.matched = true;
  p.flush();
  ASSERT_EQ(l.received.size(), 3u);
  for (uint64_t i = 0; i < 3; ++i) EXPECT_EQ(l.received[i].sequence_number(), i);
  EXPECT_EQ(p.held(), 0u);
  EXPECT_EQ(p.dropped(), 0u);
}

TEST(TransitionPublisher, dropsTheOldestBatchWhenTheBufferIsFull) {
  FakeLearner l;
  actor::TransitionPublisher p(small_batches(2), l.sink());
  for (uint32_t t = 0; t < 8; ++t) p.add(step_with_frame(10, t));  // batches 0..3, room for 2
  EXPECT_EQ(p.held(), 2u);
  EXPECT_EQ(p.dropped(), 2u);
  l.matched = true;
  p.flush();
  ASSERT_EQ(l.received.size(), 2u);
  EXPECT_EQ(l.received[0].sequence_number(), 2u);  // the learner sees the gap as a loss
  EXPECT_EQ(l.received[1].sequence_number(), 3u);
}

TEST(TransitionPublisher, keepsWhatTheWriterRefusesForTheNextFlush) {
  FakeLearner l;
  l.matched = true;
  l.accepting = false;
  actor::TransitionPublisher p(small_batches(8), l.sink());
  for (uint32_t t = 0; t < 4; ++t) p.add(step_with_frame(10, t));
  EXPECT_EQ(p.held(), 2u);
  l.accepting = true;
  p.flush();
  EXPECT_EQ(l.received.size(), 2u);
  EXPECT_EQ(p.sent_batches(), 2u);
}

TEST(PolicyRunner, theTrainingSlotActsOnlineTheOthersFrozen) {
  EXPECT_TRUE(actor::acts_online(1, 1, 3, true));
  EXPECT_FALSE(actor::acts_online(0, 1, 3, true));
  EXPECT_TRUE(actor::acts_online(1, 4, 3, true));  // slot = training_slot mod agents
  EXPECT_TRUE(actor::acts_online(0, 1, 3, false));  // no frozen copy yet: everyone acts with w+
}

namespace {
fleet::FleetConfig read(const nlohmann::json& j) { return fleet::read_fleet_config(j, "fleet.json"); }
std::string error_of(const nlohmann::json& j) {
  try {
    read(j);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(FleetConfig, defaultsAndTheRunDirectory) {
  const auto c = read(nlohmann::json::object());
  EXPECT_EQ(c.scenario, "highway");
  EXPECT_EQ(c.fleet.actors, 2);
  EXPECT_EQ(c.fleet.duration_s, 600);
  EXPECT_EQ(c.run_dir(), "runs/local");
  EXPECT_EQ(read({{"learner", {{"checkpoint_dir", "ckpt/"}}}}).run_dir(), ".");
}

TEST(FleetConfig, aTypoInAnySectionNamesTheFileTheKeyAndWhatIsKnown) {
  for (const auto& [doc, key] : std::vector<std::pair<nlohmann::json, std::string>>{
           {{{"fleet", {{"actorz", 2}}}}, "fleet.actorz"},
           {{{"learner", {{"prefil", 10}}}}, "learner.prefil"},
           {{{"learner", {{"dqn", {{"gama", 0.9}}}}}}, "learner.dqn.gama"},
           {{{"actor", {{"envz", 1}}}}, "actor.envz"},
           {{{"eval", {{"episode", 3}}}}, "eval.episode"},
           {{{"observation", {{"presett", "fast"}}}}, "observation.presett"},
           {{{"merge", {{"n_avz", 2}}}}, "merge.n_avz"},
           {{{"fleeet", {}}}, "fleeet"}}) {
    const std::string e = error_of(doc);
    EXPECT_NE(e.find("fleet.json"), std::string::npos) << e;
    EXPECT_NE(e.find("'" + key + "'"), std::string::npos) << key << ": " << e;
    EXPECT_NE(e.find("known keys"), std::string::npos) << e;
  }
  EXPECT_NE(error_of({{"fleet", {{"actors", 0}}}}).find("fleet.actors"), std::string::npos);
  EXPECT_NE(error_of({{"eval", {{"scenarios", {"highway", "mergee"}}}}}).find("mergee"), std::string::npos);
}

TEST(FleetConfig, readsTheOlderSpellingOfRenamedKeysButNotBoth) {
  EXPECT_EQ(read({{"learner", {{"checkpoint_every", 5}}}}).learner.checkpoint_every_s, 5);
  EXPECT_EQ(read({{"actor", {{"status_period", 0.5}}}}).actor.status_period_s, 0.5);
  EXPECT_NE(error_of({{"learner", {{"checkpoint_every", 5}, {"checkpoint_every_s", 6}}}}).find("keep only"),
            std::string::npos);
}

TEST(FleetConfig, theShippedConfigsAreValid) {
  for (const char* f : {FORESIGHT_SOURCE_DIR "/deploy/config/local.json", FORESIGHT_SOURCE_DIR "/tests/data/fleet_test.json"}) {
    EXPECT_NO_THROW(fleet::read_fleet_config(f)) << f;
  }
}
