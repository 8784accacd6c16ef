// The named parts of the actor and learner processes that need no DDS participant: the
// transition publisher's batching and held queue, the policy runner's w+/w- rule, the weights
// inbox, the one fleet config reader (every section validated, renamed keys, defaults), and the
// frame code end to end.
#include "episode_log.hpp"
#include "ingest.hpp"
#include "learner_presence.hpp"
#include "av_watch.hpp"
#include "credit_gate.hpp"
#include "policy_runner.hpp"
#include "step_recorder.hpp"
#include "trainee.hpp"
#include "training_loop.hpp"
#include "transition_publisher.hpp"
#include "weights_inbox.hpp"
#include "web.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/chunks.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/common/config.hpp"
#include "foresight/common/frame_codec.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/contract_msg.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/fleet/seeds.hpp"
#include "foresight/learner/algorithm_family.hpp"
#include "foresight/fleet/learner_choice.hpp"
#include "foresight/decision/policy.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/predictor/env_chain.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <thread>
#include <filesystem>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

using namespace foresight;

namespace {
msg::AgentStep step_with_frame(size_t bytes, uint32_t t) {
  msg::AgentStep s;
  s.t(t);
  s.frame().assign(bytes, 7);
  return s;
}

/// A batch of `steps` steps of 1x2x5 frames coded to 4 (the Ingest tests' FrameSpec{1, 2, 5, 4.0, 5}).
msg::TransitionBatch batch_1x2x5(uint32_t actor, uint64_t seq, uint64_t instance, int steps) {
  msg::TransitionBatch b;
  b.actor(actor);
  b.sequence_number(seq);
  b.actor_instance(instance);
  b.channels(1);
  b.height(2);
  b.width(5);
  b.frame_value_max(4.0f);
  for (int i = 0; i < steps; ++i) b.steps().push_back(step_with_frame(10, static_cast<uint32_t>(i)));
  return b;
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

/// The actor's side of a process test: an environment of `fc` with its frame code and network
/// shape, a policy runner, a step recorder, and a publisher that closes a batch after every step
/// and appends each batch to `wire`. Tests bind it: auto& [env, codec, shape, ...] = side.
struct ActorSide {
  explicit ActorSide(const fleet::FleetConfig& fc)
      : env(fc.env),
        codec(fc.env.observation.frame_value_max()),
        shape(fleet::network_shape(fc)),
        policy(shape, "cpu", 0),
        recorder(0, codec),
        out({0, static_cast<uint16_t>(shape.channels), static_cast<uint16_t>(shape.height),
             static_cast<uint16_t>(shape.width), static_cast<float>(codec.value_max()), 1, 64},
            {[] { return true; }, [this](const msg::TransitionBatch& b) {
               wire.push_back(b);
               return true;
             }}) {}
  env::MultiAgentEnv env;
  FrameCodec codec;
  nets::NetworkShape shape;
  actor::PolicyRunner policy;
  actor::StepRecorder recorder;
  std::vector<msg::TransitionBatch> wire;
  actor::TransitionPublisher out;
};

/// The learner's side: every batch of `wire` through the ingest into the trainee's replay.
void ingest_all(const std::vector<msg::TransitionBatch>& wire, learner_app::Ingest* ingest, learner_app::Trainee* trainee) {
  for (const auto& b : wire) ingest->accept(b);
  std::vector<msg::EpisodeSummary> episodes;
  ingest->drain([&](const msg::AgentStep& s) { trainee->push(s); }, &episodes);
}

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

// A link that goes down: batches written but not acknowledged when the learner is unmatched are
// sent again, before the newer ones; acknowledged ones are not kept.
TEST(TransitionPublisher, sendsAgainWhatALostLearnerDidNotAcknowledge) {
  FakeLearner l;
  l.matched = true;
  bool acked = false;
  uint64_t unmatched = 0;
  auto sink = l.sink();
  sink.acknowledged = [&] { return acked; };
  sink.unmatched = [&] { return unmatched; };
  auto config = small_batches(8);
  config.confirm_grace_s = 0;  // an acknowledgment holds at the next flush if no reader was lost meanwhile
  actor::TransitionPublisher p(config, sink);
  for (uint32_t t = 0; t < 4; ++t) p.add(step_with_frame(10, t));  // batches 0, 1 written
  acked = true;
  p.flush();
  EXPECT_EQ(p.unacknowledged(), 2u);  // seen acknowledged: kept through the grace
  p.flush();
  EXPECT_EQ(p.unacknowledged(), 0u);  // confirmed: not kept
  acked = false;
  for (uint32_t t = 4; t < 8; ++t) p.add(step_with_frame(10, t));  // batches 2, 3 on a dead link
  EXPECT_EQ(p.unacknowledged(), 2u);
  acked = true;  // Fast DDS dropped the lost reader from the writer before its status counts it
  p.flush();
  l.matched = false;
  ++unmatched;   // the lease ran out
  acked = true;  // a writer without readers has "everything acknowledged": not a confirmation
  for (uint32_t t = 8; t < 10; ++t) p.add(step_with_frame(10, t));  // batch 4 held
  EXPECT_EQ(p.held(), 3u);
  EXPECT_EQ(p.resent_batches(), 2u);
  l.received.clear();
  l.matched = true;  // the link is back
  p.flush();
  ASSERT_EQ(l.received.size(), 3u);
  for (uint64_t i = 0; i < 3; ++i) EXPECT_EQ(l.received[i].sequence_number(), i + 2);
  EXPECT_EQ(p.sent_batches(), 5u);  // each batch counted once
  EXPECT_EQ(p.sent_steps(), 10u);
}

// What the fleet test compares with the learner's count: a batch is counted as sent at its first
// write. One sent again after the link went down, and then dropped from the full buffer (or still
// held when the actor stops), may have reached the learner the first time: it stays counted.
TEST(TransitionPublisher, aBatchCountsAsSentOnceEvenIfItsResendIsDropped) {
  FakeLearner l;
  l.matched = true;
  uint64_t unmatched = 0;
  auto sink = l.sink();
  sink.acknowledged = [] { return false; };  // the learner got them, the acknowledgments were lost
  sink.unmatched = [&] { return unmatched; };
  auto config = small_batches(2);
  config.actor_instance = 7;  // a process's batches: the learner tells a resend from a restart
  actor::TransitionPublisher p(config, sink);
  for (uint32_t t = 0; t < 4; ++t) p.add(step_with_frame(10, t));  // batches 0, 1 written
  ASSERT_EQ(l.received.size(), 2u);
  EXPECT_EQ(p.sent_steps(), 4u);
  l.matched = false;
  ++unmatched;
  // 0, 1 back in the queue; with 2 they overflow it (the newest, 2, is dropped), 3 pushes 0 out
  for (uint32_t t = 4; t < 8; ++t) p.add(step_with_frame(10, t));
  EXPECT_EQ(p.resent_batches(), 2u);
  EXPECT_EQ(p.held(), 2u);
  EXPECT_EQ(p.dropped(), 2u);
  EXPECT_EQ(p.sent_steps(), 4u);  // 0 and 1 went out once
  l.matched = true;
  p.flush();
  ASSERT_EQ(l.received.size(), 4u);  // 0, 1, then 1 again and 3
  EXPECT_EQ(l.received[2].sequence_number(), 1u);
  EXPECT_EQ(l.received[3].sequence_number(), 3u);
  EXPECT_EQ(p.sent_batches(), 3u);
  EXPECT_EQ(p.sent_steps(), 6u);  // what the learner keeps: 0, 1 and 3 (the second 1 is a duplicate)

  learner_app::Ingest ingest(learner_app::FrameSpec{1, 2, 5, 4.0, 5});
  for (const auto& b : l.received) ingest.accept(b);
  EXPECT_EQ(ingest.stats()["actors"]["3"]["steps"], p.sent_steps());
}

// The learner's side of the same: a resent batch it had already received is dropped as a
// duplicate, a late one fills its gap, and a new actor process (instance) counts from its first.
TEST(Ingest, dropsResentDuplicatesAndFillsLateGaps) {
  learner_app::Ingest ingest(learner_app::FrameSpec{1, 2, 5, 4.0, 5});
  auto batch = [](uint64_t seq, uint64_t instance) { return batch_1x2x5(3, seq, instance, 1); };
  for (uint64_t seq : {5, 6, 7, 6, 7, 9, 8, 10}) ingest.accept(batch(seq, 11));  // a learner that joined at 5
  auto a = ingest.stats()["actors"]["3"];
  EXPECT_EQ(a["batches"], 6);
  EXPECT_EQ(a["duplicates"], 2);
  EXPECT_EQ(a["gaps"], 0);  // 8 came late
  ingest.accept(batch(12, 11));
  EXPECT_EQ(ingest.stats()["actors"]["3"]["gaps"], 1);
  ingest.accept(batch(0, 12));  // the actor restarted: its numbers start again
  ingest.accept(batch(1, 12));
  a = ingest.stats()["actors"]["3"];
  EXPECT_EQ(a["batches"], 9);
  EXPECT_EQ(a["duplicates"], 2);
  EXPECT_EQ(ingest.stats()["duplicates"], 2);
}

// issue 23, items 5 and 8: forged batches cannot make real ones duplicates, forged summaries
// cannot end a run
TEST(Ingest, forgedSequencesAndSummariesNeitherDropRealDataNorCountEpisodes) {
  learner_app::Ingest ingest(learner_app::FrameSpec{1, 2, 5, 4.0, 5});
  const auto batch = batch_1x2x5;
  for (uint64_t seq = 0; seq < 10; ++seq) ingest.accept(batch(1, seq, 77, 2));
  ingest.accept(batch(1, 0, 99, 0));  // the hijack: an empty batch of a new instance...
  ingest.accept(batch(1, 10 + (uint64_t{1} << 40), 77, 1));  // ...then the real instance far ahead
  ingest.accept(batch(1, 5, 55, 1));  // another instance does not reset the real one's count
  for (uint64_t seq = 10; seq < 20; ++seq) ingest.accept(batch(1, seq, 77, 2));
  auto a = ingest.stats()["actors"]["1"];
  EXPECT_EQ(a["duplicates"], 0) << "no real batch dropped";
  EXPECT_EQ(a["steps"], 41);  // 40 real, 1 of instance 55
  EXPECT_EQ(ingest.rejections().of("batch_empty"), 1u);
  EXPECT_EQ(ingest.rejections().of("batch_sequence_jump"), 1u);
  // a forged first batch far above the real numbers: the real ones restart the count, none dropped
  ingest.accept(batch(2, uint64_t{1} << 40, 5, 1));
  for (uint64_t seq = 0; seq < 3; ++seq) ingest.accept(batch(2, seq, 5, 1));
  EXPECT_EQ(ingest.stats()["actors"]["2"]["steps"], 4);
  EXPECT_EQ(ingest.stats()["actors"]["2"]["duplicates"], 0);

  // 600 summaries: of an actor whose transitions never came, and of a real actor beyond its steps
  msg::EpisodeSummary e;
  e.scenario("highway");
  e.length(1);
  e.actor(42);
  for (int i = 0; i < 300; ++i) ingest.accept(e);
  e.actor(1);
  for (int i = 0; i < 300; ++i) ingest.accept(e);
  EXPECT_EQ(ingest.stats()["episodes"], 41) << "one policy step per AV step received from actor 1, at most";
  EXPECT_GE(ingest.rejections().of("summary_unbacked"), 300u);
  // a held summary is taken once its actor's transitions back it
  ingest.accept(batch(1, 20, 77, 5));
  EXPECT_EQ(ingest.stats()["episodes"], 46);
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
  // no "approach": the vfn preset (docs/approaches.md)
  EXPECT_EQ(c.approach, "vfn");
  EXPECT_EQ(c.learner.rebalance.crash_share, 0.25);
  EXPECT_EQ(c.learner.rebalance.crash_steps_before, 3);
  EXPECT_TRUE(c.safety.enabled);
  EXPECT_EQ(c.safety.look_ahead, "gp-indirect");
  EXPECT_TRUE(c.learner.dqn.double_dqn);
  const auto plain = read({{"approach", "conv3d-dqn"}});
  EXPECT_EQ(plain.learner.rebalance.crash_share, 0.0);
  EXPECT_FALSE(plain.safety.enabled);
  EXPECT_FALSE(plain.learner.dqn.double_dqn);
  const auto safe = read({{"approach", "safe-dqn"}});
  EXPECT_TRUE(safe.safety.enabled);
  EXPECT_EQ(safe.safety.look_ahead, "cs");
  // a value the file gives wins over the preset's
  const auto mine = read({{"approach", "safe-dqn"}, {"safety", {{"look_ahead", "gp-indirect"}, {"safe_th_s", 2}}}});
  EXPECT_EQ(mine.safety.look_ahead, "gp-indirect");
  EXPECT_EQ(mine.safety.safe_th_s, 2);
  EXPECT_TRUE(mine.safety.enabled);
  const auto vfnp = read({{"approach", "vfn-p"}});
  EXPECT_TRUE(vfnp.prediction.enabled);
  EXPECT_EQ(vfnp.safety.look_ahead, "hpn-gp");
  EXPECT_EQ(fleet::network_shape(vfnp).frames, 3 + 4);
  EXPECT_NE(error_of({{"approach", "vfm"}}).find("approach"), std::string::npos);
  EXPECT_NE(error_of({{"safety", {{"safe_th", 3}}}}).find("safety.safe_th"), std::string::npos);
  const auto r = read({{"learner", {{"rebalance", {{"crash_share", 0.3}, {"crash_steps_before", 5}}}}}});
  EXPECT_EQ(r.learner.rebalance.crash_share, 0.3);
  EXPECT_EQ(r.learner.rebalance.crash_steps_before, 5);
  EXPECT_NE(error_of({{"learner", {{"rebalance", {{"crash_share", 0.96}}}}}}).find("learner.rebalance.crash_share"),
            std::string::npos);
  EXPECT_NE(error_of({{"learner", {{"rebalance", {{"crash_steps_before", 101}}}}}}).find("crash_steps_before"),
            std::string::npos);
}

TEST(FleetConfig, theBaselinePresetsPickTheirNetworkAndAlgorithm) {
  const auto c2 = read({{"approach", "conv2d-dqn"}});
  EXPECT_EQ(c2.learner.network, "conv2d");
  EXPECT_EQ(c2.learner.algorithm, "dqn");
  EXPECT_FALSE(c2.learner.dqn.double_dqn);
  EXPECT_EQ(c2.learner.rebalance.crash_share, 0.0);
  EXPECT_FALSE(c2.safety.enabled);
  const nets::NetworkShape s2 = fleet::network_shape(c2);
  EXPECT_EQ(s2.frames, 1);  // the current frame only
  EXPECT_EQ(s2.trunk, nets::Trunk::kConv2d);
  EXPECT_EQ(s2.head, nets::Head::kQ);
  const auto a2c = read({{"approach", "conv3d-a2c"}});
  EXPECT_EQ(a2c.learner.network, "conv3d");
  EXPECT_EQ(a2c.learner.algorithm, "a2c");
  EXPECT_FALSE(a2c.safety.enabled);
  EXPECT_EQ(a2c.learner.publish_every, 1);
  EXPECT_EQ(a2c.learner.phase_updates, 1);
  const nets::NetworkShape sa = fleet::network_shape(a2c);
  EXPECT_EQ(sa.frames, fleet::network_shape(read({{"approach", "conv3d-dqn"}})).frames);
  EXPECT_EQ(sa.head, nets::Head::kActorCritic);
  EXPECT_EQ(a2c.learner.a2c.n_steps, 5);
  EXPECT_EQ(a2c.learner.a2c.max_policy_lag, 2);
  // the keys, validated; a file's value wins over the preset's
  const auto mine = read({{"approach", "conv3d-a2c"},
                          {"learner", {{"network", "conv2d"}, {"a2c", {{"n_steps", 3}, {"entropy_coef", 0.05}}}}}});
  EXPECT_EQ(fleet::network_shape(mine).trunk, nets::Trunk::kConv2d);
  EXPECT_EQ(mine.learner.a2c.n_steps, 3);
  EXPECT_EQ(mine.learner.a2c.entropy_coef, 0.05);
  EXPECT_NE(error_of({{"learner", {{"network", "conv4d"}}}}).find("learner.network"), std::string::npos);
  EXPECT_NE(error_of({{"learner", {{"algorithm", "ppo"}}}}).find("learner.algorithm"), std::string::npos);
  EXPECT_NE(error_of({{"learner", {{"a2c", {{"n_step", 3}}}}}}).find("learner.a2c.n_step"), std::string::npos);
  EXPECT_NE(error_of({{"learner", {{"a2c", {{"max_policy_lag", -1}}}}}}).find("max_policy_lag"), std::string::npos);
  EXPECT_NE(error_of({{"learner", {{"a2c", {{"batch_size", 64}, {"buffer_capacity", 10}}}}}}).find("buffer_capacity"),
            std::string::npos);
  // the HPN's predicted frames are built for the conv3d DQN only
  EXPECT_NE(error_of({{"approach", "conv3d-a2c"}, {"prediction", {{"enabled", true}}}}).find("prediction.enabled"),
            std::string::npos);
  EXPECT_NE(error_of({{"approach", "conv2d-dqn"}, {"prediction", {{"enabled", true}}}}).find("prediction.enabled"),
            std::string::npos);
}

TEST(PolicyRunner, anActorCriticSamplesItsActionsFromTheSoftmaxOfItsLogits) {
  // logits ln(1, 2, 3, 4, 10): pi = (1, 2, 3, 4, 10) / 20; epsilon has no part in it
  const float logits[5] = {0.0f, std::log(2.0f), std::log(3.0f), std::log(4.0f), std::log(10.0f)};
  RandomStream rng(17, 3);
  std::array<int, 5> first{};
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto order = safety::sampled_order(logits, rng);
    ++first[static_cast<size_t>(order[0])];
    std::array<int, 5> seen{};
    for (auto a : order) ++seen[static_cast<size_t>(a)];
    for (int c : seen) ASSERT_EQ(c, 1);  // a permutation: every action proposed once
  }
  const double want[5] = {0.05, 0.10, 0.15, 0.20, 0.50};
  for (int a = 0; a < 5; ++a) EXPECT_NEAR(first[static_cast<size_t>(a)] / static_cast<double>(n), want[a], 0.012) << a;
}

TEST(FleetConfig, aTypoInAnySectionNamesTheFileTheKeyAndWhatIsKnown) {
  for (const auto& [doc, key] : std::vector<std::pair<nlohmann::json, std::string>>{
           {{{"fleet", {{"actorz", 2}}}}, "fleet.actorz"},
           {{{"learner", {{"prefil", 10}}}}, "learner.prefil"},
           {{{"learner", {{"dqn", {{"gama", 0.9}}}}}}, "learner.dqn.gama"},
           {{{"learner", {{"rebalance", {{"crash_shares", 0.1}}}}}}, "learner.rebalance.crash_shares"},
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

// Summed VelocityMap layers go above 1 where a vehicle is drawn over a lane marking. From the
// actor's step recorder through its publisher, the learner's ingest and its replay, nothing above 1
// may be lost: every sampled s_t equals the environment's frame within the code's resolution.
TEST(FrameCodecEndToEnd, summedLayersReachTheReplayWhole) {
  // Generate
  const nlohmann::json root = {{"observation", {{"preset", "fast"}, {"layers", "summed"}}},
                               {"highway", {{"n_avs", 2}, {"n_hvs", 6}}},
                               {"learner", {{"prefill", 1}, {"replay_capacity", 64}}}};
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "summed.json");
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  env.reset(3);
  const auto& oc = fc.env.observation;
  learner_app::Trainee trainee(fc);
  learner_app::Ingest ingest(trainee.frame_spec());
  std::map<std::pair<uint64_t, uint32_t>, std::vector<float>> sent;  // (stream, t) -> s_t as floats
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kLaneLeft);
  std::vector<int> online(env.agent_count(), 1);
  for (int step = 0; step < 8 && !env.episode_done(); ++step) {
    for (int k = 0; k < env.agent_count(); ++k) {
      const float* f = env.vm_frame(k, 0);
      sent[{actor::stream_key(0, 0, k, 0), static_cast<uint32_t>(env.simulation().steps())}].assign(f, f + oc.frame_floats());
    }
    recorder.before(env, 0, 0, actions);
    env.step(actions.data());
    recorder.after(env, online, policy, &out);
  }
  out.close_batch();
  ingest_all(wire, &ingest, &trainee);
  // Check
  ASSERT_EQ(ingest.rejected(), 0u);
  ASSERT_GT(trainee.replay.sampleable(), 0u);
  EXPECT_EQ(trainee.replay.stats().clipped_values, 0u);
  learner::Batch batch;
  RandomStream rng(1);
  ASSERT_TRUE(trainee.replay.sample(256, rng, &batch));
  const size_t ff = oc.frame_floats();
  size_t above_one = 0;
  for (int i = 0; i < batch.size; ++i) {
    const auto& want = sent.at({batch.info[i].stream, static_cast<uint32_t>(batch.info[i].t)});
    const float* got = batch.states.data() + (static_cast<size_t>(i) * shape.frames + shape.frames - 1) * ff;
    for (size_t j = 0; j < ff; ++j) {
      above_one += want[j] > 1.0f;
      ASSERT_NEAR(got[j], want[j], codec.value_max() / 510 + 1e-6) << "sample " << i << " pixel " << j;
    }
  }
  EXPECT_GT(above_one, 0u) << "no sampled frame had a value above 1";
}

namespace {
/// The chunks of `blob` as the learner's broadcaster writes them.
std::vector<msg::WeightsChunk> chunks_of(const std::vector<uint8_t>& blob, uint8_t model, int64_t version,
                                         uint64_t instance = 11) {
  const net::ChunkSplitter split(blob, 100);
  std::vector<msg::WeightsChunk> out;
  for (uint32_t c = 0; c < split.chunks(); ++c) {
    msg::WeightsChunk m;
    m.model(model);
    m.version(version);
    m.chunk(c);
    m.chunks(split.chunks());
    m.total_bytes(split.total_bytes());
    m.checksum(split.checksum());
    m.learner_instance(instance);
    const auto [p, n] = split.chunk(c);
    m.bytes().assign(p, p + n);
    out.push_back(m);
  }
  return out;
}
msg::Schedule schedule_of(uint64_t instance) {
  msg::Schedule s;
  s.learner_instance(instance);
  return s;
}
/// A contract of 3 AV slots, and the announcement of a learner instance that trains it.
fleet::FleetContract contract3() {
  fleet::FleetContract k;
  k.approach = "vfn";
  k.network = nets::NetworkShape{4, 3, 32, 128, 5};
  k.slots = 3;
  return k;
}
msg::LearnerAnnouncement announcement_of(uint64_t instance, int64_t version, const fleet::FleetContract& k = contract3()) {
  msg::LearnerAnnouncement a;
  a.learner_instance(instance);
  a.host("test");
  a.version(version);
  a.hpn_version(-1);
  fleet::write_contract(k, &a);
  return a;
}
}  // namespace

// issue 23, item 10: chunks announcing 1 GiB each, before any announcement, took an actor to 3.6 GB
TEST(WeightsInbox, boundsBlobsByTheActorsOwnNetworkWhateverAnAnnouncementSays) {
  actor::WeightsInbox inbox(contract3());
  inbox.bound_blob_bytes(1, 1000);
  std::vector<uint8_t> out;
  msg::WeightsChunk big = chunks_of(std::vector<uint8_t>(300, 4), 1, 5, 21)[0];
  big.total_bytes(uint64_t{1} << 30);
  big.chunks(1u << 20);
  inbox.add_chunk(big);
  EXPECT_EQ(inbox.rejections().of("weights_size"), 1u) << "refused before any announcement, nothing allocated";
  msg::LearnerAnnouncement a = announcement_of(21, 7);
  a.max_weights_bytes(uint64_t{1} << 30);  // the announcement cannot lift the actor's own bound
  inbox.add_announcement(a, 0.0, 1);
  for (const auto& c : chunks_of(std::vector<uint8_t>(5000, 4), 1, 8, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
  EXPECT_GE(inbox.rejections().of("weights_size"), 2u);
  for (const auto& c : chunks_of(std::vector<uint8_t>(300, 4), 1, 9, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 9) << "a blob within the bound arrives";
}

// issue 23, item 7: the version ceiling follows what was announced and verified, not one announcement
TEST(WeightsInbox, aForgedAnnouncementOrAnUnloadableBlobCannotFreezeThePolicy) {
  actor::WeightsInbox inbox(contract3());
  std::vector<uint8_t> blob(300, 4), out;
  inbox.add_announcement(announcement_of(21, 7), 0.0, 1);
  inbox.add_announcement(announcement_of(21, int64_t{1} << 60), 0.5, 1);  // the real instance, a huge version
  EXPECT_EQ(inbox.rejections().of("announcement_version"), 1u);
  for (const auto& c : chunks_of(blob, 1, int64_t{1} << 59, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1) << "the ceiling did not move";
  // garbage with its own valid checksum, within the lead: taken, fails to load, forgotten
  for (const auto& c : chunks_of(blob, 1, 7 + 999, 21)) inbox.add_chunk(c);
  ASSERT_EQ(inbox.take_weights(1, &out), 1006);
  inbox.loaded(1, 1006, false);
  EXPECT_EQ(inbox.rejections().of("weights_unloadable"), 1u);
  for (const auto& c : chunks_of(blob, 1, 8, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 8) << "the real versions below it are taken again";
  inbox.loaded(1, 8, true);
  EXPECT_LT(inbox.known_version(), 1006) << "the policy lag does not count from the forged version";
  inbox.add_announcement(announcement_of(21, 9), 1.0, 1);  // the real learner's next announcement
  EXPECT_EQ(inbox.known_version(), 9);
}

TEST(WeightsInbox, assemblesEachModelAndAcceptsARestartedLearnersVersions) {
  actor::WeightsInbox inbox(contract3());
  std::vector<uint8_t> a(350, 1), b(120, 2), out;
  inbox.add_announcement(announcement_of(11, 40), 0.0, 1);
  inbox.add_schedule(schedule_of(11));
  for (const auto& c : chunks_of(a, 1, 40)) inbox.add_chunk(c);
  for (const auto& c : chunks_of(b, 2, 40)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 40);
  EXPECT_EQ(out, a);
  EXPECT_EQ(inbox.take_weights(2, &out), 40);
  EXPECT_EQ(out, b);
  EXPECT_EQ(inbox.take_weights(1, &out), -1);  // nothing new
  // an older version of the same learner is stale
  for (const auto& c : chunks_of(b, 1, 39)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
  // a restarted learner (new instance, the old one's writer gone) numbers from its checkpoint: accepted
  inbox.add_announcement(announcement_of(12, 3), 1.0, 1);
  inbox.add_schedule(schedule_of(12));
  for (const auto& c : chunks_of(b, 1, 3, 12)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 3);
  EXPECT_EQ(out, b);
  // a corrupted chunk is counted, not delivered; the HPN (model 0, VFN+P) has its own stream
  auto bad = chunks_of(a, 1, 4, 12);
  bad[1].bytes()[5] ^= 1;
  for (const auto& c : bad) inbox.add_chunk(c);
  for (const auto& c : chunks_of(a, 0, 5, 12)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
  EXPECT_EQ(inbox.take_weights(0, &out), 5);
  EXPECT_EQ(out, a);
  EXPECT_EQ(inbox.rejections().of("weights_checksum"), 1u);
  EXPECT_EQ(inbox.completed(1), 2u);
  EXPECT_EQ(inbox.completed(0), 1u);
  // a model id beyond the three is ignored
  for (auto c : chunks_of(a, 1, 6, 12)) {
    c.model(7);
    inbox.add_chunk(c);
  }
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
}

// The crash flag from the environment to the replay: the step recorder sets AgentStep::crashed on
// the step on which an AV crashed (and on no other), and the learner's ingest and trainee pass it
// to the replay, which marks that step and learner.rebalance.crash_steps_before steps before it.
TEST(CrashFlag, travelsFromTheStepRecorderToTheReplay) {
  // Generate: every AV always accelerates, over seeds until AVs have crashed
  const nlohmann::json root = {{"observation", {{"preset", "fast"}}},
                               {"highway", {{"n_avs", 4}, {"n_hvs", 16}}},
                               {"learner", {{"prefill", 1}, {"replay_capacity", 4096},
                                            {"rebalance", {{"crash_share", 0.5}, {"crash_steps_before", 2}}}}}};
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "crash.json");
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kFaster);
  std::vector<int> online(env.agent_count(), 1);
  int crashed_avs = 0;
  for (uint64_t seed = 0; seed < 20 && crashed_avs < 2; ++seed) {
    env.reset(seed);
    while (!env.episode_done()) {
      recorder.before(env, 0, seed, actions);
      env.step(actions.data());
      recorder.after(env, online, policy, &out);
    }
    for (int k = 0; k < env.agent_count(); ++k) crashed_avs += env.agent(k).crashed;
  }
  out.close_batch();
  ASSERT_GE(crashed_avs, 1) << "no AV crashed in 20 episodes";
  // Check: one crashed step per crashed AV, each terminal
  size_t flagged = 0, want_marked = 0;
  for (const auto& b : wire)
    for (const auto& s : b.steps()) {
      if (!s.crashed()) continue;
      ++flagged;
      EXPECT_TRUE(s.done());
      want_marked += 1 + std::min<size_t>(s.t(), 2);
    }
  EXPECT_EQ(flagged, static_cast<size_t>(crashed_avs));
  learner_app::Trainee trainee(fc);
  learner_app::Ingest ingest(trainee.frame_spec());
  ingest_all(wire, &ingest, &trainee);
  ASSERT_EQ(ingest.rejected(), 0u);
  ASSERT_LT(trainee.replay.size(), 4096u);  // nothing evicted
  EXPECT_EQ(trainee.replay.crash_related(), want_marked);
  learner::Batch batch;
  RandomStream rng(2);
  size_t crash_drawn = 0;
  for (int k = 0; k < 32; ++k) {
    ASSERT_TRUE(trainee.replay.sample(64, rng, &batch));
    for (const auto& info : batch.info) crash_drawn += info.crash;
  }
  EXPECT_NEAR(crash_drawn / 2048.0, 0.5, 0.05);  // learner.rebalance.crash_share
}

// The on-policy path from the actor's recorder through the ingest into the A2C learner: steps of
// an actor without weights (policy version -1) are refused and counted, the same steps as if
// chosen by version 0 train, each sample once, and the learner's weights run in QPolicy.
// issue 24: one algorithm interface, one factory that reads learner.algorithm
TEST(Algorithm, eachApproachGetsItsFamilyFromTheOneFactory) {
  for (const char* approach : {"conv2d-dqn", "conv3d-a2c", "conv3d-dqn", "safe-dqn", "vfn", "vfn-p"}) {
    const nlohmann::json root = {{"approach", approach}, {"highway", {{"n_avs", 2}, {"n_hvs", 4}}}};
    const fleet::FleetConfig fc = fleet::read_fleet_config(root, "a.json");
    const bool on_policy = std::string(approach) == "conv3d-a2c";
    EXPECT_EQ(learner_app::algorithm_replays(fc), !on_policy) << approach;
    learner_app::Trainee t(fc);
    EXPECT_EQ(t.limiter.enabled(), !on_policy && fc.learner.samples_per_insert > 0) << approach << ": the rate limiter paces replays only";
    if (on_policy) {
      EXPECT_EQ(t.replay.capacity(), 1u) << "A2C keeps no replay";
      EXPECT_EQ(t.held_capacity(), static_cast<size_t>(fc.learner.a2c.buffer_capacity));
    } else {
      EXPECT_EQ(t.held_capacity(), static_cast<size_t>(fc.learner.replay_capacity)) << approach;
    }
    EXPECT_EQ(t.trainer.updates(), 0);
    EXPECT_EQ(t.train_once(0), learner_app::Trainee::Step::kNone) << approach << ": no data, no update";
    // the network head comes from the family's row, the same for every process
    EXPECT_EQ(fleet::network_shape(fc).head, on_policy ? nets::Head::kActorCritic : nets::Head::kQ) << approach;
    EXPECT_EQ(learner::algorithm_family(fc.learner.algorithm).head, fleet::network_shape(fc).head) << approach;
  }
  EXPECT_THROW(learner::algorithm_family("ppo"), std::invalid_argument);
  EXPECT_EQ(learner::algorithm_names(), (std::vector<std::string>{"dqn", "a2c"}));
  try {
    fleet::read_fleet_config(nlohmann::json{{"learner", {{"algorithm", "ppo"}}}}, "a.json");
    ADD_FAILURE() << "an unknown learner.algorithm was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'ppo'"), std::string::npos) << e.what();
  }
}

TEST(OnPolicyTrainee, trainsOnFreshStepsOnlyAndCountsTheStaleOnes) {
  const nlohmann::json root = {{"approach", "conv3d-a2c"},
                               {"highway", {{"n_avs", 2}, {"n_hvs", 4}}},
                               {"learner", {{"a2c", {{"batch_size", 8}, {"n_steps", 2}}}}}};
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "a2c.json");
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  ASSERT_EQ(shape.head, nets::Head::kActorCritic);
  env.reset(5);
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kIdle);
  std::vector<int> online(env.agent_count(), 1);
  for (int step = 0; step < 8 && !env.episode_done(); ++step) {
    recorder.before(env, 0, 0, actions);
    env.step(actions.data());
    recorder.after(env, online, policy, &out);
  }
  out.close_batch();
  ASSERT_EQ(policy.online_version(), -1);  // no weights: every step says -1
  learner_app::Trainee stale(fc);
  learner_app::Ingest ingest(stale.frame_spec());
  ingest_all(wire, &ingest, &stale);
  ASSERT_EQ(ingest.rejected(), 0u);
  EXPECT_EQ(stale.train_once(0), learner_app::Trainee::Step::kNone);
  nlohmann::json st = stale.algorithm_stats();
  EXPECT_GT(st["a2c_samples"].get<uint64_t>(), 8u);
  EXPECT_EQ(st["a2c_stale_dropped"], st["a2c_samples"]);
  EXPECT_EQ(st["a2c_used"], 0u);
  EXPECT_EQ(stale.trainer.updates(), 0);

  for (auto& b : wire)
    for (auto& s : b.steps()) s.policy_version(0);
  learner_app::Trainee fresh(fc);
  learner_app::Ingest ingest2(fresh.frame_spec());
  ingest_all(wire, &ingest2, &fresh);
  ASSERT_EQ(fresh.train_once(0), learner_app::Trainee::Step::kUpdated);
  EXPECT_EQ(fresh.trainer.updates(), 1);
  st = fresh.algorithm_stats();
  EXPECT_EQ(st["a2c_used"], 8u);
  EXPECT_EQ(st["a2c_stale_dropped"], 0u);
  EXPECT_EQ(fresh.train_once(3), learner_app::Trainee::Step::kNone);  // three versions later the rest is stale (lag 2)
  EXPECT_EQ(fresh.algorithm_stats()["a2c_stale_dropped"], st["a2c_ready"]);
  nets::QPolicy q(shape, "cpu");
  q.load_weights(fresh.trainer.online_weights());
  EXPECT_EQ(q.version(), 1);
}

TEST(StepRecorder, aMaskedActionBecomesAnUnsafeTransitionWithRUnsafeInTheReplay) {
  // Paper Algorithm 4: each action the prioritizer masked is stored as (s_t, a, r_unsafe, no next
  // state), beside the step's real transition, and the replay samples it as terminal.
  const auto root = nlohmann::json::parse(R"({"approach": "safe-dqn", "scenario": "highway",
      "highway": {"n_avs": 2, "n_hvs": 4}, "reward": {"r_unsafe": -7},
      "learner": {"replay_capacity": 256, "prefill": 1}})");
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "masked.json");
  ASSERT_TRUE(fc.safety.enabled);
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  env.reset(3);
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kIdle);
  std::vector<safety::SafeChoice> choices(env.agent_count());
  for (auto& c : choices) {
    c.action = sim::MetaAction::kIdle;
    c.masked = {sim::MetaAction::kFaster, sim::MetaAction::kLaneLeft};
  }
  const uint32_t t = static_cast<uint32_t>(env.simulation().steps());
  recorder.before(env, 0, 0, actions, choices);
  env.step(actions.data());
  const std::vector<int> online(env.agent_count(), 1);
  EXPECT_EQ(recorder.after(env, online, policy, &out), 3u * env.agent_count());
  out.close_batch();
  std::vector<msg::AgentStep> steps;
  for (const auto& b : wire)
    for (const auto& s : b.steps()) steps.push_back(s);
  ASSERT_EQ(steps.size(), 3u * env.agent_count());
  for (int k = 0; k < env.agent_count(); ++k) {
    const msg::AgentStep* real = nullptr;
    std::vector<const msg::AgentStep*> unsafe;
    for (const auto& s : steps) {
      if (s.agent() != k) continue;
      (s.unsafe() ? unsafe.push_back(&s) : void(real = &s));
    }
    ASSERT_NE(real, nullptr);
    ASSERT_EQ(unsafe.size(), 2u);
    EXPECT_EQ(unsafe[0]->action(), static_cast<uint8_t>(sim::MetaAction::kFaster));
    EXPECT_EQ(unsafe[1]->action(), static_cast<uint8_t>(sim::MetaAction::kLaneLeft));
    for (const auto* u : unsafe) {
      EXPECT_FLOAT_EQ(u->reward(), -7.0f);
      EXPECT_FALSE(u->done());
      EXPECT_EQ(u->t(), t);
      EXPECT_EQ(u->stream(), real->stream());
      EXPECT_EQ(u->frame(), real->frame()) << "s_t of the masked action is the step's frame";
    }
    EXPECT_EQ(real->action(), static_cast<uint8_t>(sim::MetaAction::kIdle));
    EXPECT_NE(real->reward(), -7.0f);
  }
  // Through the learner's ingest into the replay: the unsafe ones are sampleable at once, as terminal.
  learner_app::Trainee trainee(fc);
  learner_app::Ingest ingest(trainee.frame_spec());
  ingest_all(wire, &ingest, &trainee);
  ASSERT_EQ(ingest.rejected(), 0u);
  EXPECT_EQ(trainee.replay.sampleable(), 2u * env.agent_count()) << "real transitions wait for their next frame";
  learner::Batch batch;
  RandomStream rng(2);
  ASSERT_TRUE(trainee.replay.sample(64, rng, &batch));
  for (int i = 0; i < batch.size; ++i) {
    EXPECT_TRUE(batch.info[i].unsafe);
    EXPECT_FLOAT_EQ(batch.rewards[i], -7.0f);
    EXPECT_EQ(batch.dones[i], 1.0f);
  }
}

