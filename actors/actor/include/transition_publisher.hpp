// The actor's outgoing transitions: steps are batched until their frames reach batch_bytes, then
// the batch is closed (numbered per actor) and queued; queued batches go to the writer while a
// learner is matched, and are held (at most buffer_batches, oldest dropped first) while none is.
// Nothing is lost to a link that goes down: a batch written is kept until the writer reports every
// written sample acknowledged; when a learner is unmatched (a cut link, a killed learner: its lease
// ran out) the unacknowledged batches go back to the front of the queue and are sent again once a
// learner is matched (the learner drops the ones it had already received: same actor instance and
// sequence number). The sink is a few functions so that the queue is testable without DDS. Each batch sent records the
// policy lag: learner versions between the newest policy that acted in it and the newest learner
// version the actor knew when it sent it (never negative; -1 while no learner version is known).
#pragma once

#include "foresightPubSubTypes.h"

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>

namespace eprosima::fastdds::dds {
class DataWriter;
}

namespace foresight::actor {

struct PublisherConfig {
  uint32_t actor = 0;
  uint16_t channels = 0, height = 0, width = 0;
  float frame_value_max = 1.0f;  ///< the frame code of every batch (common/frame_codec.hpp)
  size_t batch_bytes = 100000;   ///< close a batch once its frames reach this size [bytes]
  size_t buffer_batches = 512;   ///< batches held while no learner is matched
  uint64_t actor_instance = 0;   ///< this process (new_process_instance): a restarted actor is not a resent batch
  double confirm_grace_s = 0.5;  ///< an acknowledgment counts once no reader was unmatched this long after it [s]
};

struct TransitionSink {
  std::function<bool()> matched;                                         ///< a learner is there
  std::function<bool(const foresight::msg::TransitionBatch&)> write;     ///< false: try again later
  /// Every sample written so far is acknowledged by every matched reader (empty: always).
  std::function<bool()> acknowledged = nullptr;
  /// How many times a reader was unmatched so far (empty: never).
  std::function<uint64_t()> unmatched = nullptr;
};

/// The sink of the DDS writer `*writer` (read at each call: the actor renews it, learner_replaced):
/// matched = a reader (the learner) is matched, write = DataWriter::write.
TransitionSink dds_sink(eprosima::fastdds::dds::DataWriter* const* writer);

class TransitionPublisher {
 public:
  TransitionPublisher(const PublisherConfig& config, TransitionSink sink);
  /// Appends a step; closes the batch when its frames reach batch_bytes.
  void add(foresight::msg::AgentStep&& step);
  /// Closes the open batch (if it has steps) and flushes.
  void close_batch();
  /// Sends held batches while a learner is matched and the writer takes them.
  void flush();
  /// close_batch(), then flushes until nothing is held or `timeout_s` has passed.
  void drain(double timeout_s);
  /// Where the newest learner version the actor knows comes from (WeightsInbox::known_version;
  /// -1: none yet). Without it every batch's lag is -1.
  void track_learner_version(std::function<int64_t()> known_version) { known_version_ = std::move(known_version); }

  /// The batches (steps) written at least once, each counted at its first write: a batch sent
  /// again after a learner was lost is not counted twice, nor uncounted when it is then dropped or
  /// still held at the end (the learner may well have received it the first time).
  uint64_t sent_batches() const { return sent_batches_; }
  uint64_t sent_steps() const { return sent_steps_; }
  uint64_t dropped() const { return dropped_; }
  size_t held() const { return held_.size(); }
  /// The AV steps (not final observations, not unsafe-marked) in what is held and in the open
  /// batch: what a learner will receive from this actor before anything new (the rate limiter's
  /// count after a learner is replaced).
  uint64_t pending_av_steps() const;
  size_t unacknowledged() const { return unacked_.size(); }
  /// The actor now follows another learner instance (the old one is gone): whatever the old one
  /// did not acknowledge goes back to the queue, and `renew` replaces the writer (with its
  /// participant: a stale match with the dead learner's reader, one that discovery never retracted
  /// as after a link cut under the discovery server, would keep the writer's history full).
  void learner_replaced(const std::function<void()>& renew);
  uint64_t resent_batches() const { return resent_batches_; }
  /// The lag of the last batch sent: max(0, known learner version - its newest policy version)
  /// [versions]; -1 before a batch went out while a learner version was known.
  int64_t policy_lag() const { return policy_lag_; }

 private:
  PublisherConfig config_;
  TransitionSink sink_;
  std::function<int64_t()> known_version_;
  foresight::msg::TransitionBatch batch_;
  size_t batch_frame_bytes_ = 0;
  uint64_t next_sequence_ = 0;
  uint64_t first_unwritten_ = 0;  ///< the lowest sequence number never written (batches go out in order)
  std::deque<foresight::msg::TransitionBatch> held_;
  std::deque<foresight::msg::TransitionBatch> unacked_;  ///< written, not yet acknowledged by every reader
  uint64_t unmatched_seen_ = 0;
  bool away_reported_ = false;
  uint64_t sent_batches_ = 0, sent_steps_ = 0, dropped_ = 0, resent_batches_ = 0;
  int64_t policy_lag_ = -1;
  void requeue_unacknowledged();
  void send_unacknowledged_again(const char* why);
  void release_confirmed();
  size_t candidate_count_ = 0;  ///< the oldest unacked_ batches seen all acknowledged at candidate_time_
  double candidate_time_ = 0;
  uint64_t candidate_unmatched_ = 0;
};

}  // namespace foresight::actor
