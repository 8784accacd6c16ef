#include "ingest.hpp"

#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

using namespace eprosima::fastdds::dds;

namespace foresight::learner_app {

void Ingest::on_data_available(DataReader* reader) {
  const std::string topic = reader->get_topicdescription()->get_name();
  SampleInfo info;
  if (topic == net::kTransitionsTopic) {
    msg::TransitionBatch b;
    while (reader->take_next_sample(&b, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) accept(b);
    }
  } else if (topic == net::kEpisodesTopic) {
    msg::EpisodeSummary e;
    while (reader->take_next_sample(&e, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) accept(e);
    }
  }
}

void Ingest::reject(PerActor& a, uint32_t actor, uint64_t steps, const std::string& reason, const std::string& what) {
  const bool first_of_actor = a.rejected == 0;
  const bool first_of_reason = rejections_.of(reason) == 0;
  a.rejected += steps;
  rejections_.count(reason, steps, what + " from actor " + std::to_string(actor));
  if (!first_of_reason && (first_of_actor || rejections_.total() % 1000 < steps))
    log::warn("learner: rejected ", what, " (actor ", actor, ": ", a.rejected, ", all: ", rejections_.total(), " so far)");
}

void Ingest::accept(const msg::EpisodeSummary& e) {
  std::lock_guard<std::mutex> lock(mu_);
  const bool finite = std::isfinite(e.dt_av()) && std::isfinite(e.dt_all()) && std::isfinite(e.mean_return());
  if (!finite) {
    ++summaries_rejected_;
    return rejections_.count("summary_values", 1, "an episode summary of actor " + std::to_string(e.actor()) +
                                                      " with a non-finite DT or return");
  }
  if (e.scenario().size() > kMaxNameBytes || e.behaviour().size() > kMaxNameBytes) {
    ++summaries_rejected_;
    return rejections_.count("summary_names", 1, "an episode summary of actor " + std::to_string(e.actor()) +
                                                     " with a scenario or behaviour name over " +
                                                     std::to_string(kMaxNameBytes) + " bytes");
  }
  if (take_summary(e)) return;
  // not (yet) backed: its actor's transitions may still be on their way
  pending_summaries_.push_back(e);
  if (pending_summaries_.size() > kMaxPendingSummaries) {
    ++summaries_rejected_;
    rejections_.count("summary_unbacked", 1, "an episode summary of actor " + std::to_string(pending_summaries_.front().actor()) +
                                                 " that no transitions of that actor back (its policy steps beyond the"
                                                 " AV steps received from it)");
    pending_summaries_.pop_front();
  }
}

bool Ingest::take_summary(const msg::EpisodeSummary& e) {
  // An episode is counted only from an actor whose transitions arrive, and its policy steps (at
  // least 1) only within the AV steps received from that actor: forged summaries cannot end a run
  // (--max-episodes) or move the recent C and DT beyond what real data backs.
  const auto it = actors_.find(e.actor());
  if (it == actors_.end()) return false;
  PerActor& a = it->second;
  const uint64_t length = std::max<uint64_t>(1, e.length());
  if (a.summarized_steps + length > a.steps) return false;
  a.summarized_steps += length;
  episodes_.push_back(e);
  ++episodes_total_;
  return true;
}

Ingest::Sequence Ingest::sequence_ok(PerActor& a, const msg::TransitionBatch& b) {
  const uint64_t seq = b.sequence_number();
  auto it = a.streams.find(b.actor_instance());
  if (it == a.streams.end()) {  // the first batch of this actor process
    if (a.streams.size() >= kMaxInstancesPerActor) {  // the one heard from longest ago goes
      auto oldest = a.streams.begin();
      for (auto j = a.streams.begin(); j != a.streams.end(); ++j)
        if (j->second.last_used < oldest->second.last_used) oldest = j;
      a.streams.erase(oldest);
    }
    it = a.streams.emplace(b.actor_instance(), Stream{}).first;
    it->second.next_sequence = seq;
  }
  Stream& st = it->second;
  st.last_used = a.batches;
  if (seq < st.next_sequence && (b.actor_instance() == 0 || st.next_sequence - seq > kMaxSequenceJump)) {
    // a sender without instances (older actors) restarting, or a base far above what this one
    // sends (forged first): count from here
    st.next_sequence = seq + 1;
    st.missing.clear();
    return Sequence::kNew;
  }
  if (seq < st.next_sequence) {
    if (st.missing.erase(seq) == 0) {
      ++a.duplicates;
      return Sequence::kDuplicate;
    }
    --a.gaps;  // late, but here
    return Sequence::kNew;
  }
  if (seq - st.next_sequence > kMaxSequenceJump) return Sequence::kJump;
  if (seq > st.next_sequence) {
    a.gaps += seq - st.next_sequence;
    for (uint64_t m = st.next_sequence; m < seq && st.missing.size() < kMaxMissing; ++m) st.missing.insert(m);
  }
  st.next_sequence = seq + 1;
  return Sequence::kNew;
}

void Ingest::accept(const msg::TransitionBatch& b) {
  const size_t frame = static_cast<size_t>(spec_.channels) * spec_.height * spec_.width;
  std::lock_guard<std::mutex> lock(mu_);
  if (b.steps().empty()) {  // an actor never sends one (only forged ones did, to move sequences)
    return rejections_.count("batch_empty", 1, "an empty batch from actor " + std::to_string(b.actor()));
  }
  if (actors_.size() >= kMaxActors && actors_.find(b.actor()) == actors_.end()) {
    return rejections_.count("batch_actors", b.steps().size(),
                             "a batch of actor id " + std::to_string(b.actor()) + " beyond " + std::to_string(kMaxActors) +
                                 " actor ids");
  }
  auto& a = actors_[b.actor()];
  switch (sequence_ok(a, b)) {
    case Sequence::kDuplicate:
      ++duplicates_total_;
      return;
    case Sequence::kJump:
      return reject(a, b.actor(), b.steps().size(), "batch_sequence_jump",
                    "a batch with sequence number " + std::to_string(b.sequence_number()) + ", over " +
                        std::to_string(kMaxSequenceJump) + " above the next expected of its instance");
    case Sequence::kNew:
      break;
  }
  ++a.batches;
  if (b.channels() != spec_.channels || b.height() != spec_.height || b.width() != spec_.width ||
      b.frame_value_max() != static_cast<float>(spec_.value_max)) {
    reject(a, b.actor(), b.steps().size(), "batch_frames",
           "a batch with frames " + std::to_string(b.channels()) + "x" + std::to_string(b.height()) + "x" +
               std::to_string(b.width()) + " coded to " + std::to_string(b.frame_value_max()) + " (the learner's: " +
               std::to_string(spec_.channels) + "x" + std::to_string(spec_.height) + "x" + std::to_string(spec_.width) +
               " coded to " + std::to_string(spec_.value_max) + "): is the actor's observation config the learner's?");
    return;
  }
  for (const auto& s : b.steps()) {
    if (s.frame().size() != frame) {
      reject(a, b.actor(), 1, "step_frame",
             "a step with frame bytes " + std::to_string(s.frame().size()) + " (want " + std::to_string(frame) + ")");
      continue;
    }
    if (s.action() >= spec_.actions) {
      reject(a, b.actor(), 1, "step_action", "a step with action " + std::to_string(s.action()));
      continue;
    }
    if (!std::isfinite(s.reward())) {
      reject(a, b.actor(), 1, "step_reward", "a step with reward " + std::to_string(s.reward()));
      continue;
    }
    if (spec_.slots > 0 && s.agent() >= spec_.slots) {
      reject(a, b.actor(), 1, "step_slot",
             "a step of AV slot " + std::to_string(s.agent()) + " (the learner has " + std::to_string(spec_.slots) + ")");
      continue;
    }
    const size_t k = static_cast<size_t>(spec_.k_floats), predicted = frame * static_cast<size_t>(spec_.predicted_frames);
    bool k_finite = true;
    for (const float v : s.k()) k_finite &= std::isfinite(v);
    for (const float v : s.predicted_k()) k_finite &= std::isfinite(v);
    if (s.k().size() != k || s.predicted().size() != predicted || !k_finite ||
        s.predicted_k().size() != static_cast<size_t>(spec_.predicted_k_floats)) {
      reject(a, b.actor(), 1, "step_prediction",
             "a step with " + std::to_string(s.k().size()) + " K floats, " + std::to_string(s.predicted().size()) +
                 " predicted-frame bytes and " + std::to_string(s.predicted_k().size()) + " K' floats" +
                 (k_finite ? "" : " (K not finite)") + " (the learner's prediction section wants " + std::to_string(k) +
                 ", " + std::to_string(predicted) + " and " + std::to_string(spec_.predicted_k_floats) +
                 "): do the actor and the learner read the same \"prediction\" section?");
      continue;
    }
    queue_.push_back(s);
    queue_instances_.push_back(b.actor_instance() != 0 ? b.actor_instance() : 0x8000000000000000ULL | b.actor());
    ++a.steps;
    ++steps_total_;
  }
  // summaries of this actor that waited for its transitions
  for (auto it = pending_summaries_.begin(); it != pending_summaries_.end();)
    it = it->actor() == b.actor() && take_summary(*it) ? pending_summaries_.erase(it) : std::next(it);
}

nlohmann::json Ingest::stats() {
  std::lock_guard<std::mutex> lock(mu_);
  nlohmann::json per_actor = nlohmann::json::object();
  for (const auto& [id, a] : actors_) {
    per_actor[std::to_string(id)] = {{"batches", a.batches}, {"steps", a.steps}, {"gaps", a.gaps},
                                     {"rejected", a.rejected}, {"duplicates", a.duplicates}};
  }
  return {{"actors", per_actor}, {"steps", steps_total_}, {"duplicates", duplicates_total_}, {"rejected", rejections_.total() - summaries_rejected_},
          {"episodes", episodes_total_}, {"episodes_rejected", summaries_rejected_}, {"rejections", rejections_.by_reason()}};
}

uint64_t Ingest::gaps() {
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t n = 0;
  for (const auto& [id, a] : actors_) n += a.gaps;
  return n;
}

uint64_t Ingest::rejected() {
  std::lock_guard<std::mutex> lock(mu_);
  return rejections_.total();
}

Rejections Ingest::rejections() {
  std::lock_guard<std::mutex> lock(mu_);
  return rejections_;
}

}  // namespace foresight::learner_app