TEST(PolicyRunner, withAPrioritizerEveryActionIsTheSafeChoice) {
  const auto root = nlohmann::json::parse(R"({"approach": "vfn", "highway": {"n_avs": 3, "n_hvs": 8}})");
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "vfn.json");
  ASSERT_EQ(fc.safety.look_ahead, "gp-indirect");
  env::MultiAgentEnv env(fc.env);
  const auto& oc = fc.env.observation;
  const nets::NetworkShape shape{oc.channels(), env.history_length(), oc.height, oc.width, sim::kActionCount};
  actor::PolicyRunner policy(shape, "cpu", 0);
  safety::SafetyPrioritizer prioritizer(fc.safety);
  RandomStream rng(4);
  std::vector<sim::MetaAction> actions;
  std::vector<int> online;
  std::vector<safety::SafeChoice> choices;
  int masked = 0;
  for (uint64_t seed = 0; seed < 3; ++seed) {
    env.reset(seed);
    while (!env.episode_done()) {
      policy.choose(env, 0, 1.0, rng, &actions, &online, &prioritizer, &choices);
      ASSERT_EQ(choices.size(), static_cast<size_t>(env.agent_count()));
      for (int k = 0; k < env.agent_count(); ++k) {
        if (env.agent(k).done) continue;
        EXPECT_EQ(actions[k], choices[k].action);
        masked += static_cast<int>(choices[k].masked.size());
        for (const auto a : choices[k].masked) EXPECT_NE(a, choices[k].action);
      }
      env.step(actions.data());
    }
  }
  EXPECT_GT(masked, 0) << "random proposals on the highway are sometimes unsafe";
}

