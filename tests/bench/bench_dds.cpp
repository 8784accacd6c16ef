// DDS transport benchmarks between two processes on one host (run both roles, see
// tests/bench/run_dds_bench.sh):
//   throughput: a writer sends N transition batches of B bytes of frames as fast as the reliable
//               writer accepts them; the reader counts samples and bytes, and reports samples/s,
//               MB/s and losses (gaps in sequence numbers).
//   loaned:     the same as throughput with the bounded, plain LoanedBatch through data-sharing and
//               loaned samples (one host only): what a bounded transitions type would reach.
//   weights:    a writer broadcasts a blob of M MB in chunks K times; the reader reports the
//               latency from the first chunk's write to the verified blob (p50, p99).
#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/process.hpp"
#include "weight_broadcaster.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>

#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

using namespace foresight;
using namespace eprosima::fastdds::dds;

namespace {

uint64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);  // system-wide: comparable across processes on one host
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ULL + static_cast<uint64_t>(ts.tv_nsec);
}

void wait_matched(DataWriter* w, double timeout) {
  const double t0 = monotonic_seconds();
  PublicationMatchedStatus st;
  do {
    w->get_publication_matched_status(st);
    if (st.current_count > 0) return;
    usleep(10000);
  } while (monotonic_seconds() - t0 < timeout);
  throw std::runtime_error("no reader matched");
}

/// What a throughput reader counts: samples, bytes, gaps and duplicates in the sequence numbers.
struct SequenceTally {
  void add(uint64_t seq, uint64_t sample_bytes) {
    if (samples == 0) first_ns = now_ns();
    last_ns = now_ns();
    if (seq < next) ++duplicates;
    if (seq > next) gaps += seq - next;
    next = seq + 1;
    bytes += sample_bytes;
    ++samples;
  }
  /// Waits until `want` samples arrived or `timeout` passed, prints the reader's line (`extra()`
  /// after the duplicates) and returns the exit code: 0 only if all arrived, none lost or repeated.
  int report(long want, double timeout, const std::function<std::string()>& extra = [] { return std::string(); }) const {
    const double t0 = monotonic_seconds();
    while (samples < static_cast<uint64_t>(want) && monotonic_seconds() - t0 < timeout) usleep(5000);
    const double secs = (last_ns - first_ns) / 1e9;
    std::printf("reader: %lu/%ld samples, %lu lost, %lu duplicates%s, %.0f samples/s, %.1f MB/s\n",
                (unsigned long)samples.load(), want, (unsigned long)gaps, (unsigned long)duplicates, extra().c_str(),
                secs > 0 ? (samples - 1) / secs : 0.0, secs > 0 ? bytes / secs / 1e6 : 0.0);
    return samples == static_cast<uint64_t>(want) && gaps == 0 && duplicates == 0 ? 0 : cli::kExitError;
  }
  std::atomic<uint64_t> samples{0};
  uint64_t bytes = 0, gaps = 0, duplicates = 0, next = 0, first_ns = 0, last_ns = 0;
};

