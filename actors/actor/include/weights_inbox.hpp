// The actor's incoming side: the learner's announcement (the handshake), weight chunks (assembled
// per model id, checksum verified) and the schedule. Every message is checked before it touches
// state (docs/reliability.md): the actor follows one learner instance (fleet::LearnerChoice: the
// first that announced itself, a new one once the old one is gone — a restart renumbers versions
// from its checkpoint —, or one that persistently announces an older start than the one followed), refuses weights and schedules of any other, weights whose version is far above the
// version the learner announces, impossible chunk sizes, schedules with epsilon outside [0, 1] or a
// training slot beyond its AVs. Refusals are counted per reason and the first of each is logged.
// A learner whose contract (observation, network, AV slots, prediction) this actor does not fit
// makes misfit() non-empty: the actor stops instead of sending what the learner would throw away.
// The main loop polls.
#pragma once

#include "foresight/common/chunks.hpp"
#include "foresight/common/rejections.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/fleet/learner_choice.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace foresight::net {
class Participant;
}

namespace foresight::actor {

class WeightsInbox : public eprosima::fastdds::dds::DataReaderListener {
 public:
  static constexpr int kModels = 3;  ///< 0 HPN, 1 VFN online w+, 2 VFN frozen w-
  /// A weights version more than this above the learner's announced version is implausible.
  static constexpr int64_t kMaxVersionLead = 1000;
  /// The learner followed is gone when unheard for this long (its announcement comes at 1 Hz;
  /// the participants' lease is 3 s, deploy/qos/foresight_qos.xml): fleet::LearnerChoice.
  static constexpr double kLearnerSilenceS = fleet::LearnerChoice::kSilenceS;

  /// `own`: this actor's contract (fleet::fleet_contract of its config).
  explicit WeightsInbox(fleet::FleetContract own);

  /// The largest blob of `model` accepted, whatever an announcement says (the actor's own network
  /// size with a margin: actor_main); before any announcement too.
  void bound_blob_bytes(int model, uint64_t bytes);
  /// What became of the blob take_weights() gave: loaded (`ok`), or refused by the network (a
  /// forged blob with a valid checksum: its version is forgotten, counted `weights_unloadable`).
  void loaded(int model, int64_t version, bool ok);
  /// Subscribes this inbox to the learner, weights and schedule topics of `participant`.
  void subscribe(net::Participant& participant);
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void on_subscription_matched(eprosima::fastdds::dds::DataReader* reader,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& info) override;
  /// Takes a learner's announcement heard at `now` [s, monotonic] while `learner_writers`
  /// announcement writers are matched (also called by tests).
  void add_announcement(const foresight::msg::LearnerAnnouncement& a, double now, int learner_writers);
  /// Feeds one chunk (also called by tests).
  void add_chunk(const foresight::msg::WeightsChunk& c);
  /// The most actor processes a schedule's rate-limiter grants may list.
  static constexpr size_t kMaxGrants = 4096;
  /// Takes a schedule message (also called by tests).
  void add_schedule(const foresight::msg::Schedule& s);

  /// A learner this actor fits has announced itself: transitions may go to it.
  bool learner_fits();
  /// Non-empty when the learner followed does not fit: what differs, naming the learner.
  std::string misfit();
  /// Takes a newly completed blob of `model` of the learner followed; its version, or -1 if none.
  int64_t take_weights(int model, std::vector<uint8_t>* out);
  /// The newest schedule of the learner followed; false if none yet.
  bool schedule(foresight::msg::Schedule* out);
  uint64_t completed(int model);
  /// The learner instance followed (0: none yet); changes when the actor follows a restarted learner,
  /// or a persistent one that precedes it (fleet::LearnerChoice).
  uint64_t followed_instance();
  /// How often the actor left a live learner for one that precedes it (an impostor heard first).
  uint64_t learner_switches();
  /// The newest VFN weights version this actor knows of the learner it follows: the larger of
  /// that instance's announced version and of the verified blobs (w+, w-) received from it; -1
  /// while no learner that fits is followed. Starts anew when the actor follows a new instance.
  int64_t known_version();
  /// Messages refused, per reason: weights_model, weights_size, weights_checksum,
  /// weights_other_learner, weights_version, schedule_epsilon, schedule_slot,
  /// schedule_other_learner, schedule_grants, second_learner, announcement_version,
  /// announcement_contract, weights_unloadable.
  Rejections rejections();

 private:
  /// Takes the learner choice_ now follows (`restart`: another was followed before).
  void follow(bool restart);  // mu_ held
  void reset_models();                                                       // mu_ held
  int64_t announced_version(int model) const;  ///< the followed learner's announced version of `model` (>= 0); mu_ held
  int64_t version_ceiling(int model) const;                                  // mu_ held

  fleet::FleetContract own_;
  std::mutex mu_;
  int64_t known_version_ = -1;  ///< see known_version(); of the followed instance
  fleet::LearnerChoice choice_;  ///< which learner instance is followed (one rule with the checkpoint pull)
  uint64_t learner_switches_ = 0;
  int learner_writers_ = 0;
  std::string misfit_;
  uint64_t assembling_instance_ = 0;  ///< the instance whose chunks the assemblers hold
  net::ChunkAssembler assemblers_[kModels];
  int64_t good_version_[kModels] = {-1, -1, -1};  ///< the newest version of each model that loaded
  uint64_t bound_[kModels] = {net::ChunkAssembler::kDefaultMaxTotalBytes, net::ChunkAssembler::kDefaultMaxTotalBytes,
                              net::ChunkAssembler::kDefaultMaxTotalBytes};
  std::vector<uint8_t> pending_[kModels];
  int64_t pending_version_[kModels] = {-1, -1, -1};
  uint64_t completed_[kModels] = {0, 0, 0};
  foresight::msg::Schedule schedule_;
  bool has_schedule_ = false;
  Rejections rejections_;
};

}  // namespace foresight::actor
