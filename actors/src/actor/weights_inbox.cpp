#include "weights_inbox.hpp"

#include "foresight/common/dds.hpp"
#include "foresight/common/log.hpp"

using namespace eprosima::fastdds::dds;

namespace foresight::actor {

void WeightsInbox::subscribe(net::Participant& p) {
  p.reader(p.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_reader", this);
  p.reader(p.topic(net::kScheduleTopic, new msg::SchedulePubSubType()), "latest_reader", this);
}

void WeightsInbox::on_data_available(DataReader* reader) {
  const std::string topic = reader->get_topicdescription()->get_name();
  SampleInfo info;
  if (topic == net::kWeightsTopic) {
    msg::WeightsChunk c;
    while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) add_chunk(c);
    }
  } else if (topic == net::kScheduleTopic) {
    msg::Schedule s;
    while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) add_schedule(s);
    }
  }
}

void WeightsInbox::add_chunk(const msg::WeightsChunk& c) {
  // 0 HPN (VFN+P fleets publish it), 1 VFN w+, 2 VFN w-; anything else is not ours
  if (c.model() >= kModels) return;
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<uint8_t> blob;
  if (assemblers_[c.model()].add(c.version(), c.chunk(), c.chunks(), c.total_bytes(), c.checksum(), c.bytes(), &blob)) {
    pending_[c.model()] = std::move(blob);
    pending_version_[c.model()] = c.version();
    ++completed_[c.model()];
  }
}

void WeightsInbox::add_schedule(const msg::Schedule& s) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!(s.epsilon() >= 0.0f && s.epsilon() <= 1.0f)) {  // NaN included (issue 12, item 11)
    if (rejected_schedules_++ == 0) log::warn("actor: ignored a schedule with epsilon ", s.epsilon(), " (not in [0, 1])");
    return;
  }
  // A restarted learner numbers its versions from its checkpoint: forget the version numbers of
  // the previous one, or its weights would be ignored as stale.
  if (has_schedule_ && s.learner_instance() != schedule_.learner_instance()) {
    for (auto& a : assemblers_) a = net::ChunkAssembler{};
    log::info("actor: a new learner instance (version ", s.learner_version(), "): accepting its weights");
  }
  schedule_ = s;
  has_schedule_ = true;
}

int64_t WeightsInbox::take_weights(int model, std::vector<uint8_t>* out) {
  std::lock_guard<std::mutex> lock(mu_);
  if (pending_[model].empty()) return -1;
  out->swap(pending_[model]);
  pending_[model].clear();
  return pending_version_[model];
}

bool WeightsInbox::schedule(msg::Schedule* out) {
  std::lock_guard<std::mutex> lock(mu_);
  if (has_schedule_) *out = schedule_;
  return has_schedule_;
}

uint64_t WeightsInbox::completed(int model) {
  std::lock_guard<std::mutex> lock(mu_);
  return completed_[model];
}

uint64_t WeightsInbox::corrupt() {
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t n = 0;
  for (const auto& a : assemblers_) n += a.corrupt;
  return n;
}

uint64_t WeightsInbox::rejected_schedules() {
  std::lock_guard<std::mutex> lock(mu_);
  return rejected_schedules_;
}

uint64_t WeightsInbox::refused() {
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t n = 0;
  for (const auto& a : assemblers_) n += a.refused;
  return n;
}

}  // namespace foresight::actor
