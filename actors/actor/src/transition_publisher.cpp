#include "transition_publisher.hpp"

#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>

#include <algorithm>

#include <unistd.h>

namespace foresight::actor {

TransitionSink dds_sink(eprosima::fastdds::dds::DataWriter* const* writer) {
  using eprosima::fastdds::dds::PublicationMatchedStatus;
  TransitionSink sink{[writer] {
                        PublicationMatchedStatus st;
                        (*writer)->get_publication_matched_status(st);
                        return st.current_count > 0;
                      },
                      [writer](const msg::TransitionBatch& b) { return (*writer)->write(const_cast<msg::TransitionBatch*>(&b)); }};
  sink.acknowledged = [writer] {
    return (*writer)->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 0)) == ReturnCode_t::RETCODE_OK;
  };
  // the status counts matches; current_count is those still there, so the difference is the unmatches
  sink.unmatched = [writer] {
    PublicationMatchedStatus st;
    (*writer)->get_publication_matched_status(st);  // resets the *_change fields only
    return static_cast<uint64_t>(std::max(0, st.total_count - st.current_count));
  };
  return sink;
}

TransitionPublisher::TransitionPublisher(const PublisherConfig& config, TransitionSink sink)
    : config_(config), sink_(std::move(sink)) {
  batch_.actor(config.actor);
  batch_.channels(config.channels);
  batch_.height(config.height);
  batch_.width(config.width);
  batch_.frame_value_max(config.frame_value_max);
  batch_.actor_instance(config.actor_instance);
}

namespace {
/// The newest policy that acted in `b`: the largest version of its steps (versions only grow
/// within a learner instance; the frozen w- of the other AV slots is older by design).
int64_t newest_policy_version(const msg::TransitionBatch& b) {
  int64_t v = -1;
  for (const msg::AgentStep& s : b.steps()) v = std::max(v, s.policy_version());
  return v;
}
}  // namespace

void TransitionPublisher::add(msg::AgentStep&& step) {
  batch_frame_bytes_ += step.frame().size();
  batch_.steps().push_back(std::move(step));
  if (batch_frame_bytes_ >= config_.batch_bytes) close_batch();
}

uint64_t TransitionPublisher::pending_av_steps() const {
  uint64_t n = 0;
  auto count = [&n](const msg::TransitionBatch& b) {
    for (const auto& s : b.steps()) n += !s.unsafe() && !s.final_observation() ? 1 : 0;
  };
  for (const auto& b : held_) count(b);
  count(batch_);
  return n;
}

void TransitionPublisher::close_batch() {
  if (batch_.steps().empty()) return;
  batch_.sequence_number(next_sequence_++);
  held_.push_back(batch_);
  if (held_.size() > config_.buffer_batches) {
    held_.pop_front();
    ++dropped_;
    if (dropped_ == 1 || dropped_ % 100 == 0)
      log::warn("actor ", config_.actor, ": buffer full, dropped ", dropped_, " batch(es)");
  }
  batch_.steps().clear();
  batch_frame_bytes_ = 0;
  flush();
}

void TransitionPublisher::requeue_unacknowledged() {
  if (!sink_.unmatched) return;
  const uint64_t unmatched = sink_.unmatched();
  if (unmatched == unmatched_seen_) return;
  unmatched_seen_ = unmatched;
  // a learner went away with these unconfirmed: send them again, before the newer ones
  send_unacknowledged_again("a learner was unmatched");
}

void TransitionPublisher::send_unacknowledged_again(const char* why) {
  if (unacked_.empty()) return;
  log::warn("actor ", config_.actor, ": ", why, " with ", unacked_.size(), " batch(es) unacknowledged; sending them again");
  resent_batches_ += unacked_.size();  // counted as sent at their first write, not again
  for (auto it = unacked_.rbegin(); it != unacked_.rend(); ++it) held_.push_front(std::move(*it));
  unacked_.clear();
  candidate_count_ = 0;
  while (held_.size() > config_.buffer_batches) {
    held_.pop_back();  // keep the oldest: the learner counts a hole at the end as a gap, not reordering
    ++dropped_;
  }
}

void TransitionPublisher::learner_replaced(const std::function<void()>& renew) {
  send_unacknowledged_again("the learner was replaced");
  renew();
  unmatched_seen_ = sink_.unmatched ? sink_.unmatched() : 0;  // the new writer counts from 0
}

void TransitionPublisher::release_confirmed() {
  if (unacked_.empty() || !sink_.acknowledged) return;
  const double now = monotonic_seconds();
  // "All acknowledged" is vacuous once the reader is gone, and Fast DDS drops a lost reader from
  // the writer a moment before the matched status counts it: a confirmation holds only if no
  // reader was unmatched during the grace after it (else requeue_unacknowledged sends them again).
  if (candidate_count_ > 0 && now - candidate_time_ >= config_.confirm_grace_s) {
    if (!sink_.unmatched || sink_.unmatched() == candidate_unmatched_) {
      const size_t n = std::min(candidate_count_, unacked_.size());
      unacked_.erase(unacked_.begin(), unacked_.begin() + static_cast<std::ptrdiff_t>(n));
    }
    candidate_count_ = 0;
  }
  if (candidate_count_ == 0 && !unacked_.empty() && sink_.acknowledged()) {
    candidate_count_ = unacked_.size();
    candidate_time_ = now;
    candidate_unmatched_ = unmatched_seen_;
  }
}

void TransitionPublisher::flush() {
  requeue_unacknowledged();
  release_confirmed();
  if (!sink_.matched()) {
    if (!away_reported_ && !held_.empty()) {
      log::warn("actor ", config_.actor, ": no learner matched: holding ", held_.size(), " batch(es), at most ",
                config_.buffer_batches);
      away_reported_ = true;
    }
    return;
  }
  if (away_reported_) {
    log::info("actor ", config_.actor, ": learner matched: sending ", held_.size(), " held batch(es)");
    away_reported_ = false;
  }
  while (!held_.empty()) {
    if (!sink_.write(held_.front())) return;  // history full past max_blocking_time: retry later
    const int64_t known = known_version_ ? known_version_() : -1;
    policy_lag_ = known < 0 ? -1 : std::max<int64_t>(0, known - newest_policy_version(held_.front()));
    if (held_.front().sequence_number() >= first_unwritten_) {  // a first write, not a resend
      sent_steps_ += held_.front().steps().size();
      ++sent_batches_;
      first_unwritten_ = held_.front().sequence_number() + 1;
    }
    if (sink_.acknowledged) {
      unacked_.push_back(std::move(held_.front()));
      if (unacked_.size() > config_.buffer_batches) {  // long unconfirmed: let it go
        unacked_.pop_front();
        if (candidate_count_ > 0) --candidate_count_;
      }
    }
    held_.pop_front();
  }
}

void TransitionPublisher::drain(double timeout_s) {
  close_batch();
  const double until = monotonic_seconds() + timeout_s;
  while (!held_.empty() && monotonic_seconds() < until) {
    flush();
    if (!held_.empty()) usleep(50000);
  }
  // the last batches: wait (within the timeout) for the learner to confirm them
  while (!unacked_.empty() && monotonic_seconds() < until) {
    flush();
    if (!unacked_.empty()) usleep(50000);
  }
}

}  // namespace foresight::actor
