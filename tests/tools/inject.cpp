// foresight-inject: publishes deliberately malformed or forged messages, for the fault tests:
// transition batches (wrong frame size, NaN reward, action out of range, wrong frame dimensions),
// and, posing as the learner on the domain (it reads the learner's announcement for its
// instance), weights of version 2^60, schedules with a NaN epsilon or slot 999, and episode
// summaries with a NaN DT; and, posing as a learner that serves checkpoints, answers to checkpoint
// requests (foresight-eval --from-fleet) whose chunks do not add up to their checksum; and
// learner announcements of a learner "older" than the running one (started at 0), which once
// stopped it (older-learner); and process statuses whose host is not UTF-8 and carries terminal
// escapes (bad-status: one made foresight-monitor --json exit); a fitting impostor of the running
// learner (its announcement with another instance and a later start, re-announced every 0.5 s:
// impostor); new learner instances announced every 0.3 s (announce-churn: every checkpoint pull
// failed); a reader of transitions and episodes outside any learner's partition that never takes
// a sample (slow-reader: it stopped every actor); a checkpoint whose data is garbage under a
// consistent record and checksum, made from a real one (forged-checkpoint --from DIR). Transitions
// and summaries go into the learner's partition (read from its announcement), as a peer would.
#include "foresight/common/checksum.hpp"
#include "foresight/common/chunks.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>

using namespace foresight;
using namespace eprosima::fastdds::dds;

namespace {

/// Waits until `wr` has a reader or `wait` seconds have passed.
void wait_for_reader(DataWriter* wr, double wait, const char* who) {
  const double t0 = monotonic_seconds();
  PublicationMatchedStatus st;
  do {
    wr->get_publication_matched_status(st);
    if (st.current_count > 0) return;
    usleep(20000);
  } while (monotonic_seconds() - t0 < wait);
  throw std::runtime_error(std::string("no ") + who + " matched within --wait seconds");
}

/// The instance of the learner on the domain, from its announcement (the first one heard: not
/// this injector's own).
struct LearnerSpy : DataReaderListener {
  std::atomic<uint64_t> instance{0};
  std::mutex mu;
  msg::LearnerAnnouncement first;
  void on_data_available(DataReader* r) override {
    msg::LearnerAnnouncement a;
    SampleInfo info;
    while (r->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || instance != 0) continue;
      std::lock_guard<std::mutex> lock(mu);
      first = a;
      instance = a.learner_instance();
    }
  }
  /// Waits for a learner's announcement; throws after `wait` seconds.
  void await(net::Participant& p, double wait) {
    p.reader(p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()), "latest_reader", this);
    const double t0 = monotonic_seconds();
    while (instance == 0 && monotonic_seconds() - t0 < wait) usleep(20000);
    if (instance == 0) throw std::runtime_error("no learner announcement within --wait seconds");
  }
};

double wall_now() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

/// impostor / announce-churn: `count` announcements every `period_s`, a copy of the real learner's
/// (its contract: the actors fit it) with another instance (churn: a new one each time) and a
/// start an hour after the real one's (the real learner keeps the domain by the learners' rule).
int announce_impostor(net::Participant& p, LearnerSpy& spy, long count, double period_s, bool churn) {
  DataWriter* wr = p.writer(p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()), "latest_writer");
  msg::LearnerAnnouncement a;
  {
    std::lock_guard<std::mutex> lock(spy.mu);
    a = spy.first;
  }
  a.host(a.host() + " (impostor)");
  a.pid(4242);
  a.started(a.started() + 3600);
  a.version(0);
  a.hpn_version(-1);
  const uint64_t base = 0x1111000000000000ULL | (new_process_instance() & 0xffffffffULL);
  // a script waits for this line before it stops the learner that was copied
  std::printf("copied the announcement of learner instance %llx; announcing\n", static_cast<unsigned long long>(spy.instance));
  std::fflush(stdout);
  for (long k = 0; k < count; ++k) {
    a.learner_instance(base + static_cast<uint64_t>(churn ? k : 0));
    wr->write(&a);
    usleep(static_cast<useconds_t>(period_s * 1e6));
  }
  std::printf("injected %ld announcement(s) of %s, instance %llx\n", count, churn ? "new learner instances" : "an impostor",
              static_cast<unsigned long long>(base));
  return 0;
}

