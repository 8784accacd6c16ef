// Fuzz target: what an actor does with received DDS samples of the weights and schedule topics.
// The input is a sequence of samples {u8 kind, u16 length, length bytes}, each the serialized
// payload (encapsulation + CDR) that a DataReader deserializes with the generated type support:
// kind % 3 == 0: a WeightsChunk (WeightsInbox::add_chunk: the learner instance, the version bound,
// the per-model ChunkAssembler), 1: a Schedule (add_schedule: epsilon's range, the training slot,
// the instance), 2: a LearnerAnnouncement (add_announcement: the contract check, following a
// learner, a second one, fleet::LearnerChoice's persistence and silence; the next byte is the
// matched writers). kind / 3 advances the clock by (kind / 3 + 1) / 10 s before the sample. After
// each sample the actor's main loop polls (take_weights, schedule, fit, counters, the learner).
#include "fuzz_dds.hpp"

#include "weights_inbox.hpp"

#include "foresight/common/chunks.hpp"
#include "foresight/fleet/contract_msg.hpp"

namespace {
using namespace foresight;

/// FORESIGHT_FUZZ_WRITE_SEEDS=DIR: a schedule, then a blob of each model in chunks (one chunk
/// repeated, one stale), then a new learner instance's schedule and its weights.
/// The actor's contract: 4 x 32 x 128 frames, 3 of them, 2 AV slots.
fleet::FleetContract own_contract() {
  fleet::FleetContract k;
  k.approach = "vfn";
  k.network = nets::NetworkShape{4, 3, 32, 128, 5};
  k.slots = 2;
  return k;
}

void write_seeds(const std::string& dir) {
  std::vector<uint8_t> seq;
  auto announce = [&](uint64_t instance, int64_t version, int frames, double started = 0, uint8_t tenths = 5,
                      uint8_t writers = 1) {
    fleet::FleetContract k = own_contract();
    k.network.frames = frames;
    msg::LearnerAnnouncement a;
    fleet::write_contract(k, &a);
    a.learner_instance(instance);
    a.version(version);
    a.hpn_version(-1);
    a.max_weights_bytes(4096);
    a.started(started);
    fuzz::append_sample(seq, static_cast<uint8_t>(2 + 3 * (tenths - 1)), fuzz::encode_sample<msg::LearnerAnnouncementPubSubType>(a));
    seq.push_back(writers);  // matched announcement writers
  };
  uint64_t chunk_instance = 11;
  auto schedule = [&](uint64_t instance, int64_t version, float epsilon) {
    msg::Schedule s;
    s.phase(1);
    s.training_slot(0);
    s.epsilon(epsilon);
    s.learner_version(version);
    s.learner_instance(instance);
    fuzz::append_sample(seq, 1, fuzz::encode_sample<msg::SchedulePubSubType>(s));
  };
  auto blob = [&](uint8_t model, int64_t version, size_t bytes, size_t chunk_bytes) {
    std::vector<uint8_t> b(bytes);
    for (size_t i = 0; i < bytes; ++i) b[i] = static_cast<uint8_t>(i * 7 + model);
    const net::ChunkSplitter split(b, chunk_bytes);
    for (uint32_t i = 0; i < split.chunks(); ++i) {
      const auto [p, n] = split.chunk(split.chunks() - 1 - i);  // last chunk first
      msg::WeightsChunk c;
      c.model(model);
      c.version(version);
      c.chunk(split.chunks() - 1 - i);
      c.chunks(split.chunks());
      c.total_bytes(split.total_bytes());
      c.checksum(split.checksum());
      c.bytes(std::vector<uint8_t>(p, p + n));
      c.learner_instance(chunk_instance);
      fuzz::append_sample(seq, 0, fuzz::encode_sample<msg::WeightsChunkPubSubType>(c));
      if (i == 0) fuzz::append_sample(seq, 0, fuzz::encode_sample<msg::WeightsChunkPubSubType>(c));  // a duplicate
    }
  };
  announce(11, 5, 3);
  schedule(11, 5, 0.5f);
  blob(1, 5, 100, 32);
  blob(2, 4, 64, 64);
  blob(0, 5, 40, 16);
  blob(1, 3, 10, 4);  // stale
  fuzz::write_file(dir + "/weights", seq.data(), seq.size());
  announce(12, 1, 3);  // a restarted learner renumbers from its checkpoint
  chunk_instance = 12;
  schedule(12, 1, 0.1f);
  blob(1, 1, 50, 20);
  schedule(12, 2, 2.0f);  // epsilon out of range: ignored
  fuzz::write_file(dir + "/restart", seq.data(), seq.size());
  seq.clear();
  announce(21, 0, 7);  // a learner this actor does not fit (VFN+P frames)
  chunk_instance = 21;
  blob(1, 1, 50, 20);
  fuzz::write_file(dir + "/misfit", seq.data(), seq.size());
  seq.clear();
  announce(99, 0, 3, 2000);  // an impostor heard first, then the learner that started earlier, every second
  for (int k = 0; k < 6; ++k) {
    announce(31, 0, 3, 1000, 10, 2);
    announce(99, 0, 3, 2000, 1, 2);
  }
  chunk_instance = 31;
  blob(1, 1, 50, 20);
  fuzz::write_file(dir + "/impostor", seq.data(), seq.size());
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  foresight::fuzz::quiet_log();
  if (const char* dir = std::getenv("FORESIGHT_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace foresight;
  actor::WeightsInbox inbox(own_contract());
  // One sample object per topic, reused as on_data_available does (a sample that fails to decode
  // keeps what the previous one left in the fields it did not reach).
  msg::WeightsChunk c;
  msg::Schedule sc;
  msg::LearnerAnnouncement an;
  fuzz::Bytes in(data, size);
  double now = 0;
  while (!in.empty()) {
    const uint8_t kind = in.get<uint8_t>();
    const uint16_t length = in.get<uint16_t>();
    const std::vector<uint8_t> payload = in.take(length);
    now += 0.1 * (kind / 3 + 1);
    if (kind % 3 == 2) {
      (void)fuzz::decode_sample<msg::LearnerAnnouncementPubSubType>(payload.data(), payload.size(), &an);
      const int writers = in.empty() ? 1 : in.get<uint8_t>() % 4;
      inbox.add_announcement(an, now, writers);
    } else if (kind % 3 == 0) {
      (void)fuzz::decode_sample<msg::WeightsChunkPubSubType>(payload.data(), payload.size(), &c);
      // A chunk may announce up to ChunkAssembler's 1 GiB, which the assembler then allocates and
      // zeroes: a 50-byte sample costs ~1 s under ASan (reported in docs/fuzzing.md). Above 16 MiB
      // the harness skips the chunk so that the fuzzer explores the rest instead of memset.
      if (c.total_bytes() > (16u << 20)) continue;
      inbox.add_chunk(c);
    } else {
      (void)fuzz::decode_sample<msg::SchedulePubSubType>(payload.data(), payload.size(), &sc);
      inbox.add_schedule(sc);
    }
    for (int model = 0; model < actor::WeightsInbox::kModels; ++model) {
      std::vector<uint8_t> blob;
      (void)inbox.take_weights(model, &blob);
      (void)inbox.completed(model);
    }
    msg::Schedule s;
    (void)inbox.schedule(&s);
    (void)inbox.learner_fits();
    (void)inbox.misfit();
    (void)inbox.rejections().text();
    (void)inbox.followed_instance();
    (void)inbox.learner_switches();
    (void)inbox.known_version();
  }
  return 0;
}
