// The actor's incoming side: weight chunks (assembled per model id, checksum verified) and the
// learner's schedule. A new learner instance (a restart renumbers versions from its checkpoint)
// resets the assemblers so its weights are not ignored as stale. The main loop polls.
#pragma once

#include "foresight/common/chunks.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include <cstdint>
#include <mutex>
#include <vector>

namespace foresight::net {
class Participant;
}

namespace foresight::actor {

class WeightsInbox : public eprosima::fastdds::dds::DataReaderListener {
 public:
  static constexpr int kModels = 3;  ///< 0 HPN, 1 VFN online w+, 2 VFN frozen w-

  /// Subscribes this inbox to the weights and schedule topics of `participant`.
  void subscribe(net::Participant& participant);
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  /// Feeds one chunk (also called by tests).
  void add_chunk(const foresight::msg::WeightsChunk& c);
  /// Takes a schedule message (also called by tests).
  void add_schedule(const foresight::msg::Schedule& s);

  /// Takes a newly completed blob of `model`; returns its version, or -1 if none is new.
  int64_t take_weights(int model, std::vector<uint8_t>* out);
  bool schedule(foresight::msg::Schedule* out);
  uint64_t completed(int model);
  uint64_t corrupt();
  /// Chunks refused for an impossible size or chunk count (common/chunks.hpp).
  uint64_t refused();
  /// Schedules ignored for an epsilon outside [0, 1] (or NaN).
  uint64_t rejected_schedules();

 private:
  std::mutex mu_;
  net::ChunkAssembler assemblers_[kModels];
  std::vector<uint8_t> pending_[kModels];
  int64_t pending_version_[kModels] = {-1, -1, -1};
  uint64_t completed_[kModels] = {0, 0, 0};
  foresight::msg::Schedule schedule_;
  bool has_schedule_ = false;
  uint64_t rejected_schedules_ = 0;
};

}  // namespace foresight::actor
