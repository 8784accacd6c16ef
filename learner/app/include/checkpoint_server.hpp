// The learner serves its checkpoints over DDS (foresight-eval --from-fleet; docs/distributed.md
// "Pulling checkpoints over DDS"): a CheckpointRequest on foresight/checkpoint_request names a
// requester, a request number and a weights version (-1: the newest); the answer on
// foresight/checkpoint_data is the checkpoint file in chunks (common/chunks.hpp, XXH3-64 of the
// whole file) with its JSON record, addressed to (requester, request), or one message whose
// `error` says why not. Requests are queued by the reader's listener and served one at a time by a
// thread of their own, so training goes on during a pull; a pull holds the file once (the chunks
// in the writer's bounded history beside it).
#pragma once

#include "foresight/nets/checkpoint.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

namespace eprosima::fastdds::dds {
class DataWriter;
}
namespace foresight::net {
class Participant;
}

namespace foresight::learner_app {

/// The checkpoint a request asks for, from `dir`: the newest valid one (version < 0), or the
/// newest valid one whose record holds weights version `version` (metrics.version). Unusable
/// checkpoints are logged and skipped. False with `error` set when there is none ("no checkpoint
/// of version 7 in this learner; newest is 12").
bool find_served_checkpoint(const std::string& dir, int64_t version, nets::CheckpointFiles* out, std::string* error);

/// The requests heard, waiting to be served (the reader's listener: declare it before the
/// participant, which calls it). A newer request of the same requester replaces its older ones;
/// at most kMaxQueued are kept (the oldest dropped, logged).
class CheckpointRequests : public eprosima::fastdds::dds::DataReaderListener {
 public:
  static constexpr size_t kMaxQueued = 16;
  /// Requests admitted: a bucket of kBurst, refilled at kPerMinute a minute (3,000 requests in
  /// 0.2 s made the learner serve 203 MB and write 3,076 log lines); the rest are refused and
  /// counted, logged once per 100.
  static constexpr double kBurst = 8, kPerMinute = 20;
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void add(const foresight::msg::CheckpointRequest& request);
  /// The same at time `now` [s, monotonic] (tests).
  void add(const foresight::msg::CheckpointRequest& request, double now);
  uint64_t rate_refused();
  /// Waits up to `wait_s` for the next request; false if none came (or close() was called).
  bool next(foresight::msg::CheckpointRequest* out, double wait_s);
  /// Whether a newer request of `r`'s requester is waiting (then `r` is not worth finishing).
  bool superseded(const foresight::msg::CheckpointRequest& r);
  void close();
  size_t queued();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<foresight::msg::CheckpointRequest> queue_;
  bool closed_ = false;
  double tokens_ = kBurst, tokens_at_ = -1;
  uint64_t rate_refused_ = 0, dropped_ = 0;
};

/// What the server has done, for the log and the tests.
struct ServeCounts {
  std::atomic<uint64_t> served{0}, refused{0}, aborted{0}, bytes{0};
};

/// Serves the queued requests from a thread of its own until it is destroyed: declare it after
/// the participant, so that the thread ends before the participant deletes the writer.
class CheckpointServer {
 public:
  /// `bytes_per_s` > 0 paces a pull (learner.checkpoint_serve_bytes_per_s) so that it leaves the
  /// link to the transitions; 0 sends as fast as the writer takes it.
  CheckpointServer(net::Participant& participant, CheckpointRequests& requests, std::string dir, size_t chunk_bytes,
                   double bytes_per_s, uint64_t instance);
  ~CheckpointServer();
  CheckpointServer(const CheckpointServer&) = delete;
  CheckpointServer& operator=(const CheckpointServer&) = delete;
  const ServeCounts& counts() const { return counts_; }

 private:
  void run();
  void serve(const foresight::msg::CheckpointRequest& r);
  /// Writes `m`; false (logged) when the requester is gone or the writer gave up.
  bool send(foresight::msg::CheckpointChunk& m, const foresight::msg::CheckpointRequest& r);

  CheckpointRequests& requests_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::string dir_;
  size_t chunk_bytes_;
  double bytes_per_s_;
  uint64_t instance_;
  ServeCounts counts_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace foresight::learner_app