// issue 26: one AV's view for foresight-monitor's page, only while watched
TEST(AvWatch, sendsTheWatchedAvsViewWhileARequestHoldsWithThePredictionBesideTheFramesThatCame) {
  const auto root = nlohmann::json::parse(R"({"approach": "vfn-p", "highway": {"n_avs": 2, "n_hvs": 6}})");
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "vfn-p.json");
  ASSERT_TRUE(fc.prediction.enabled);
  const int m = fc.prediction.horizon_steps;
  env::MultiAgentEnv env(fc.env);
  actor::PolicyRunner policy(fleet::network_shape(fc), "cpu", 0);
  policy.enable_prediction(std::make_unique<predictor::HybridPredictiveNetwork>(fleet::hpn_shape(fc)),
                           std::make_unique<predictor::EnvChain>(m, 1.0 / fc.env.scenario.policy_frequency, fc.safety.gp));
  policy.use_initial_weights(0);
  auto prioritizer = policy.make_prioritizer(fc.safety);
  const FrameCodec codec(fc.env.observation.frame_value_max());
  actor::AvWatch watch(7, codec, m);
  std::vector<msg::AvView> views;
  watch.send_to([&](const msg::AvView& v) { views.push_back(v); });
  RandomStream rng(3);
  std::vector<sim::MetaAction> actions;
  std::vector<int> online;
  std::vector<safety::SafeChoice> choices;
  env.reset(11);
  double now = 100;
  EXPECT_FALSE(watch.watched(now)) << "nobody watching: nothing to record";
  msg::WatchRequest r;
  r.actor(6);  // another actor's request
  r.slot(1);
  r.lease_s(3);
  watch.request(r, now);
  EXPECT_FALSE(watch.watched(now));
  r.actor(7);
  r.lease_s(1000);  // capped
  watch.request(r, now);
  EXPECT_TRUE(watch.watched(now + actor::AvWatch::kMaxLeaseS - 0.1));
  EXPECT_FALSE(watch.watched(now + actor::AvWatch::kMaxLeaseS + 0.1));
  std::vector<std::vector<uint8_t>> frames;  // AV 1's frame at each step, in the frame code
  for (int step = 0; step < m + 3 && !env.episode_done(); ++step, now += 0.3) {
    policy.choose(env, 0, 0.0, rng, &actions, &online, prioritizer.get(), &choices);
    watch.record(now, env, 0, policy, actions, online, choices);
    frames.emplace_back(fc.env.observation.frame_floats());
    codec.encode(env.vm_frame(1, 0), frames.back().size(), frames.back().data());
    env.step(actions.data());
  }
  ASSERT_GE(views.size(), 3u) << "at most one view per 0.5 s";
  EXPECT_LE(views.size(), static_cast<size_t>(m + 3) / 2 + 1);
  for (const msg::AvView& v : views) {
    EXPECT_EQ(v.actor(), 7u);
    EXPECT_EQ(v.slot(), 1);
    EXPECT_EQ(monitor::view_problem(v), "") << "the monitor takes it";
    ASSERT_EQ(v.q().size(), 5u) << "the untrained network's Q-values";
    EXPECT_TRUE(v.prioritized());
    EXPECT_EQ(v.checked()[v.action()], 1) << "the action taken was checked";
    EXPECT_EQ(v.masked()[v.action()], 0);
    EXPECT_EQ(v.frame(), frames[v.t() - views.front().t()]) << "the frame of its step";
  }
  const msg::AvView& last = views.back();
  ASSERT_EQ(last.predicted().size(), static_cast<size_t>(m) * fc.env.observation.frame_floats())
      << "after M watched steps: the chain's M frames";
  EXPECT_EQ(last.predicted_at(), last.t() - static_cast<uint32_t>(m));
  const size_t frame = fc.env.observation.frame_floats();
  for (int i = 0; i < m; ++i) {  // the frames that came after the prediction, in order
    const auto& came = frames[last.predicted_at() + 1 + static_cast<uint32_t>(i) - views.front().t()];
    EXPECT_TRUE(std::equal(came.begin(), came.end(), last.arrived().begin() + static_cast<long>(i * frame))) << "frame " << i;
  }
  // a slot the environment does not have: nothing
  r.slot(9);
  watch.request(r, now);
  const size_t before = views.size();
  policy.choose(env, 0, 0.0, rng, &actions, &online, prioritizer.get(), &choices);
  watch.record(now + 5, env, 0, policy, actions, online, choices);
  EXPECT_EQ(views.size(), before);
}

