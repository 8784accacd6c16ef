// Fuzz target: what the learner does with received DDS samples. The input is a sequence of
// samples {u8 kind, u16 length, length bytes}; each sample's bytes are the serialized payload
// (encapsulation + CDR) that a DataReader deserializes with the generated type support:
//   kind % 3 == 0: a TransitionBatch for a DQN learner (Ingest::accept, then the training loop's
//                  drain into the replay: Trainee::push's push_encoded, and a sample of a batch),
//   kind % 3 == 1: a TransitionBatch for a VFN+P learner (K and predicted frames expected,
//                  stored with the frames; then an HPN training batch is drawn too),
//   kind % 3 == 2: an EpisodeSummary (Ingest's queue, then EpisodeLog::add with a CSV line).
// The observation is tiny (1 x 2 x 3 frames) so that the fuzzer can write valid steps.
#include "fuzz_dds.hpp"

#include "episode_log.hpp"
#include "ingest.hpp"

#include "foresight/common/random.hpp"
#include "foresight/learner/replay_buffer.hpp"

#include <memory>

namespace {
using namespace foresight;
constexpr int kC = 1, kH = 2, kW = 3, kFrames = 3, kPredicted = 1, kK = 10;
}  // namespace

namespace {
msg::TransitionBatch batch(uint32_t actor, uint64_t sequence, bool with_extras, int steps) {
  msg::TransitionBatch b;
  b.actor(actor);
  b.sequence_number(sequence);
  b.channels(kC);
  b.height(kH);
  b.width(kW);
  b.frame_value_max(1.0f);
  for (int t = 0; t < steps; ++t) {
    msg::AgentStep s;
    s.stream(42);
    s.t(static_cast<uint32_t>(sequence * 4 + t));
    s.agent(0);
    s.action(static_cast<uint8_t>(t % 5));
    s.reward(0.25f * t);
    s.done(t == steps - 1 && sequence == 1);
    s.crashed(s.done());
    s.policy_version(7);
    s.frame(std::vector<uint8_t>{0, 10, 20, 30, 40, static_cast<uint8_t>(t)});
    if (with_extras) {
      s.k(std::vector<float>(kK, 0.5f));
      s.predicted(std::vector<uint8_t>(static_cast<size_t>(kC * kH * kW * kPredicted), 128));
      s.hpn_version(3);
    } else {
      s.hpn_version(-1);
    }
    b.steps().push_back(s);
  }
  return b;
}

/// FORESIGHT_FUZZ_WRITE_SEEDS=DIR: valid sample sequences of each kind to DIR.
void write_seeds(const std::string& dir) {
  auto file = [&](const std::string& name, const std::vector<uint8_t>& bytes) {
    fuzz::write_file(dir + "/" + name, bytes.data(), bytes.size());
  };
  for (int extras = 0; extras < 2; ++extras) {
    std::vector<uint8_t> seq;
    for (uint64_t n = 0; n < 2; ++n) {
      msg::TransitionBatch b = batch(1, n, extras == 1, 3);
      fuzz::append_sample(seq, static_cast<uint8_t>(extras), fuzz::encode_sample<msg::TransitionBatchPubSubType>(b));
    }
    file(extras ? "vfnp-batches" : "dqn-batches", seq);
  }
  msg::EpisodeSummary e;
  e.actor(1);
  e.episode(9);
  e.scenario("highway");
  e.behaviour("epsilon-greedy");
  e.crashed(true);
  e.dt_av(123.5f);
  e.mean_return(0.75f);
  e.length(40);
  e.mission(-1);
  e.policy_version(7);
  e.masked(2);
  e.fallbacks(1);
  e.av_crash(true);
  e.dt_all(99.0f);
  std::vector<uint8_t> seq;
  fuzz::append_sample(seq, 2, fuzz::encode_sample<msg::EpisodeSummaryPubSubType>(e));
  file("episode", seq);
  msg::TransitionBatch b = batch(2, 5, false, 2);
  fuzz::append_sample(seq, 0, fuzz::encode_sample<msg::TransitionBatchPubSubType>(b));
  file("episode-then-batch", seq);
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet_log();
  if (const char* dir = std::getenv("FORESIGHT_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  learner_app::Ingest dqn({kC, kH, kW, 1.0, 5, 2, 0, 0});
  learner_app::Ingest vfnp({kC, kH, kW, 1.0, 5, 2, kK, kPredicted});
  learner::ReplayConfig plain_config;
  plain_config.capacity = 8;
  plain_config.crash_share = 0.5;
  learner::ReplayBuffer plain({kC, kFrames, kH, kW, 5}, plain_config);
  learner::ReplayConfig extras_config = plain_config;
  extras_config.predicted_frames = kPredicted;
  extras_config.k_floats = kK;
  learner::ReplayBuffer extras({kC, kFrames + kPredicted, kH, kW, 5}, extras_config);
  learner_app::EpisodeLog log("/dev/null", 4);
  RandomStream rng(1);

  // One sample object per topic, reused as on_data_available does (a sample that fails to decode
  // keeps what the previous one left in the fields it did not reach).
  msg::EpisodeSummary e;
  msg::TransitionBatch b;
  fuzz::Bytes in(data, size);
  while (!in.empty()) {
    const uint8_t kind = in.get<uint8_t>() % 3;
    const uint16_t length = in.get<uint16_t>();
    const std::vector<uint8_t> payload = in.take(length);
    if (kind == 2) {
      (void)fuzz::decode_sample<msg::EpisodeSummaryPubSubType>(payload.data(), payload.size(), &e);
      dqn.accept(e);  // the intake's checks (finite values, name lengths), then the log's
      log.add(e, 1.0, 2, 3);
      (void)log.recent().crash_percent();
      (void)log.recent().mean_dt();
      (void)log.recent().mean_masked();
      continue;
    }
    (void)fuzz::decode_sample<msg::TransitionBatchPubSubType>(payload.data(), payload.size(), &b);
    learner_app::Ingest& ingest = kind == 0 ? dqn : vfnp;
    ingest.accept(b);
    std::vector<msg::EpisodeSummary> episodes;
    ingest.drain(
        [&](const msg::AgentStep& s) {
          if (kind == 0) {
            plain.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), s.action(),
                               s.reward(), s.done(), s.unsafe(), s.crashed());
          } else {
            const learner::FrameExtras fx{s.k().data(), s.k().size(), s.predicted().data(), s.predicted().size()};
            extras.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), fx, s.action(),
                                s.reward(), s.done(), s.unsafe(), s.crashed());
          }
        },
        &episodes);
    learner::Batch batch;
    (kind == 0 ? plain : extras).sample(4, rng, &batch);
    if (kind == 1) {
      learner::PredictionBatch pb;
      extras.sample_prediction(2, 2, rng, [](uint64_t) { return true; }, &pb);
    }
  }
  (void)dqn.stats().dump();
  (void)vfnp.stats().dump();
  (void)dqn.rejections().text();
  return 0;
}
