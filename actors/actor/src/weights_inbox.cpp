#include "weights_inbox.hpp"

#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/contract_msg.hpp"

#include <algorithm>
#include <limits>

using namespace eprosima::fastdds::dds;

namespace foresight::actor {

WeightsInbox::WeightsInbox(fleet::FleetContract own) : own_(std::move(own)), rejections_("actor") {}

void WeightsInbox::subscribe(net::Participant& p) {
  p.reader(p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()), "latest_reader", this);
  p.reader(p.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_reader", this);
  p.reader(p.topic(net::kScheduleTopic, new msg::SchedulePubSubType()), "latest_reader", this);
}

void WeightsInbox::on_subscription_matched(DataReader* reader, const SubscriptionMatchedStatus& info) {
  if (reader->get_topicdescription()->get_name() != net::kLearnerTopic) return;
  std::lock_guard<std::mutex> lock(mu_);
  learner_writers_ = info.current_count;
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
  } else if (topic == net::kLearnerTopic) {
    msg::LearnerAnnouncement a;
    while (reader->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      int writers;
      {
        std::lock_guard<std::mutex> lock(mu_);
        writers = learner_writers_;
      }
      add_announcement(a, monotonic_seconds(), writers);
    }
  }
}

void WeightsInbox::bound_blob_bytes(int model, uint64_t bytes) {
  std::lock_guard<std::mutex> lock(mu_);
  if (model < 0 || model >= kModels) return;
  bound_[model] = std::min(bytes, net::ChunkAssembler::kDefaultMaxTotalBytes);
  assemblers_[model].max_total_bytes = std::min(assemblers_[model].max_total_bytes, bound_[model]);
}

void WeightsInbox::reset_models() {
  for (auto& a : assemblers_) {  // their refusals are already counted in rejections_
    const uint64_t max_bytes = a.max_total_bytes;
    a = net::ChunkAssembler{};
    a.max_total_bytes = max_bytes;
  }
  for (int m = 0; m < kModels; ++m) {
    pending_[m].clear();
    pending_version_[m] = -1;
  }
}

namespace {
/// v + WeightsInbox::kMaxVersionLead, saturated: a new instance may announce any version, 2^63 - 1
/// included (signed overflow found by tests/fuzz/fuzz_weights_inbox)
int64_t plus_lead(int64_t v) {
  return v > std::numeric_limits<int64_t>::max() - WeightsInbox::kMaxVersionLead ? std::numeric_limits<int64_t>::max()
                                                                                  : v + WeightsInbox::kMaxVersionLead;
}
}  // namespace

int64_t WeightsInbox::announced_version(int model) const {
  const msg::LearnerAnnouncement& l = choice_.followed();
  return std::max<int64_t>(model == 0 ? l.hpn_version() : l.version(), 0);
}

int64_t WeightsInbox::version_ceiling(int model) const { return plus_lead(announced_version(model)); }

void WeightsInbox::follow(bool restart) {
  const msg::LearnerAnnouncement& a = choice_.followed();
  known_version_ = a.version();  // a new instance: the versions of the one before mean nothing now
  const std::vector<std::string> differ = fleet::contract_mismatches(fleet::read_contract(a), own_);
  misfit_.clear();
  for (const auto& d : differ) misfit_ += (misfit_.empty() ? "" : "; ") + d;
  if (!misfit_.empty()) {
    misfit_ = "this actor does not fit " + fleet::describe_learner(a) + ": " + misfit_ +
              " (do both read the same fleet config?)";
    return;
  }
  if (a.config_hash() != own_.config_hash)
    log::warn("actor: the learner's config hash differs from this actor's (", a.config_hash(), " vs ", own_.config_hash,
              "): the contract fits, but the files are not the same");
  // Blobs assembled before this announcement count only if they are this learner's and plausible.
  if (assembling_instance_ != a.learner_instance()) {
    reset_models();
    assembling_instance_ = a.learner_instance();
  }
  for (int m = 0; m < kModels; ++m) {
    if (a.max_weights_bytes() > 0) assemblers_[m].max_total_bytes = std::min(a.max_weights_bytes(), bound_[m]);
    if (pending_version_[m] > version_ceiling(m)) {
      rejections_.count("weights_version", 1, "weights version " + std::to_string(pending_version_[m]) + " of model " +
                                                  std::to_string(m) + " far above the learner's (" +
                                                  std::to_string(announced_version(m)) + ")");
      pending_[m].clear();
      pending_version_[m] = -1;
      assemblers_[m].completed_version = -1;
    }
    if (m != 0) known_version_ = std::max(known_version_, pending_version_[m]);  // this instance's, checked above
  }
  log::info("actor: ", restart ? "a new learner instance: now following " : "following ", fleet::describe_learner(a),
            ", approach ", a.approach(), ", version ", a.version());
}