// issue 12, item 11: poisoned values at the boundary
TEST(Boundary, aNanEpsilonScheduleANonFiniteSummaryAndAPrefillAboveTheCapacityAreRefused) {
  actor::WeightsInbox inbox(contract3());
  inbox.add_announcement(announcement_of(1, 0), 0.0, 1);
  msg::Schedule s = schedule_of(1);
  s.epsilon(0.3f);
  inbox.add_schedule(s);
  msg::Schedule poisoned = schedule_of(1);
  poisoned.epsilon(std::numeric_limits<float>::quiet_NaN());
  inbox.add_schedule(poisoned);
  msg::Schedule got;
  ASSERT_TRUE(inbox.schedule(&got));
  EXPECT_FLOAT_EQ(got.epsilon(), 0.3f) << "the NaN schedule was ignored";
  EXPECT_EQ(inbox.rejections().of("schedule_epsilon"), 1u);

  learner_app::EpisodeLog log("");
  msg::EpisodeSummary e;
  e.crashed(true);
  e.dt_av(100);
  log.add(e, 1.0, 0, 0);
  e.dt_av(std::numeric_limits<float>::infinity());
  log.add(e, 2.0, 0, 0);
  e.dt_av(50);
  e.mean_return(std::numeric_limits<float>::quiet_NaN());
  log.add(e, 3.0, 0, 0);
  EXPECT_EQ(log.non_finite(), 2u);
  EXPECT_DOUBLE_EQ(log.recent().mean_dt(), 100.0);

  EXPECT_NE(error_of({{"learner", {{"replay_capacity", 100}, {"prefill", 101}}}}).find("learner.prefill"), std::string::npos);
  EXPECT_EQ(read({{"learner", {{"replay_capacity", 100}}}}).learner.prefill, 100) << "the default prefill fits the capacity";
}