/// slow-reader: reliable KEEP_ALL readers of transitions and episodes with room for 4 samples,
/// never read, for `seconds`; prints how many actor writers they matched.
int slow_reader(net::Participant& p, double seconds, const std::string& partition) {
  DataReader* t = p.reader(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "slow_reader", nullptr, partition);
  DataReader* e = p.reader(p.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "slow_reader", nullptr, partition);
  usleep(static_cast<useconds_t>(seconds * 1e6));
  SubscriptionMatchedStatus st, se;
  t->get_subscription_matched_status(st);
  e->get_subscription_matched_status(se);
  std::printf("slow reader: matched %d transitions writer(s) and %d episodes writer(s) in %.0f s\n", st.total_count,
              se.total_count, seconds);
  return 0;
}

/// Poses as a learner (a new instance, host "... (forged)") that answers `count` checkpoint
/// requests with `data` under `record` in chunks of `chunk_bytes`; `flip_chunk` >= 0: one byte of
/// that chunk flipped after the checksum was taken. Returns the answers given.
long serve_checkpoint_requests(net::Participant& p, uint64_t instance, const std::vector<uint8_t>& data, const std::string& record,
                               int64_t version, int64_t updates, size_t chunk_bytes, int flip_chunk, long count, double wait) {
  DataWriter* learner = p.writer(p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()), "latest_writer");
  DataReader* requests = p.reader(p.topic(net::kCheckpointRequestTopic, new msg::CheckpointRequestPubSubType()),
                                  "checkpoint_request_reader");
  DataWriter* out = p.writer(p.topic(net::kCheckpointDataTopic, new msg::CheckpointChunkPubSubType()), "checkpoint_data_writer");
  msg::LearnerAnnouncement a;
  a.learner_instance(instance);
  a.host(host_name() + " (forged)");
  a.pid(static_cast<uint32_t>(getpid()));
  a.started(wall_now());
  a.checkpoint_dir("nowhere");
  learner->write(&a);
  const net::ChunkSplitter split(data, chunk_bytes);
  long answered = 0;
  const double t0 = monotonic_seconds();
  while (answered < count) {
    if (monotonic_seconds() - t0 > wait) throw std::runtime_error("no checkpoint request within --wait seconds");
    msg::CheckpointRequest r;
    SampleInfo info;
    if (requests->take_next_sample(&r, &info) != ReturnCode_t::RETCODE_OK) {
      usleep(20000);
      continue;
    }
    if (!info.valid_data) continue;
    msg::CheckpointChunk m;
    m.requester(r.requester());
    m.request(r.request());
    m.learner_instance(instance);
    m.version(version);
    m.updates(updates);
    m.record(record);
    m.chunks(split.chunks());
    m.total_bytes(split.total_bytes());
    m.checksum(split.checksum());
    for (uint32_t c = 0; c < split.chunks(); ++c) {
      const auto [bytes, n] = split.chunk(c);
      m.chunk(c);
      m.bytes().assign(bytes, bytes + n);
      if (static_cast<int>(c) == flip_chunk) m.bytes()[10] ^= 0x40;
      out->write(&m);
    }
    ++answered;
  }
  out->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  return answered;
}

/// forged-checkpoint: the newest checkpoint of `dir` with a byte of its online weights flipped and
/// the record's checksum made to fit, served to `count` requests.
int serve_forged_checkpoint(net::Participant& p, const std::string& dir, long count, double wait) {
  std::string newest;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    const std::string name = f.path().filename().string();
    if (name.size() == 21 && name.rfind("vfn-", 0) == 0 && f.path().extension() == ".json" && name > newest) newest = name;
  }
  if (newest.empty()) throw std::runtime_error("no checkpoint record vfn-<12 digits>.json in " + dir);
  std::ifstream rf(dir + "/" + newest);
  nlohmann::json record = nlohmann::json::parse(rf);
  std::ifstream df(dir + "/" + record.at("checkpoint_file").get<std::string>(), std::ios::binary);
  std::vector<uint8_t> data((std::istreambuf_iterator<char>(df)), std::istreambuf_iterator<char>());
  if (data.size() < 200) throw std::runtime_error("checkpoint data too short to forge");
  data[100] ^= 0x5a;  // inside the online weights (after its 8-byte length)
  char checksum[24];
  std::snprintf(checksum, sizeof checksum, "%016llx", static_cast<unsigned long long>(xxh3_64(data.data(), data.size())));
  record["checkpoint_checksum"] = checksum;
  const long answered = serve_checkpoint_requests(p, 0xf0e9edULL, data, record.dump(2) + "\n",
                                                  record.at("metrics").value("version", int64_t{0}),
                                                  record.at("updates").get<int64_t>(), 1 << 20, -1, count, wait);
  std::printf("served %ld forged checkpoint(s) (%s with a flipped weights byte and a fitting checksum)\n", answered,
              newest.c_str());
  return 0;
}

