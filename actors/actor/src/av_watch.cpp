#include "av_watch.hpp"

#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include <algorithm>
#include <cmath>

namespace foresight::actor {

using namespace eprosima::fastdds::dds;

AvWatch::AvWatch(uint32_t actor, const FrameCodec& codec, int predicted_frames)
    : actor_(actor), codec_(codec), m_(std::max(0, predicted_frames)) {}

void AvWatch::subscribe(net::Participant& p) {
  // A secured fleet whose permissions predate the page (no av_view / watch_request grant: DENY)
  // refuses the endpoints: the actor trains on, unwatchable, and says why.
  try {
    writer_ = p.writer(p.topic(net::kAvViewTopic, new msg::AvViewPubSubType()), "status_writer");
    p.reader(p.topic(net::kWatchRequestTopic, new msg::WatchRequestPubSubType()), "status_reader", this);
  } catch (const std::runtime_error& e) {
    writer_ = nullptr;
    log::warn("actor ", actor_, ": the monitor's page cannot watch this actor (", e.what(),
              "; a secured fleet needs permissions made by this version of deploy/security/make-security.sh)");
  }
}

void AvWatch::request(const msg::WatchRequest& r, double now) {
  if (r.actor() != actor_ || !std::isfinite(r.lease_s()) || r.lease_s() <= 0) return;
  slot_.store(r.slot(), std::memory_order_relaxed);
  until_.store(now + std::min<double>(r.lease_s(), kMaxLeaseS), std::memory_order_relaxed);
}

void AvWatch::on_data_available(DataReader* reader) {
  msg::WatchRequest r;
  SampleInfo info;
  while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) request(r, monotonic_seconds());
  }
}

void AvWatch::record(double now, const env::MultiAgentEnv& env, uint64_t episode, const decision::Policy& policy,
                     const std::vector<sim::MetaAction>& actions, const std::vector<int>& online,
              const std::vector<safety::SafeChoice>& choices) {
  const int slot = slot_.load(std::memory_order_relaxed);
  if (slot >= env.agent_count() || env.agent(slot).done) return;  // a slot this env does not have, or done
  const uint32_t t = static_cast<uint32_t>(env.simulation().steps());
  if (slot != past_slot_ || episode != past_episode_ || (!past_.empty() && past_.back().t + 1 != t)) past_.clear();
  past_slot_ = slot;
  past_episode_ = episode;
  if (m_ > 0) {  // the frames that come, beside what was predicted M steps before
    const size_t frame = env.config().observation.frame_floats();
    Past p;
    p.t = t;
    p.frame.resize(frame);
    codec_.encode(env.vm_frame(slot, 0), frame, p.frame.data());
    if (const predictor::EnvChain* chain = policy.chain(); chain != nullptr) {
      const predictor::ChainPrediction& c = chain->predictions()[static_cast<size_t>(slot)];
      p.predicted.resize(c.vm.size());
      codec_.encode(c.vm.data(), c.vm.size(), p.predicted.data());
      p.hpn_version = c.hpn_version;
    }
    past_.push_back(std::move(p));
    while (past_.size() > static_cast<size_t>(m_) + 1) past_.pop_front();
  }
  if (now - last_publish_ < kPublishPeriodS) return;
  last_publish_ = now;
  publish(env, slot, episode, policy, actions, online, choices);
}

void AvWatch::publish(const env::MultiAgentEnv& env, int slot, uint64_t episode, const decision::Policy& policy,
                      const std::vector<sim::MetaAction>& actions, const std::vector<int>& online,
              const std::vector<safety::SafeChoice>& choices) {
  const env::ObservationConfig& oc = env.config().observation;
  const size_t frame = oc.frame_floats();
  msg::AvView& v = view_;  // (its buffers kept from view to view)
  v.actor(actor_);
  v.slot(static_cast<uint8_t>(slot));
  v.episode(episode);
  v.t(static_cast<uint32_t>(env.simulation().steps()));
  v.channels(static_cast<uint16_t>(oc.channels()));
  v.height(static_cast<uint16_t>(oc.height));
  v.width(static_cast<uint16_t>(oc.width));
  v.frame_value_max(static_cast<float>(codec_.value_max()));
  v.frame().resize(frame);
  codec_.encode(env.vm_frame(slot, 0), frame, v.frame().data());
  const size_t kf = static_cast<size_t>(oc.k_rows()) * env::ObservationConfig::kColumns;
  v.k().assign(env.k_frame(slot, 0), env.k_frame(slot, 0) + kf);
  v.predicted_frames(static_cast<uint16_t>(m_));
  v.predicted().clear();
  v.arrived().clear();
  v.hpn_version(-1);
  if (m_ > 0 && past_.size() == static_cast<size_t>(m_) + 1 && !past_.front().predicted.empty()) {
    v.predicted_at(past_.front().t);
    v.predicted() = past_.front().predicted;
    v.hpn_version(past_.front().hpn_version);
    for (size_t i = 1; i < past_.size(); ++i) v.arrived().insert(v.arrived().end(), past_[i].frame.begin(), past_[i].frame.end());
  }
  v.q().clear();
  if (const float* q = policy.last_values(slot); q != nullptr) v.q().assign(q, q + sim::kActionCount);
  v.values_are_logits(policy.values_are_logits());
  v.prioritized(!choices.empty());
  v.checked().assign(sim::kActionCount, 0);
  v.masked().assign(sim::kActionCount, 0);
  v.safe_score().assign(sim::kActionCount, 0.0f);
  v.min_ttc().assign(sim::kActionCount, 0.0f);
  v.fallback(false);
  if (!choices.empty()) {
    const safety::SafeChoice& c = choices[static_cast<size_t>(slot)];
    for (int a = 0; a < sim::kActionCount; ++a) {
      if (!c.checked[a]) continue;
      v.checked()[a] = 1;
      v.safe_score()[a] = static_cast<float>(c.checks[a].safe_score);
      v.min_ttc()[a] = std::isfinite(c.checks[a].min_ttc) ? static_cast<float>(std::min(c.checks[a].min_ttc, 1e9)) : 1e9f;
    }
    for (const sim::MetaAction a : c.masked) v.masked()[static_cast<int>(a)] = 1;
    v.fallback(c.fallback);
  }
  v.action(static_cast<uint8_t>(actions[static_cast<size_t>(slot)]));
  v.policy_version(online[static_cast<size_t>(slot)] ? policy.online_version() : policy.frozen_version());
  if (sink_) {
    sink_(v);
  } else if (writer_ != nullptr) {
    writer_->write(&v);
  }
  ++views_sent_;
}

}  // namespace foresight::actor