// issue 12, items 3, 7, 9: the actor's side of the handshake and its checks of weights and schedules
TEST(Handshake, anActorFollowsOneLearnerAndRefusesForgedVersionsOtherInstancesAndBadSlots) {
  actor::WeightsInbox inbox(contract3());
  std::vector<uint8_t> blob(300, 4), out;
  // the learner's first broadcast may arrive before its announcement: kept, delivered once it comes
  for (const auto& c : chunks_of(blob, 1, 7, 21)) inbox.add_chunk(c);
  EXPECT_FALSE(inbox.learner_fits());
  EXPECT_EQ(inbox.take_weights(1, &out), -1) << "no weights of an unannounced learner";
  inbox.add_announcement(announcement_of(21, 7), 0.0, 1);
  EXPECT_TRUE(inbox.learner_fits());
  EXPECT_EQ(inbox.take_weights(1, &out), 7);
  // item 3: one forged blob of version 2^60 froze every actor's policy; it is refused now
  for (const auto& c : chunks_of(blob, 1, int64_t{1} << 60, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
  EXPECT_EQ(inbox.rejections().of("weights_version"), 3u);  // each of its 3 chunks
  for (const auto& c : chunks_of(blob, 1, 8, 21)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 8) << "the real versions still arrive";
  // item 7: a second learner on the domain: its announcement, weights and schedule are refused
  inbox.add_announcement(announcement_of(22, 500), 1.0, 2);
  for (const auto& c : chunks_of(blob, 1, 501, 22)) inbox.add_chunk(c);
  msg::Schedule theirs = schedule_of(22);
  theirs.training_slot(1);
  inbox.add_schedule(theirs);
  inbox.add_schedule(schedule_of(21));
  EXPECT_EQ(inbox.take_weights(1, &out), -1);
  msg::Schedule got;
  ASSERT_TRUE(inbox.schedule(&got));
  EXPECT_EQ(got.learner_instance(), 21u);
  EXPECT_EQ(inbox.rejections().of("second_learner"), 1u);
  EXPECT_EQ(inbox.rejections().of("weights_other_learner"), 3u);  // 300 bytes in 100-byte chunks
  EXPECT_EQ(inbox.rejections().of("schedule_other_learner"), 1u);
  // item 11: a training slot beyond the actor's AVs
  msg::Schedule slot = schedule_of(21);
  slot.training_slot(999);
  inbox.add_schedule(slot);
  EXPECT_EQ(inbox.rejections().of("schedule_slot"), 1u);
  // the followed learner falls silent (killed): the other one is followed after kLearnerSilenceS
  inbox.add_announcement(announcement_of(22, 502), 1.0 + actor::WeightsInbox::kLearnerSilenceS + 0.5, 2);
  for (const auto& c : chunks_of(blob, 1, 503, 22)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), 503);
  EXPECT_EQ(inbox.rejections().text(),
            "schedule_other_learner=1 schedule_slot=1 second_learner=1 weights_other_learner=3 weights_version=3");
}

TEST(Handshake, anActorThatDoesNotFitTheLearnerSaysWhatDiffersAndSendsNothing) {
  fleet::FleetContract learner = contract3();
  learner.network.frames = 7;  // VFN+P: 3 history + 4 predicted
  learner.k_floats = 45;
  learner.predicted_frames = 4;
  actor::WeightsInbox inbox(contract3());
  inbox.add_announcement(announcement_of(5, 0, learner), 0.0, 1);
  EXPECT_FALSE(inbox.learner_fits());
  const std::string why = inbox.misfit();
  EXPECT_NE(why.find("frames per network input (history + predicted): actor 3, learner 7"), std::string::npos) << why;
  EXPECT_NE(why.find("predicted frames (prediction.horizon_steps): actor 0, learner 4"), std::string::npos) << why;
  EXPECT_NE(why.find("host test"), std::string::npos) << why;
  // a forged start time is named as unknown, not cast (2.5e184 s to time_t was undefined; fuzz_weights_inbox)
  msg::LearnerAnnouncement odd = announcement_of(6, 0);
  odd.started(2.5e184);
  EXPECT_NE(fleet::describe_learner(odd).find("started an unknown time"), std::string::npos);
  std::vector<uint8_t> out;
  for (const auto& c : chunks_of(std::vector<uint8_t>(50, 1), 1, 1, 5)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.take_weights(1, &out), -1) << "weights of another shape are never loaded";
  // slots: an actor with more AVs than the learner's slots
  fleet::FleetContract four = contract3();
  four.slots = 4;
  EXPECT_EQ(fleet::contract_mismatches(contract3(), four), std::vector<std::string>{"AV slots (n_avs): actor 4, learner 3"});
  // the contract of a config file is what every process derives from it
  const fleet::FleetConfig vfnp = fleet::read_fleet_config(nlohmann::json{{"approach", "vfn-p"}}, "vfnp.json");
  const fleet::FleetConfig vfn = fleet::read_fleet_config(nlohmann::json{{"approach", "vfn"}}, "vfn.json");
  EXPECT_TRUE(fleet::contract_mismatches(fleet::fleet_contract(vfnp), fleet::fleet_contract(vfnp)).empty());
  EXPECT_GE(fleet::contract_mismatches(fleet::fleet_contract(vfnp), fleet::fleet_contract(vfn)).size(), 4u);
}

TEST(Handshake, theYoungerOfTwoLearnersRefusesTheOlderNamesIt) {
  learner_app::LearnerPresence me(100, contract3(), "runs/a");
  msg::LearnerAnnouncement younger = me.self();
  younger.learner_instance(101);
  younger.started(me.self().started() + 5);
  me.add(younger);
  EXPECT_EQ(me.conflict(), "") << "the older learner keeps training";
  me.add(me.self());  // its own announcement through the domain
  EXPECT_EQ(me.conflict(), "");
  msg::LearnerAnnouncement older = younger;
  older.learner_instance(99);
  older.started(me.self().started() - 5);
  older.checkpoint_dir("runs/b");
  me.add(older);
  const std::string why = me.conflict();
  EXPECT_NE(why.find("another learner is on DDS domain"), std::string::npos) << why;
  EXPECT_NE(why.find("checkpoints in runs/b"), std::string::npos) << why;
  EXPECT_THROW(me.claim(0.0), cli::ConflictError);
  EXPECT_TRUE(learner_app::LearnerPresence::older(older, younger));
}

TEST(Handshake, aRunningLearnerIgnoresAnnouncementsThatClaimTheDomainAfterItsClaim) {
  learner_app::LearnerPresence me(100, contract3(), "runs/a");
  me.claim(0.0);  // nobody there: the domain is this learner's
  msg::LearnerAnnouncement forged = me.self();
  forged.started(0);  // "older than anything"
  forged.host("evil\x1b[2J\n");
  for (uint64_t i = 1; i <= 1000; ++i) {
    forged.learner_instance(1000 + i);  // (100 is this learner's own)
    me.add(forged);
  }
  EXPECT_EQ(me.conflict(), "") << "a running learner never stops for another's claim";
  EXPECT_EQ(me.ignored_older(), 1000u);
  EXPECT_NO_THROW(me.claim(0.0));
  // what reaches the log is escaped
  const std::string d = fleet::describe_learner(forged);
  EXPECT_EQ(d.find('\x1b'), std::string::npos) << d;
  EXPECT_NE(d.find("evil\\x1b[2J\\x0a"), std::string::npos) << d;
}

TEST(Handshake, oneCheckpointDirectoryHasOneWriter) {
  const std::string dir = ::testing::TempDir() + "/lock_test_dir";
  {
    DirectoryLock first(dir, "learner A pid 1");
    try {
      DirectoryLock second(dir, "learner B pid 2");
      ADD_FAILURE() << "a second lock on " << dir;
    } catch (const LockHeld& e) {
      EXPECT_NE(std::string(e.what()).find("in use by learner A pid 1"), std::string::npos) << e.what();
    }
  }
  DirectoryLock again(dir, "learner C pid 3");  // released with its holder
  EXPECT_EQ(again.path(), dir + "/.lock");
}

TEST(Ingest, refusalsAreCountedPerReason) {
  learner_app::FrameSpec spec{1, 2, 2, 1.0, 5, 3};
  learner_app::Ingest ingest(spec);
  msg::TransitionBatch b;
  b.channels(1);
  b.height(2);
  b.width(2);
  b.frame_value_max(1.0f);
  msg::AgentStep s = step_with_frame(4, 0);
  b.steps().push_back(s);  // fine
  s.agent(9);
  b.steps().push_back(s);  // beyond the 3 slots
  s.agent(0);
  s.reward(std::numeric_limits<float>::infinity());
  b.steps().push_back(s);
  ingest.accept(b);
  msg::EpisodeSummary e;
  e.scenario(std::string(100, 'x'));
  ingest.accept(e);
  e.scenario("highway");
  e.dt_all(std::numeric_limits<float>::quiet_NaN());
  ingest.accept(e);
  e.dt_all(10);
  ingest.accept(e);
  EXPECT_EQ(ingest.rejections().text(), "step_reward=1 step_slot=1 summary_names=1 summary_values=1");
  const nlohmann::json st = ingest.stats();
  EXPECT_EQ(st["steps"], 1);
  EXPECT_EQ(st["rejected"], 2);
  EXPECT_EQ(st["episodes"], 1);
  EXPECT_EQ(st["episodes_rejected"], 2);
}

// issue 13: the policy lag an actor reports is its own: the newest learner version it knows (the
// announcement of the instance it follows, or the verified weights it received from it, whichever
// is newer) minus the newest policy that acted in the batch it sent. The monitor used to subtract
// versions from snapshots taken at different times and showed -1, -2.
TEST(PolicyLag, isNeverNegativeWhenTheAnnouncementIsOlderThanTheWeights) {
  actor::WeightsInbox inbox(contract3());
  FakeLearner l;
  l.matched = true;
  actor::TransitionPublisher p(small_batches(8), l.sink());
  p.track_learner_version([&inbox] { return inbox.known_version(); });
  auto batch_acted_with = [&](int64_t first, int64_t second) {  // two 10-byte steps close a batch
    for (const int64_t v : {first, second}) {
      msg::AgentStep s = step_with_frame(10, 0);
      s.policy_version(v);
      p.add(std::move(s));
    }
  };
  std::vector<uint8_t> blob(250, 3), out;
  batch_acted_with(-1, -1);
  EXPECT_EQ(p.policy_lag(), -1) << "no learner version known yet";
  // the learner announced version 3, then broadcast 4 and 5 before its next (1 Hz) announcement
  inbox.add_announcement(announcement_of(11, 3), 0.0, 1);
  EXPECT_EQ(inbox.known_version(), 3);
  for (const int64_t v : {4, 5})
    for (const auto& c : chunks_of(blob, 1, v)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.known_version(), 5);
  EXPECT_EQ(inbox.take_weights(1, &out), 5);
  batch_acted_with(5, 5);
  EXPECT_EQ(p.policy_lag(), 0) << "announced 3 - acted with 5 was -2";
  // an older announcement after the weights does not lower what the actor knows
  inbox.add_announcement(announcement_of(11, 4), 0.5, 1);
  batch_acted_with(5, 5);
  EXPECT_EQ(p.policy_lag(), 0);
  // the simple case: the learner is at 9, the actor still acts with 5 (w+; w- 2 of the other slots)
  inbox.add_announcement(announcement_of(11, 9), 1.0, 1);
  batch_acted_with(2, 5);
  EXPECT_EQ(p.policy_lag(), 4);
  // a w- blob counts too (same version numbers); an HPN blob (its own numbering) does not
  for (const auto& c : chunks_of(blob, 2, 12)) inbox.add_chunk(c);
  for (const auto& c : chunks_of(blob, 0, 900)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.known_version(), 12);
  batch_acted_with(5, 5);
  EXPECT_EQ(p.policy_lag(), 7);
  // a restarted learner numbers from its checkpoint: what the old instance told is forgotten, and
  // a batch of the old, higher versions still has lag 0, not 3 - 12
  inbox.add_announcement(announcement_of(12, 3), 2.0, 1);
  EXPECT_EQ(inbox.known_version(), 3);
  batch_acted_with(12, 12);
  EXPECT_EQ(p.policy_lag(), 0);
  // a held batch is measured when it goes out, against what the actor knows then
  l.matched = false;
  batch_acted_with(3, 3);
  inbox.add_announcement(announcement_of(12, 6), 2.5, 1);
  l.matched = true;
  p.flush();
  EXPECT_EQ(p.policy_lag(), 3);
  EXPECT_EQ(l.received.size(), 7u);
}

TEST(PolicyLag, isUnknownWhileNoLearnerThatFitsIsFollowed) {
  actor::WeightsInbox inbox(contract3());
  std::vector<uint8_t> blob(150, 1);
  for (const auto& c : chunks_of(blob, 1, 7)) inbox.add_chunk(c);
  EXPECT_EQ(inbox.known_version(), -1) << "weights of an unannounced learner";
  inbox.add_announcement(announcement_of(11, 2), 0.0, 1);
  EXPECT_EQ(inbox.known_version(), 7) << "the blob that came first is that learner's";
  fleet::FleetContract other = contract3();
  other.slots = 4;
  actor::WeightsInbox misfit(contract3());
  misfit.add_announcement(announcement_of(13, 5, other), 0.0, 1);
  EXPECT_FALSE(misfit.misfit().empty());
  EXPECT_EQ(misfit.known_version(), -1);
}

// Truncation is not termination (Pardo et al. 2018). An episode that ends by its time limit: the
// AVs still driving send their last step as truncated and then their final observation s_{t+1};
// the learner stores that step as not terminal, its next state the final frame, so that the DQN
// bootstraps it. A crash in the same run stays terminal.
TEST(Truncation, aTimeLimitedLastStepIsBootstrappedFromTheFinalObservation) {
  // Generate: a 4 s highway episode, IDLE throughout (no AV arrives or crashes in 4 s at seed 3)
  const nlohmann::json root = {{"observation", {{"preset", "fast"}}},
                               {"highway", {{"n_avs", 2}, {"n_hvs", 4}, {"duration_s", 4}}},
                               {"learner", {{"prefill", 1}, {"replay_capacity", 64}}}};
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "truncation.json");
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  env.reset(3);
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kIdle);
  std::vector<int> online(env.agent_count(), 1);
  std::map<uint64_t, std::vector<float>> final_frame;  // stream -> the frame after the last step
  int last_t = -1;
  while (!env.episode_done()) {
    last_t = env.simulation().steps();
    recorder.before(env, 0, 0, actions);
    env.step(actions.data());
    recorder.after(env, online, policy, &out);
  }
  out.close_batch();
  int truncated = 0, finals = 0;
  for (int k = 0; k < env.agent_count(); ++k) {
    ASSERT_FALSE(env.agent(k).crashed);
    ASSERT_TRUE(env.agent(k).done && env.agent(k).truncated) << "AV " << k << " done " << env.agent(k).done << " truncated " << env.agent(k).truncated << " steps " << env.simulation().steps() << " vehicle " << env.agent(k).vehicle_id;
    const float* f = env.vm_frame(k, 0);
    final_frame[actor::stream_key(0, 0, k, 0)].assign(f, f + fc.env.observation.frame_floats());
  }
  for (const auto& b : wire)
    for (const auto& s : b.steps()) {
      truncated += s.truncated();
      finals += s.final_observation();
      if (s.final_observation()) {
        EXPECT_EQ(static_cast<int>(s.t()), last_t + 1);
      }
    }
  EXPECT_EQ(truncated, env.agent_count());
  EXPECT_EQ(finals, env.agent_count());
  learner_app::Trainee trainee(fc);
  learner_app::Ingest ingest(trainee.frame_spec());
  ingest_all(wire, &ingest, &trainee);
  ASSERT_EQ(ingest.rejected(), 0u);
  // the final observations are not environment steps
  EXPECT_EQ(trainee.env_steps, static_cast<uint64_t>(env.agent_count() * (last_t + 1)));
  // Check: every transition is sampleable, none terminal; the last one's next state is the final frame
  EXPECT_EQ(trainee.replay.sampleable(), static_cast<size_t>(env.agent_count() * (last_t + 1)));
  learner::Batch batch;
  RandomStream rng(5);
  ASSERT_TRUE(trainee.replay.sample(256, rng, &batch));
  const size_t ff = fc.env.observation.frame_floats();
  int last_seen = 0;
  for (int i = 0; i < batch.size; ++i) {
    EXPECT_EQ(batch.dones[i], 0.0f) << "t " << batch.info[i].t;
    if (batch.info[i].t != last_t) continue;
    ++last_seen;
    const auto& want = final_frame.at(batch.info[i].stream);
    const float* got = batch.next_states.data() + (static_cast<size_t>(i) * shape.frames + shape.frames - 1) * ff;
    for (size_t j = 0; j < ff; ++j) ASSERT_NEAR(got[j], want[j], codec.value_max() / 510 + 1e-6) << j;
  }
  EXPECT_GT(last_seen, 0);
}

