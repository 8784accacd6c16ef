#include "learner_presence.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/contract_msg.hpp"
#include "foresight/fleet/learner_choice.hpp"

#include <fastdds/dds/publisher/DataWriter.hpp>

#include <chrono>
#include <thread>

using namespace eprosima::fastdds::dds;

namespace foresight::learner_app {

LearnerPresence::LearnerPresence(uint64_t instance, const fleet::FleetContract& contract, const std::string& checkpoint_dir) {
  self_.learner_instance(instance);
  self_.host(host_name());
  self_.pid(static_cast<uint32_t>(getpid()));
  self_.started(std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  self_.checkpoint_dir(checkpoint_dir);
  fleet::write_contract(contract, &self_);
  self_.version(0);
  self_.hpn_version(-1);
}

void LearnerPresence::attach(net::Participant& p) {
  Topic* topic = p.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType());
  p.reader(topic, "latest_reader", this);
  writer_ = p.writer(topic, "latest_writer");
}

void LearnerPresence::on_data_available(DataReader* reader) {
  msg::LearnerAnnouncement a;
  SampleInfo info;
  while (reader->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) add(a);
  }
}

bool LearnerPresence::older(const msg::LearnerAnnouncement& a, const msg::LearnerAnnouncement& b) {
  return fleet::learner_precedes(a, b);  // the rule the actors and the checkpoint pull follow too
}

void LearnerPresence::add(const msg::LearnerAnnouncement& other) {
  if (other.learner_instance() == self_.learner_instance()) return;  // our own, through the domain
  std::lock_guard<std::mutex> lock(mu_);
  const bool is_older = older(other, self_);
  if (is_older && !claimed_) {
    if (older_.empty() || older(other, older_.front())) older_.assign(1, other);
    return;
  }
  if (is_older && ++ignored_older_ > kOlderLogged) return;  // the first few named; the rest counted
  if (named_.size() >= kMaxNamed || !named_.insert(other.learner_instance()).second) return;
  if (is_older)
    log::error("learner: an announcement on DDS domain ", net::domain_id(), " claims an older learner (",
               fleet::describe_learner(other),
               ") after this learner claimed the domain: ignored (a forged or stray message, or a learner beyond a "
               "healed partition). This learner keeps training; if that learner keeps announcing itself, the actors "
               "follow it after a few seconds (the older learner owns the domain): stop one of the two.");
  else
    log::error("learner: a second learner is on DDS domain ", net::domain_id(), ": ", fleet::describe_learner(other),
               "; it started later and should refuse to start. This learner keeps training.");
}

void LearnerPresence::claim(double wait_s) {
  const double until = monotonic_seconds() + wait_s;
  std::string refusal;
  while (refusal.empty() && monotonic_seconds() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    refusal = conflict();
  }
  if (refusal.empty()) refusal = conflict();
  if (!refusal.empty()) throw cli::ConflictError(refusal);
  std::lock_guard<std::mutex> lock(mu_);
  claimed_ = true;
}

std::string LearnerPresence::conflict() {
  std::lock_guard<std::mutex> lock(mu_);
  if (claimed_ || older_.empty()) return {};
  return "another learner is on DDS domain " + std::to_string(net::domain_id()) + ": " +
         fleet::describe_learner(older_.front()) +
         ". Two learners on one domain would mix their policies in the actors: stop it, or give this "
         "fleet its own FORESIGHT_DOMAIN.";
}

void LearnerPresence::announce(int64_t version, int64_t hpn_version, uint64_t max_weights_bytes) {
  self_.version(version);
  self_.hpn_version(hpn_version);
  self_.max_weights_bytes(max_weights_bytes);
  if (writer_) writer_->write(&self_);
}

}  // namespace foresight::learner_app
