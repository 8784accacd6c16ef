// What one AV sees, predicts and is refused, for foresight-monitor's page (issue 26,
// docs/distributed.md "The fleet in a browser"). While a WatchRequest for this actor holds (the
// monitor renews it every second while a page shows the AV; a lease of at most 10 s), record()
// keeps the watched AV's frames and the chain's predictions of the last M steps and publishes an
// AvView at most twice a second: the VelocityMap now, K, the network's values of the five actions,
// what the prioritizer checked and masked (safe score and minimum TTC per action), the action
// taken, and the M frames the chain predicted M steps ago beside the M frames that then came.
// Nobody watching, the actor's step reads the clock once and watched() is one atomic load;
// record() is not called: the fleet pays nothing measurable (docs/distributed.md).
// Only the actor's first environment is watched. Requests are bounded: one holds at a time (the
// newest), a slot beyond the environment's AVs is ignored, the lease is capped.
#pragma once

#include "foresight/transport/dds.hpp"
#include "foresight/common/frame_codec.hpp"
#include "foresight/decision/policy.hpp"
#include "foresight/env/env.hpp"
#include "foresight/safety/prioritizer.hpp"

#include "foresightPubSubTypes.h"

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <vector>

namespace foresight::actor {

class AvWatch : public eprosima::fastdds::dds::DataReaderListener {
 public:
  static constexpr double kMaxLeaseS = 10;
  static constexpr double kPublishPeriodS = 0.5;
  using Sink = std::function<void(const msg::AvView&)>;

  /// `predicted_frames`: M, the chain's steps (0: the approach predicts nothing).
  AvWatch(uint32_t actor, const FrameCodec& codec, int predicted_frames);
  /// The request reader and the view writer on `p` (status QoS: best effort, keep last).
  void subscribe(net::Participant& p);
  /// Views go to `sink` instead of a DDS writer (the benchmark, tests).
  void send_to(Sink sink) { sink_ = std::move(sink); }
  /// A request for this actor, as the reader takes it (public for tests and the benchmark).
  void request(const msg::WatchRequest& r, double now);

  /// True while a request holds at `now` (monotonic seconds).
  bool watched(double now) const { return now < until_.load(std::memory_order_relaxed); }
  /// One policy step of environment 0 after policy.choose(): keeps the watched AV's frame and
  /// prediction, and publishes a view when one is due. `choices` empty: no prioritizer.
  void record(double now, const env::MultiAgentEnv& env, uint64_t episode, const decision::Policy& policy,
              const std::vector<sim::MetaAction>& actions, const std::vector<int>& online,
              const std::vector<safety::SafeChoice>& choices);

  uint64_t views_sent() const { return views_sent_; }
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;

 private:
  struct Past {
    uint32_t t = 0;
    std::vector<uint8_t> frame, predicted;
    int64_t hpn_version = -1;
  };
  void publish(const env::MultiAgentEnv& env, int slot, uint64_t episode, const decision::Policy& policy,
               const std::vector<sim::MetaAction>& actions, const std::vector<int>& online,
              const std::vector<safety::SafeChoice>& choices);

  const uint32_t actor_;
  const FrameCodec& codec_;
  const int m_;
  std::atomic<double> until_{0};
  std::atomic<int> slot_{0};
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  Sink sink_;
  std::deque<Past> past_;  // the watched AV's last M + 1 steps, oldest first
  int past_slot_ = -1;
  uint64_t past_episode_ = 0;
  double last_publish_ = -1e9;
  uint64_t views_sent_ = 0;
  msg::AvView view_;
};

}  // namespace foresight::actor