class Counter : public DataReaderListener {
 public:
  void on_data_available(DataReader* r) override {
    msg::TransitionBatch b;
    SampleInfo info;
    while (r->take_next_sample(&b, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      uint64_t frames = 0;
      for (const auto& s : b.steps()) frames += s.frame().size();
      tally.add(b.sequence_number(), frames);
    }
  }
  SequenceTally tally;
};

class LoanedCounter : public DataReaderListener {
 public:
  void on_data_available(DataReader* r) override {
    FASTDDS_SEQUENCE(Seq, msg::LoanedBatch);
    Seq data;
    SampleInfoSeq infos;
    while (r->take(data, infos) == ReturnCode_t::RETCODE_OK) {  // loans: no copy out of the segment
      for (LoanableCollection::size_type i = 0; i < data.length(); ++i) {
        if (!infos[i].valid_data) continue;
        const msg::LoanedBatch& b = data[i];
        const uint64_t seq = b.sequence_number();
        const uint64_t bytes = b.bytes();
        // with data-sharing the writer may reuse the slot once the reader holds the sample: what
        // was read counts only if the sample was not overwritten meanwhile
        if (!r->is_sample_valid(&data[i], &infos[i])) {
          ++overwritten;
          continue;
        }
        tally.add(seq, bytes);
      }
      r->return_loan(data, infos);
    }
  }
  SequenceTally tally;
  uint64_t overwritten = 0;
};

class WeightsLatency : public DataReaderListener {
 public:
  void on_data_available(DataReader* r) override {
    msg::WeightsChunk c;
    SampleInfo info;
    while (r->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::vector<uint8_t> blob;
      if (assembler.add(c.version(), c.chunk(), c.chunks(), c.total_bytes(), c.checksum(), c.bytes(), &blob)) {
        uint64_t sent = 0;
        std::memcpy(&sent, blob.data(), sizeof sent);
        std::lock_guard<std::mutex> lock(mu);
        latencies_ms.push_back((now_ns() - sent) / 1e6);
      }
    }
  }
  net::ChunkAssembler assembler;
  std::mutex mu;
  std::vector<double> latencies_ms;
};

struct Args {
  long samples = 20000, bytes = 100000, count = 50, chunk = 1 << 20;
  double mb = 10, timeout = 120;
};

int run(const std::string& role, const Args& a) {
  const long samples = a.samples;
  const long bytes = a.bytes;
  const double mb = a.mb;
  const long count = a.count;
  const long chunk = a.chunk;
  const double timeout = a.timeout;
  net::Participant p("foresight-bench-" + role);
  if (role == "throughput-pub") {
    DataWriter* w = p.writer(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_writer");
    wait_matched(w, timeout);
    msg::TransitionBatch b;
    b.channels(4);
    b.height(32);
    b.width(128);
    msg::AgentStep s;
    s.frame().assign(static_cast<size_t>(bytes), 7);
    b.steps().push_back(s);
    const uint64_t t0 = now_ns();
    uint64_t retries = 0;
    for (long k = 0; k < samples; ++k) {
      b.sequence_number(static_cast<uint64_t>(k));
      while (!w->write(&b)) ++retries;  // false: the history stayed full for max_blocking_time
    }
    w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<int>(timeout), 0));
    const double secs = (now_ns() - t0) / 1e9;
    std::printf("writer: %ld samples of %ld B in %.3f s (%.0f samples/s), %lu blocked writes retried\n", samples, bytes,
                secs, samples / secs, (unsigned long)retries);
  } else if (role == "throughput-sub") {
    Counter counter;
    p.reader(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_reader", &counter);
    return counter.tally.report(samples, timeout);
  } else if (role == "loaned-pub") {
    DataWriter* w = p.writer(p.topic("foresight/bench_loaned", new msg::LoanedBatchPubSubType()), "loaned_writer");
    wait_matched(w, timeout);
    const uint64_t t0 = now_ns();
    uint64_t retries = 0;
    for (long k = 0; k < samples; ++k) {
      void* sample = nullptr;
      while (w->loan_sample(sample) != ReturnCode_t::RETCODE_OK) {
        ++retries;  // every sample of the pool is in flight
        usleep(100);
      }
      auto* b = static_cast<msg::LoanedBatch*>(sample);
      b->sequence_number(static_cast<uint64_t>(k));
      b->bytes(static_cast<uint32_t>(b->data().size()));
      b->data()[0] = static_cast<uint8_t>(k);  // the frames: written in place, not copied
      while (!w->write(sample)) ++retries;
    }
    w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<int>(timeout), 0));
    const double secs = (now_ns() - t0) / 1e9;
    std::printf("writer: %ld loaned samples of %zu B in %.3f s (%.0f samples/s), %lu waits\n", samples,
                msg::LoanedBatch().data().size(), secs, samples / secs, (unsigned long)retries);
  } else if (role == "loaned-sub") {
    LoanedCounter counter;
    p.reader(p.topic("foresight/bench_loaned", new msg::LoanedBatchPubSubType()), "loaned_reader", &counter);
    return counter.tally.report(samples, timeout,
                                [&] { return ", " + std::to_string(counter.overwritten) + " overwritten while held"; });
  } else if (role == "weights-pub") {
    DataWriter* w = p.writer(p.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_writer");
    wait_matched(w, timeout);
    learner_app::WeightBroadcaster broadcaster(w, static_cast<size_t>(chunk), 1);
    std::vector<uint8_t> blob(static_cast<size_t>(mb * 1e6));
    for (size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<uint8_t>(i * 31);
    for (long v = 0; v < count; ++v) {
      const uint64_t t = now_ns();
      std::memcpy(blob.data(), &t, sizeof t);
      broadcaster.publish(learner_app::Model::kOnline, v, blob);  // the learner's own code
      w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      usleep(100000);  // one broadcast at a time
    }
    std::printf("writer: %ld broadcasts of %.1f MB\n", count, mb);
  } else if (role == "weights-sub") {
    WeightsLatency lat;
    p.reader(p.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_reader", &lat);
    const double t0 = monotonic_seconds();
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(lat.mu);
        if (static_cast<long>(lat.latencies_ms.size()) >= count) break;
      }
      if (monotonic_seconds() - t0 > timeout) break;
      usleep(5000);
    }
    std::lock_guard<std::mutex> lock(lat.mu);
    auto v = lat.latencies_ms;
    std::sort(v.begin(), v.end());
    if (v.empty()) throw std::runtime_error("no broadcast received");
    std::printf("reader: %zu/%ld broadcasts, latency p50 %.2f ms, p99 %.2f ms, max %.2f ms\n", v.size(), count,
                v[v.size() / 2], v[std::min(v.size() - 1, static_cast<size_t>(v.size() * 0.99))], v.back());
  } else {
    throw std::invalid_argument("unknown role " + role);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DDS transport benchmarks between two processes on one host (run a -pub and its -sub).",
               "foresight_bench_dds"};
  app.require_subcommand(1);
  Args a;
  auto samples = [&](CLI::App* c) { cli::add_integer(*c, "--samples", a.samples, 1, 100000000, "transition batches"); };
  auto count = [&](CLI::App* c) { cli::add_integer(*c, "--count", a.count, 1, 100000, "weight broadcasts"); };
  auto timeout = [&](CLI::App* c) { cli::add_number(*c, "--timeout", a.timeout, 1, 3600, "give up after [s]"); };
  auto* tp = app.add_subcommand("throughput-pub", "send transition batches as fast as the reliable writer takes them");
  samples(tp);
  cli::add_integer(*tp, "--bytes", a.bytes, 1, 64000000, "frame bytes per batch");
  timeout(tp);
  auto* ts = app.add_subcommand("throughput-sub", "count batches and bytes; exit 1 on a loss or duplicate");
  samples(ts);
  timeout(ts);
  auto* lp = app.add_subcommand("loaned-pub", "send LoanedBatch samples (100 KB, bounded) through data-sharing with loans");
  samples(lp);
  timeout(lp);
  auto* ls = app.add_subcommand("loaned-sub", "count LoanedBatch samples taken with loans; exit 1 on a loss or duplicate");
  samples(ls);
  timeout(ls);
  auto* wp = app.add_subcommand("weights-pub", "broadcast a weight blob in chunks");
  cli::add_number(*wp, "--mb", a.mb, 0.001, 1000, "blob size [MB]");
  count(wp);
  cli::add_integer(*wp, "--chunk-bytes", a.chunk, 1024, 64000000, "bytes per chunk");
  timeout(wp);
  auto* ws = app.add_subcommand("weights-sub", "report the latency of each verified blob");
  count(ws);
  timeout(ws);
  return cli::run_cli("foresight_bench_dds", app, argc, argv,
                      [&] { return run(app.get_subcommands().at(0)->get_name(), a); });
}
