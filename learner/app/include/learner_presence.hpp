// The learner's side of the handshake (docs/reliability.md): it claims the DDS domain before it
// publishes anything (waits for the announcements of learners already there; if an older one is
// there it refuses to start with cli::ConflictError, exit code 3), then announces what it trains
// (fleet::FleetContract), its versions and its largest blob at start and once a second. A learner
// that appears later is named loudly (it refuses on its side); an older one that appears during
// the run (a healed network partition) stops this one.
#pragma once

#include "foresight/fleet/fleet_config.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include <atomic>
#include <cstdint>
#include <mutex>
#include <set>
#include <string>
#include <vector>

namespace eprosima::fastdds::dds {
class DataWriter;
}
namespace foresight::net {
class Participant;
}

namespace foresight::learner_app {


class LearnerPresence : public eprosima::fastdds::dds::DataReaderListener {
 public:
  LearnerPresence(uint64_t instance, const fleet::FleetContract& contract, const std::string& checkpoint_dir);
  /// Creates its reader and writer on `participant`.
  void attach(net::Participant& participant);
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  /// Takes another learner's announcement (also called by tests).
  void add(const foresight::msg::LearnerAnnouncement& other);

  /// Listens `wait_s` for learners already on the domain; throws cli::ConflictError naming the
  /// older one if there is one. After a successful claim the domain is this learner's: no
  /// announcement makes it stop (the newcomer is the one refused).
  void claim(double wait_s);
  /// Publishes the announcement with the current versions and the largest blob.
  void announce(int64_t version, int64_t hpn_version, uint64_t max_weights_bytes);
  /// Before the claim: the older learner heard, as a refusal (empty: none). After it: always empty.
  std::string conflict();
  /// Announcements that claimed to be older after this learner had claimed the domain: ignored and
  /// counted (a forged or stray message, or a learner beyond a healed partition).
  uint64_t ignored_older() const { return ignored_older_; }
  uint64_t instance() const { return self_.learner_instance(); }
  const foresight::msg::LearnerAnnouncement& self() const { return self_; }
  /// Whether `a` keeps the domain against `b` (the older; a tie goes to the lower instance).
  static bool older(const foresight::msg::LearnerAnnouncement& a, const foresight::msg::LearnerAnnouncement& b);

 private:
  foresight::msg::LearnerAnnouncement self_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::mutex mu_;
  std::vector<foresight::msg::LearnerAnnouncement> older_;  ///< before the claim: the oldest learner heard (at most one)
  std::set<uint64_t> named_;                               ///< others already named in the log (at most kMaxNamed)
  bool claimed_ = false;
  std::atomic<uint64_t> ignored_older_{0};
  static constexpr size_t kMaxNamed = 256;
  static constexpr uint64_t kOlderLogged = 3;  ///< ignored older-learner announcements named in the log
};

}  // namespace foresight::learner_app