// The DQN target of a truncated last step uses Q(s'): with the squared-error loss and w- = w+ (no
// update yet), the loss of a batch of one truncated transition is (Q(s,a) - r - gamma Q(s', a*))^2,
// and (Q(s,a) - r)^2 for the same transition marked terminal.
TEST(Truncation, theTargetOfATruncatedStepUsesTheNextStatesValue) {
  const nets::NetworkShape shape{1, 2, 8, 8, 5};
  learner::DqnConfig c;
  c.loss = learner::DqnLoss::kMse;
  c.gamma = 0.9;
  learner::Batch b;
  b.shape = shape;
  b.size = 1;
  RandomStream rng(11);
  for (int i = 0; i < shape.stack_floats(); ++i) {
    b.states.push_back(static_cast<float>(rng.uniform()));
    b.next_states.push_back(static_cast<float>(rng.uniform()));
  }
  b.actions = {3};
  b.rewards = {0.5f};
  for (const float done : {0.0f, 1.0f}) {
    learner::DqnTrainer t(shape, c, "cpu", 7);
    float q[5], q_next[5];
    t.q_values(b.states.data(), 1, q);
    t.q_values(b.next_states.data(), 1, q_next);
    const float best_next = *std::max_element(q_next, q_next + 5);  // w- = w+: double DQN's a* is the max
    const double y = 0.5 + (done > 0 ? 0.0 : 0.9 * best_next);
    b.dones = {done};
    const double loss = t.update(b);
    EXPECT_NEAR(loss, (q[3] - y) * (q[3] - y), 1e-5 * (1 + loss)) << "done " << done;
  }
}