/// corrupt-checkpoint-chunk: answers `count` checkpoint requests with a 4000-byte file in 4 chunks
/// whose second chunk has one byte flipped (the checksum is the unflipped file's).
int serve_corrupt_checkpoints(net::Participant& p, long count, double wait) {
  const uint64_t instance = 0xbadc0ffeeULL;
  const long answered = serve_checkpoint_requests(p, instance, std::vector<uint8_t>(4000, 7), "{}", 3, 30, 1000, 1, count, wait);
  std::printf("injected %ld checkpoint answer(s) with a corrupt chunk as learner instance %llu\n", answered,
              static_cast<unsigned long long>(instance));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Publishes deliberately malformed or forged messages for the fleet's fault tests.", "foresight-inject"};
  std::string kind = "wrong-size";
  long count = 1;
  int c = 4, h = 32, w = 128;
  double wait = 10, seconds = 10;
  std::string from;
  cli::add_choice(app, "--kind", kind,
                  {"wrong-size", "nan", "bad-action", "wrong-dims", "forged-weights", "bad-schedule", "nan-summary",
                   "corrupt-checkpoint-chunk", "older-learner", "bad-status", "impostor", "announce-churn", "slow-reader",
                   "forged-checkpoint"},
                  "what is wrong");
  app.add_option("--from", from, "forged-checkpoint: the checkpoint directory whose newest checkpoint is forged");
  cli::add_number(app, "--seconds", seconds, 0.1, 3600, "slow-reader: how long the readers stay");
  bool in_partition = false;
  app.add_flag("--in-learner-partition", in_partition,
               "slow-reader: read in the partition of the learner on the domain (a deliberate peer), not outside it");
  cli::add_integer(app, "--count", count, 1, 1000000, "malformed steps in the batch (messages for the other kinds)");
  cli::add_integer(app, "--channels", c, 1, 64, "VM channels of the frames");
  cli::add_integer(app, "--height", h, 1, 4096, "VM height [px]");
  cli::add_integer(app, "--width", w, 1, 4096, "VM width [px]");
  cli::add_number(app, "--wait", wait, 0, 600, "how long to wait for a learner / an actor [s]");
  return cli::run_cli("foresight-inject", app, argc, argv, [&] {
    LearnerSpy spy;
    net::Participant p("foresight-inject");
    if (kind == "corrupt-checkpoint-chunk") return serve_corrupt_checkpoints(p, count, wait);
    if (kind == "forged-checkpoint") {
      if (from.empty()) throw cli::UsageError("--kind forged-checkpoint needs --from DIR");
      return serve_forged_checkpoint(p, from, count, wait);
    }
    if (kind == "slow-reader" && !in_partition) return slow_reader(p, seconds, "");
    if (kind == "slow-reader") {  // a peer that reads the learner's partition off its announcement
      spy.await(p, wait);
      return slow_reader(p, seconds, net::learner_partition(spy.instance));
    }
    if (kind == "impostor" || kind == "announce-churn") {
      spy.await(p, wait);
      return announce_impostor(p, spy, count, kind == "impostor" ? 0.5 : 0.3, kind == "announce-churn");
    }
    if (kind == "bad-status") {
      DataWriter* wr = p.writer(p.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_writer");
      wait_for_reader(wr, wait, "monitor");
      msg::ProcessStatus st;
      st.role("actor");
      st.host("\xff\xfe\x1b[2Jevil\xc3");
      st.rejections("\x1b]0;owned\x07");
      for (long k = 0; k < count; ++k) {
        st.pid(static_cast<uint32_t>(4242 + k));
        wr->write(&st);
        usleep(100000);
      }
      wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      std::printf("injected %ld status(es) with a host that is not UTF-8\n", count);
      return 0;
    }
    if (kind == "older-learner") {
      DataWriter* wr = p.writer(p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()), "latest_writer");
      wait_for_reader(wr, wait, "learner");
      msg::LearnerAnnouncement a;
      a.host("forged\x1b[31m host");
      a.pid(1);
      a.started(0);  // older than any learner
      a.checkpoint_dir("nowhere");
      for (long k = 0; k < count; ++k) {
        a.learner_instance(0xf0f0f0f0ULL + static_cast<uint64_t>(k));
        wr->write(&a);
        usleep(100000);
      }
      wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      usleep(500000);
      std::printf("injected %ld announcement(s) of an older learner\n", count);
      return 0;
    }
    spy.await(p, wait);  // every kind below poses as the learner or writes into its partition
    const std::string partition = net::learner_partition(spy.instance);
    if (kind == "forged-weights") {
      DataWriter* wr = p.writer(p.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_writer");
      wait_for_reader(wr, wait, "actor");
      const std::vector<uint8_t> blob(1000, 3);
      const net::ChunkSplitter split(blob, 1000);
      msg::WeightsChunk m;
      m.model(1);
      m.version(int64_t{1} << 60);
      m.chunk(0);
      m.chunks(1);
      m.total_bytes(blob.size());
      m.checksum(split.checksum());
      m.bytes() = blob;
      m.learner_instance(spy.instance);
      for (long k = 0; k < count; ++k) wr->write(&m);
      wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      std::printf("injected %ld weights blob(s) of version 2^60 as learner instance %llu\n", count,
                  static_cast<unsigned long long>(spy.instance.load()));
      return 0;
    }
    if (kind == "bad-schedule") {
      DataWriter* wr = p.writer(p.topic(net::kScheduleTopic, new msg::SchedulePubSubType()), "latest_writer");
      wait_for_reader(wr, wait, "actor");
      for (long k = 0; k < count; ++k) {
        msg::Schedule s;
        s.learner_instance(spy.instance);
        s.epsilon(std::nanf(""));
        wr->write(&s);
        // writer and reader keep the last sample only (the schedule's QoS): let this one be taken first
        wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
        usleep(300000);
        s.epsilon(0.5f);
        s.training_slot(999);
        wr->write(&s);
        wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      }
      wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      std::printf("injected %ld schedule(s) with a NaN epsilon and %ld with slot 999\n", count, count);
      return 0;
    }
    if (kind == "nan-summary") {
      DataWriter* wr = p.writer(p.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "transitions_writer", nullptr,
                                partition);
      wait_for_reader(wr, wait, "learner");
      for (long k = 0; k < count; ++k) {
        msg::EpisodeSummary e;
        e.actor(4000);
        e.episode(static_cast<uint64_t>(k));
        e.dt_av(std::nanf(""));
        wr->write(&e);
      }
      wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      std::printf("injected %ld episode summaries with a NaN DT\n", count);
      return 0;
    }
    DataWriter* wr = p.writer(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_writer", nullptr,
                              partition);
    wait_for_reader(wr, wait, "learner");
    msg::TransitionBatch b;
    b.actor(4000);
    b.actor_instance(new_process_instance());  // each injector run is a process of its own
    b.channels(static_cast<uint16_t>(kind == "wrong-dims" ? c + 1 : c));
    b.height(static_cast<uint16_t>(h));
    b.width(static_cast<uint16_t>(w));
    for (long k = 0; k < count; ++k) {
      msg::AgentStep s;
      s.stream(42);
      s.t(static_cast<uint32_t>(k));
      s.action(kind == "bad-action" ? 17 : 1);
      s.reward(kind == "nan" ? std::nanf("") : 0.5f);
      s.frame().assign(static_cast<size_t>(c) * h * w + (kind == "wrong-size" ? 7 : 0), 10);
      b.steps().push_back(s);
    }
    b.sequence_number(0);
    wr->write(&b);
    wr->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
    std::printf("injected %ld malformed step(s) of kind %s\n", count, kind.c_str());
    return 0;
  });
}