void WeightsInbox::add_announcement(const msg::LearnerAnnouncement& a, double now, int learner_writers) {
  std::lock_guard<std::mutex> lock(mu_);
  using Verdict = fleet::LearnerChoice::Verdict;
  const std::string before = choice_.following() ? fleet::describe_learner(choice_.followed()) : std::string();
  switch (choice_.add(a, now, learner_writers)) {
    case Verdict::kFirst:
      return follow(false);
    case Verdict::kReplaced:
      return follow(true);
    case Verdict::kPrecedes:
      // two learners announce themselves: the one that owns the domain (the older) is followed,
      // whichever was heard first (an impostor heard first kept the actors for a whole run)
      ++learner_switches_;
      log::warn("actor: two learners announce themselves on the domain; leaving ", before, " for ",
                fleet::describe_learner(a), ", which started earlier and keeps announcing itself");
      return follow(true);
    case Verdict::kContender:
      return rejections_.count("second_learner", 1, "an announcement of a second learner on the domain: " +
                                                        fleet::describe_learner(a) + "; following " + before);
    case Verdict::kSame:
      break;
  }
  // the contract is checked again on every announcement: the followed instance cannot change what
  // it trains (a forged announcement of its instance with another network or observation)
  if (const auto differ = fleet::contract_mismatches(fleet::read_contract(a), fleet::read_contract(choice_.followed())); !differ.empty()) {
    return rejections_.count("announcement_contract", 1,
                             "an announcement of the followed learner with another contract (" + differ.front() + ")");
  }
  // its versions move on, but not by more than the lead above what was announced and verified
  // before: one announcement with this instance and version 2^60 lifted the ceiling for good
  const int64_t base = std::max({choice_.followed().version(), known_version_, int64_t{0}});
  const int64_t hpn_base = std::max<int64_t>(choice_.followed().hpn_version(), 0);
  if (a.version() > plus_lead(base) || a.hpn_version() > plus_lead(hpn_base)) {
    return rejections_.count("announcement_version", 1, "an announcement of the followed learner with version " +
                                                            std::to_string(a.version()) + " (HPN " + std::to_string(a.hpn_version()) +
                                                            "), far above " + std::to_string(base));
  }
  choice_.refresh(a, now);
  known_version_ = std::max(known_version_, a.version());
}

void WeightsInbox::add_chunk(const msg::WeightsChunk& c) {
  std::lock_guard<std::mutex> lock(mu_);
  // 0 HPN (VFN+P fleets publish it), 1 VFN w+, 2 VFN w-; anything else is not ours
  if (c.model() >= kModels) return rejections_.count("weights_model", 1, "a weights chunk of model " + std::to_string(c.model()));
  if (choice_.following() && c.learner_instance() != choice_.followed().learner_instance()) {
    return rejections_.count("weights_other_learner", 1, "weights of learner instance " + std::to_string(c.learner_instance()) +
                                                           " while following " + fleet::describe_learner(choice_.followed()));
  }
  if (!choice_.following() && c.learner_instance() != assembling_instance_) {  // before any announcement: the newest instance
    reset_models();
    assembling_instance_ = c.learner_instance();
  }
  if (c.version() < 0 || (choice_.following() && c.version() > version_ceiling(c.model()))) {
    return rejections_.count("weights_version", 1, "weights version " + std::to_string(c.version()) + " of model " +
                                                     std::to_string(c.model()) + " (the learner announces " +
                                                     std::to_string(announced_version(c.model())) + ")");
  }
  net::ChunkAssembler& as = assemblers_[c.model()];
  std::vector<uint8_t> blob;
  const uint64_t refused = as.refused, corrupt = as.corrupt;
  const bool done = as.add(c.version(), c.chunk(), c.chunks(), c.total_bytes(), c.checksum(), c.bytes(), &blob);
  rejections_.count("weights_size", as.refused - refused,
                    "a weights chunk announcing " + std::to_string(c.total_bytes()) + " bytes in " + std::to_string(c.chunks()) +
                        " chunks (at most " + std::to_string(as.max_total_bytes) + " bytes)");
  rejections_.count("weights_checksum", as.corrupt - corrupt,
                    "weights version " + std::to_string(c.version()) + " whose checksum does not match");
  if (done) {
    pending_[c.model()] = std::move(blob);
    pending_version_[c.model()] = c.version();
    ++completed_[c.model()];
    // a verified VFN blob (HPN versions count HPN updates) of the instance followed: the learner is there at least
    if (choice_.following() && c.model() != 0) known_version_ = std::max(known_version_, c.version());
  }
}