// The actor's side of the rate limiter: it steps only within its grant, waits for the first one
// when the config turns the limiter on, takes the newcomer share while unlisted, and starts over
// with a new learner.
TEST(CreditGate, stepsWithinTheGrantOnly) {
  actor::CreditGate gate(42, /*limited_at_start=*/true);
  EXPECT_FALSE(gate.allows(0, 1));  // nothing granted before the learner's first schedule
  msg::Schedule s;
  s.rate_limited(true);
  s.grant_instances({7, 42});
  s.grant_steps({100, 30});
  s.grant_newcomer(5);
  gate.update(s, 20);
  EXPECT_TRUE(gate.allows(20, 10));
  EXPECT_FALSE(gate.allows(20, 11));
  // unlisted (quiet for a while): the newcomer share beyond what it had sent then, not refreshed
  s.grant_instances({7});
  s.grant_steps({100});
  gate.update(s, 28);
  EXPECT_EQ(gate.allowed(), 33u);
  gate.update(s, 31);
  EXPECT_EQ(gate.allowed(), 33u);
  // the limiter off: no bound
  s.rate_limited(false);
  gate.update(s, 31);
  EXPECT_TRUE(gate.allows(31, 1000000));
  gate.learner_replaced();
  EXPECT_FALSE(gate.allows(0, 1));
  actor::CreditGate free(1, false);
  EXPECT_TRUE(free.allows(0, 1000));
  // a new learner while 12 AV steps are held to be sent again: no newcomer share until it lists
  // this actor (it granted others before those steps arrived: its budget overshot by them)
  actor::CreditGate resend(42, true);
  resend.learner_replaced(12);
  msg::Schedule fresh;
  fresh.rate_limited(true);
  fresh.grant_newcomer(50);
  resend.update(fresh, 12);
  EXPECT_EQ(resend.allowed(), 12u) << "what it holds, nothing more";
  EXPECT_FALSE(resend.allows(12, 1));
  fresh.grant_instances({42});
  fresh.grant_steps({40});
  resend.update(fresh, 12);
  EXPECT_TRUE(resend.allows(12, 28)) << "listed: its grant";
  fresh.grant_instances({});
  fresh.grant_steps({});
  resend.update(fresh, 40);
  EXPECT_EQ(resend.allowed(), 90u) << "unlisted again later: the newcomer share as before";
}

// The kinematic input (learner.kinematic_input): what the learner samples from its replay is the
// input the actor built for the same step — the frames within the frame code's resolution, the K
// block (K of every history frame, oldest first) exactly — and the network with its K branch reads it.
TEST(KinematicInput, theReplaysStackIsTheActorsNetworkInput) {
  const nlohmann::json root = {{"approach", "conv3d-dqn"},
                               {"observation", {{"preset", "fast"}}},
                               {"highway", {{"n_avs", 2}, {"n_hvs", 6}}},
                               {"learner", {{"prefill", 1}, {"replay_capacity", 64}, {"kinematic_input", true}}}};
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "kinematic.json");
  ActorSide side(fc);
  auto& [env, codec, shape, policy, recorder, wire, out] = side;
  const size_t kf = static_cast<size_t>(fc.env.observation.k_rows()) * env::ObservationConfig::kColumns;
  ASSERT_EQ(shape.k_floats, static_cast<int>(kf) * shape.frames);
  recorder.send_kinematics(true);
  env.reset(4);
  std::map<std::pair<uint64_t, uint32_t>, std::vector<float>> sent;  // (stream, t) -> the actor's network input
  std::vector<sim::MetaAction> actions(env.agent_count(), sim::MetaAction::kFaster);
  std::vector<int> online(env.agent_count(), 1);
  for (int step = 0; step < 6 && !env.episode_done(); ++step) {
    for (int k = 0; k < env.agent_count(); ++k) {
      if (env.agent(k).done) continue;
      std::vector<float> in(static_cast<size_t>(shape.stack_floats()));
      predictor::write_network_input(env, k, shape.frames, shape.k_floats, nullptr, in.data());
      sent[{actor::stream_key(0, 0, k, 0), static_cast<uint32_t>(env.simulation().steps())}] = in;
    }
    recorder.before(env, 0, 0, actions);
    env.step(actions.data());
    recorder.after(env, online, policy, &out);
  }
  out.close_batch();
  learner_app::Trainee trainee(fc);
  ASSERT_EQ(trainee.shape, shape);
  learner_app::Ingest ingest(trainee.frame_spec());
  ingest_all(wire, &ingest, &trainee);
  ASSERT_EQ(ingest.rejected(), 0u);
  learner::Batch batch;
  RandomStream rng(2);
  ASSERT_TRUE(trainee.replay.sample(128, rng, &batch));
  const size_t stack = static_cast<size_t>(shape.stack_floats()), frames = static_cast<size_t>(shape.frames_floats());
  for (int i = 0; i < batch.size; ++i) {
    const auto& want = sent.at({batch.info[i].stream, static_cast<uint32_t>(batch.info[i].t)});
    const float* got = batch.states.data() + static_cast<size_t>(i) * stack;
    for (size_t j = 0; j < frames; ++j) ASSERT_NEAR(got[j], want[j], codec.value_max() / 510 + 1e-6) << j;
    for (size_t j = frames; j < stack; ++j) ASSERT_EQ(got[j], want[j]) << "K float " << j - frames;
  }
  // the network reads the whole stack; a different K changes its Q-values
  nets::QPolicy q(shape, "cpu");
  std::vector<float> a(batch.states.begin(), batch.states.begin() + static_cast<long>(stack)), b = a;
  for (size_t j = frames; j < stack; ++j) b[j] += 0.5f;
  float qa[5], qb[5];
  q.q_values(a.data(), 1, qa);
  q.q_values(b.data(), 1, qb);
  EXPECT_NE(std::vector<float>(qa, qa + 5), std::vector<float>(qb, qb + 5));
}

// issue 23, item 4: a fitting impostor heard first kept the actors on its weights for a whole run
TEST(LearnerChoice, anImpostorHeardFirstLosesTheActorsToThePersistentLearnerThatStartedEarlier) {
  actor::WeightsInbox inbox(contract3());
  msg::LearnerAnnouncement impostor = announcement_of(99, 0), real = announcement_of(21, 0);
  impostor.started(2000);
  real.started(1000);
  inbox.add_announcement(impostor, 0.0, 1);
  EXPECT_EQ(inbox.followed_instance(), 99u);
  for (double t : {0.5, 1.5, 2.5}) {  // three announcements, but not yet kPersistS long
    inbox.add_announcement(real, t, 2);
    inbox.add_announcement(impostor, t + 0.1, 2);
    EXPECT_EQ(inbox.followed_instance(), 99u) << t;
  }
  inbox.add_announcement(real, 3.5, 2);
  EXPECT_EQ(inbox.followed_instance(), 21u) << "the learner that owns the domain";
  EXPECT_EQ(inbox.learner_switches(), 1u);
  for (double t = 4; t < 20; t += 0.5) {  // it started later: never followed again while the real one is there
    inbox.add_announcement(impostor, t, 2);
    if (t == static_cast<int>(t)) inbox.add_announcement(real, t + 0.1, 2);
  }
  EXPECT_EQ(inbox.followed_instance(), 21u);
  EXPECT_EQ(inbox.learner_switches(), 1u);
  EXPECT_GE(inbox.rejections().of("second_learner"), 30u);
  // the contract is checked on every announcement: the followed instance with another network is refused
  fleet::FleetContract other = contract3();
  other.network.frames = 7;
  msg::LearnerAnnouncement changed = announcement_of(21, 0, other);
  changed.started(1000);
  inbox.add_announcement(changed, 20.0, 2);
  EXPECT_EQ(inbox.rejections().of("announcement_contract"), 1u);
  EXPECT_TRUE(inbox.learner_fits()) << "the contract it follows is unchanged";
}

// issue 23, items 3, 4 and 11: one stray announcement, one after a gap, or a new instance every
// 0.3 s switch nothing; the followed learner gone, its successor is followed at once
TEST(LearnerChoice, strayGappedOrChurningAnnouncementsSwitchNothing) {
  fleet::LearnerChoice choice;
  using V = fleet::LearnerChoice::Verdict;
  msg::LearnerAnnouncement real = announcement_of(21, 0), older = announcement_of(7, 0);
  real.started(1000);
  older.started(0);
  EXPECT_EQ(choice.add(real, 0.0, 1), V::kFirst);
  EXPECT_EQ(choice.add(older, 0.5, 2), V::kContender) << "one stray message";
  for (double t = 1; t <= 20; t += 1) {
    EXPECT_EQ(choice.add(real, t, 2), V::kSame);
    choice.refresh(real, t);
    if (t == 6 || t == 12 || t == 18) {
      EXPECT_EQ(choice.add(older, t + 0.2, 2), V::kContender) << "gaps start it anew";
    }
  }
  for (int k = 0; k < 100; ++k) {  // announce-churn: a new instance each time, each older than the real one
    msg::LearnerAnnouncement churn = announcement_of(1000 + static_cast<uint64_t>(k), 0);
    churn.started(0);
    EXPECT_EQ(choice.add(churn, 21 + 0.3 * k, 2), V::kContender);
    if (k % 3 == 0) choice.refresh(real, 21 + 0.3 * k);
  }
  EXPECT_LE(choice.contenders(), fleet::LearnerChoice::kMaxContenders);
  EXPECT_EQ(choice.followed().learner_instance(), 21u);
  // a persistent older learner (a healed partition): followed after kPersistS of announcements
  double t = 60;
  for (; choice.followed().learner_instance() != 7 && t < 70; t += 1) {
    choice.refresh(real, t);
    choice.add(older, t + 0.5, 2);
  }
  EXPECT_EQ(choice.followed().learner_instance(), 7u);
  EXPECT_GE(t - 60, fleet::LearnerChoice::kPersistS);
  // the followed one gone (its writer unmatched): the next announcement is followed at once
  EXPECT_EQ(choice.add(real, t + 1, 1), V::kReplaced);
  EXPECT_EQ(choice.followed().learner_instance(), 21u);
}

// issue 24: one decision policy for the actor and the evaluator; the evaluator's uses are greedy
// and the baselines
TEST(DecisionPolicy, greedyIgnoresEpsilonAndTheBaselinesActAsNamed) {
  const auto root = nlohmann::json::parse(R"({"approach": "vfn", "highway": {"n_avs": 3, "n_hvs": 8}})");
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "vfn.json");
  env::MultiAgentEnv env(fc.env);
  const nets::NetworkShape shape = fleet::network_shape(fc);
  env.reset(3);
  std::vector<sim::MetaAction> a1, a2, idle;
  std::vector<int> online;
  decision::Policy greedy(shape, "cpu");
  greedy.use_initial_weights(0);
  greedy.set_greedy(true);
  RandomStream r1(1), r2(2);
  greedy.choose(env, 0, 1.0, r1, &a1, &online);  // epsilon 1 would be uniformly random
  greedy.choose(env, 0, 1.0, r2, &a2, &online);
  EXPECT_EQ(a1, a2) << "greedy: the same actions whatever the random stream";
  EXPECT_EQ(online, std::vector<int>(3, 1)) << "no frozen copy: every AV acts with w+";
  decision::Policy always_idle(shape, "cpu", decision::Kind::kIdle);
  always_idle.choose(env, 0, 1.0, r1, &idle, &online);
  EXPECT_EQ(idle, std::vector<sim::MetaAction>(3, sim::MetaAction::kIdle));
  // under a prioritizer (made by the policy's one factory) every action is the safe choice
  std::vector<safety::SafeChoice> choices;
  const auto prioritizer = always_idle.make_prioritizer(fc.safety);
  always_idle.choose(env, 0, 1.0, r1, &idle, &online, prioritizer.get(), &choices);
  ASSERT_EQ(choices.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(idle[k], choices[k].action);
  // hpn-gp without a chain: the factory says what is missing
  safety::SafetyConfig hpn_gp = fc.safety;
  hpn_gp.look_ahead = "hpn-gp";
  EXPECT_THROW(greedy.make_prioritizer(hpn_gp), std::invalid_argument);
}