void WeightsInbox::add_schedule(const msg::Schedule& s) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!(s.epsilon() >= 0.0f && s.epsilon() <= 1.0f)) {  // NaN included (issue 12, item 11)
    return rejections_.count("schedule_epsilon", 1, "a schedule with epsilon " + std::to_string(s.epsilon()) + " (not in [0, 1])");
  }
  if (s.training_slot() >= static_cast<uint32_t>(std::max(own_.slots, 1))) {
    return rejections_.count("schedule_slot", 1, "a schedule with training slot " + std::to_string(s.training_slot()) +
                                                   " (this actor has " + std::to_string(own_.slots) + " AV slots)");
  }
  if (choice_.following() && s.learner_instance() != choice_.followed().learner_instance()) {
    return rejections_.count("schedule_other_learner", 1, "a schedule of learner instance " + std::to_string(s.learner_instance()) +
                                                            " while following " + fleet::describe_learner(choice_.followed()));
  }
  if (s.grant_instances().size() != s.grant_steps().size() || s.grant_instances().size() > kMaxGrants) {
    return rejections_.count("schedule_grants", 1, "a schedule with " + std::to_string(s.grant_instances().size()) +
                                                     " grant instances and " + std::to_string(s.grant_steps().size()) +
                                                     " grants (equal counts, at most " + std::to_string(kMaxGrants) + ")");
  }
  schedule_ = s;
  has_schedule_ = true;
}

bool WeightsInbox::learner_fits() {
  std::lock_guard<std::mutex> lock(mu_);
  return choice_.following() && misfit_.empty();
}

std::string WeightsInbox::misfit() {
  std::lock_guard<std::mutex> lock(mu_);
  return misfit_;
}

void WeightsInbox::loaded(int model, int64_t version, bool ok) {
  std::lock_guard<std::mutex> lock(mu_);
  if (model < 0 || model >= kModels) return;
  if (ok) {
    good_version_[model] = std::max(good_version_[model], version);
    return;
  }
  // a blob that checks out but does not load (garbage with its own checksum): forget its version,
  // so that the real ones below it are taken again (it froze the policy for up to 999 versions)
  rejections_.count("weights_unloadable", 1, "a weights blob of model " + std::to_string(model) + " version " +
                                                 std::to_string(version) + " that does not load");
  assemblers_[model].completed_version = good_version_[model];
  assemblers_[model].version = -1;  // (not a version in progress either)
  if (model != 0) known_version_ = std::max({good_version_[1], good_version_[2], choice_.followed().version()});
}

int64_t WeightsInbox::take_weights(int model, std::vector<uint8_t>* out) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!choice_.following() || !misfit_.empty() || pending_[model].empty() || assembling_instance_ != choice_.followed().learner_instance()) return -1;
  out->swap(pending_[model]);
  pending_[model].clear();
  return pending_version_[model];
}

bool WeightsInbox::schedule(msg::Schedule* out) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!has_schedule_ || !choice_.following() || !misfit_.empty() || schedule_.learner_instance() != choice_.followed().learner_instance()) return false;
  *out = schedule_;
  return true;
}

uint64_t WeightsInbox::followed_instance() {
  std::lock_guard<std::mutex> lock(mu_);
  return choice_.following() ? choice_.followed().learner_instance() : 0;
}

uint64_t WeightsInbox::learner_switches() {
  std::lock_guard<std::mutex> lock(mu_);
  return learner_switches_;
}

uint64_t WeightsInbox::completed(int model) {
  std::lock_guard<std::mutex> lock(mu_);
  return completed_[model];
}

int64_t WeightsInbox::known_version() {
  std::lock_guard<std::mutex> lock(mu_);
  return choice_.following() && misfit_.empty() ? known_version_ : -1;
}

Rejections WeightsInbox::rejections() {
  std::lock_guard<std::mutex> lock(mu_);
  return rejections_;
}

}  // namespace foresight::actor