// issue 24: the learner's training loop without DDS (its parts with no writers): a phase change,
// weights published, a checkpoint, an update limit, a stop
namespace {
struct LoopRig {
  /// `patch`: a JSON merge patch into the rig's config
  explicit LoopRig(const std::string& dir, const std::string& patch = "{}")
      : fc(fleet::read_fleet_config(config(dir, patch), "loop.json")),
        trainee(fc),
        ingest(trainee.frame_spec()),
        weights(nullptr, 1 << 20, 77),
        status(nullptr, nullptr, 77),
        checkpoints(trainee.trainer, dir, fc.learner.checkpoint_every_s, fc.scenario, fc.hash(), nullptr, 77),
        schedule(learner_app::schedule_config(fc), 0, 0),
        episodes("") {}
  static nlohmann::json config(const std::string& dir, const std::string& patch) {
    nlohmann::json c = nlohmann::json::parse(R"({"approach": "vfn", "observation": {"preset": "fast"},
             "highway": {"n_avs": 2, "n_hvs": 4, "duration_s": 10},
             "learner": {"replay_capacity": 2000, "prefill": 32, "max_replay_ratio": 8, "publish_every": 2,
                         "phase_updates": 5, "checkpoint_every_s": 1e9, "dqn": {"batch_size": 8}}})");
    c["learner"]["checkpoint_dir"] = dir;
    c.merge_patch(nlohmann::json::parse(patch));
    return c;
  }
  /// An actor's transitions of `count` episodes, queued in the intake (the loop drains it).
  void queue_episodes(uint64_t count) {
    ActorSide side(fc);
    auto& [env, codec, shape, policy, recorder, wire, out] = side;
    std::vector<sim::MetaAction> actions(2, sim::MetaAction::kIdle);
    std::vector<int> online(2, 1);
    for (uint64_t seed = 0; seed < count; ++seed) {
      env.reset(seed);
      while (!env.episode_done()) {
        recorder.before(env, 0, seed, actions);
        env.step(actions.data());
        recorder.after(env, online, policy, &out);
      }
    }
    out.close_batch();
    for (const auto& b : wire) ingest.accept(b);
  }
  learner_app::TrainingLoop loop(learner_app::LoopLimits limits) {
    checkpoints.resume(&progress);
    return learner_app::TrainingLoop({trainee, ingest, weights, status, checkpoints, schedule, episodes,
                                      [this](int64_t, int64_t, uint64_t) { ++announcements; }},
                                     progress, limits);
  }
  fleet::FleetConfig fc;
  learner_app::Trainee trainee;
  learner_app::Ingest ingest;
  learner_app::WeightBroadcaster weights;
  learner_app::StatusReporter status;
  learner_app::Checkpointer checkpoints;
  learner::SemiSequentialSchedule schedule;
  learner_app::EpisodeLog episodes;
  learner_app::RunProgress progress;
  int announcements = 0;
};
}  // namespace

TEST(LearnerLoop, trainsQueuedTransitionsThroughAPhaseChangeToItsUpdateLimitAndCheckpoints) {
  const std::string dir = ::testing::TempDir() + "/loop_test_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  LoopRig rig(dir);
  rig.queue_episodes(3);
  learner_app::TrainingLoop loop = rig.loop({60, 12, -1, 0});
  loop.broadcast_first();
  EXPECT_EQ(rig.weights.published(learner_app::Model::kOnline), 1u);
  EXPECT_EQ(rig.weights.published(learner_app::Model::kFrozen), 1u);
  EXPECT_EQ(loop.run(), learner_app::TrainingLoop::Ended::kUpdates);
  EXPECT_EQ(rig.trainee.trainer.updates(), 12);
  EXPECT_GT(rig.trainee.received, 0u);
  EXPECT_EQ(rig.progress.phase, 2u) << "phases of 5 updates: changed at 5 and 10";
  EXPECT_EQ(rig.progress.version, 7) << "w+ published every 2 updates and at the phase change at 5";
  EXPECT_EQ(rig.weights.last_version(learner_app::Model::kOnline), 7);
  EXPECT_GE(rig.weights.published(learner_app::Model::kFrozen), 3u) << "w- = w+ at each phase change";
  EXPECT_GE(rig.status.schedules(), 3u);
  EXPECT_GE(rig.announcements, 1);
  // the final checkpoint, which a new learner resumes from
  EXPECT_TRUE(std::filesystem::exists(dir + "/" + nets::checkpoint_stem(12) + ".json"));
  LoopRig again(dir);
  learner_app::RunProgress resumed;
  ASSERT_TRUE(again.checkpoints.resume(&resumed));
  EXPECT_EQ(again.trainee.trainer.updates(), 12);
  EXPECT_EQ(resumed.version, 7);
  EXPECT_EQ(resumed.phase, 2u);
  std::filesystem::remove_all(dir);
}

// issue 25: a budget in AV steps ends the run without the rate limiter too (nothing paces the
// actors then: the learner stops once the budget is received; before, it trained on for ever)
TEST(LearnerLoop, theStepBudgetEndsARunWithoutTheRateLimiter) {
  const std::string dir = ::testing::TempDir() + "/loop_budget_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  // (a replay ratio that never stops the updates, as fresh data from running actors does not)
  LoopRig rig(dir, R"({"fleet": {"max_env_steps": 100}, "learner": {"max_replay_ratio": 1000}})");
  ASSERT_FALSE(rig.trainee.limiter.enabled());
  rig.queue_episodes(8);  // 8 episodes of ~10 steps of 2 AVs: more than 100 AV steps
  learner_app::TrainingLoop loop = rig.loop({30, -1, -1, 100});
  const double t0 = monotonic_seconds();
  EXPECT_EQ(loop.run(), learner_app::TrainingLoop::Ended::kStepBudget);
  EXPECT_LT(monotonic_seconds() - t0, 20.0) << "the budget, not the 30 s limit";
  EXPECT_EQ(rig.trainee.env_steps, 100u) << "steps past the budget are not stored";
  EXPECT_GT(rig.trainee.over_budget, 0u);
  EXPECT_TRUE(rig.trainee.limiter.budget_spent());
  std::filesystem::remove_all(dir);
}

TEST(LearnerLoop, stopEndsTheRunWithAFinalCheckpoint) {
  const std::string dir = ::testing::TempDir() + "/loop_stop_" + std::to_string(getpid());
  std::filesystem::remove_all(dir);
  LoopRig rig(dir);
  learner_app::TrainingLoop loop = rig.loop({60, -1, -1, 0});
  learner_app::TrainingLoop::Ended ended = learner_app::TrainingLoop::Ended::kDuration;
  const double t0 = monotonic_seconds();
  std::thread runner([&] { ended = loop.run(); });
  usleep(200000);
  loop.stop();
  runner.join();
  EXPECT_EQ(ended, learner_app::TrainingLoop::Ended::kStopped);
  EXPECT_LT(monotonic_seconds() - t0, 10.0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/" + nets::checkpoint_stem(0) + ".json")) << "the final checkpoint";
  std::filesystem::remove_all(dir);
}

// issue 23, item 11 (found under ASan's slower timing): a pull that heard a churn instance first
// was handed from one churn instance to the next; once the followed one is gone, the live
// contender that precedes the newcomer is followed instead
TEST(LearnerChoice, whenTheFollowedOneIsGoneTheLiveLearnerThatPrecedesIsFollowed) {
  fleet::LearnerChoice choice;
  using V = fleet::LearnerChoice::Verdict;
  msg::LearnerAnnouncement churn = announcement_of(500, 0), real = announcement_of(21, 0), next = announcement_of(501, 0);
  churn.started(2000);
  next.started(2000);
  real.started(1000);
  EXPECT_EQ(choice.add(churn, 0.0, 2), V::kFirst);
  EXPECT_EQ(choice.add(real, 0.5, 2), V::kContender);
  EXPECT_EQ(choice.add(real, 1.5, 2), V::kContender);
  EXPECT_EQ(choice.add(next, 3.5, 2), V::kReplaced) << "the churn instance followed fell silent";
  EXPECT_EQ(choice.followed().learner_instance(), 21u) << "not the newcomer: the live learner that started earlier";
}

// The fleet's seeds: the overlap count is exact (against enumerating every training seed), the
// default evaluation seeds are held out of fleets in the stated bounds, and 1,000,000 (the old
// default) was not held out of a 2-actor fleet.
TEST(FleetSeeds, OverlapCountsEveryTrainingSeedInTheRangeAndTheDefaultIsHeldOut) {
  using namespace foresight::fleet;
  EXPECT_EQ(first_training_seed(1, 0), 1000003u);
  EXPECT_EQ(training_episode_seed(first_training_seed(1, 2), 3, 4), 1000003u + 2000000014u + 3 * 7919u + 4 * 104729u);
  for (const uint64_t lo : {0ULL, 1000000ULL, 2000000ULL, 3000000ULL, 1000000000ULL}) {
    for (const int fleet_seed : {0, 1}) {
      std::set<uint64_t> in_range;
      for (int a = 0; a < 3; ++a)
        for (int e = 0; e < 2; ++e)
          for (uint64_t k = 0; k < 40; ++k) {
            const uint64_t s = training_episode_seed(first_training_seed(a, fleet_seed), e, k);
            if (s >= lo && s < lo + 500000) in_range.insert(s);
          }
      EXPECT_EQ(training_seed_overlap(lo, 500000, 3, 2, fleet_seed, 40), in_range.size()) << lo << " " << fleet_seed;
    }
  }
  EXPECT_EQ(training_seed_overlap(1000000, 100, 2, 1, 0, 1000), 1u);  // actor 1's first episode
  for (const int fleet_seed : {0, 1, 2, 1000000})
    EXPECT_EQ(training_seed_overlap(kHeldOutSeed, 100000, 63, 15, fleet_seed, 8800), 0u) << fleet_seed;
  EXPECT_GT(training_seed_overlap(kHeldOutSeed, 100000, 63, 15, 0, 20000), 0u);  // the bound is real
}
