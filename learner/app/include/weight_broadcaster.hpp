// Sends weight blobs on the weights topic as chunks (common/chunks.hpp: ChunkSplitter, the
// counterpart of the actors' ChunkAssembler). Used by the learner and by the DDS benchmark, which
// thereby measures the product's code.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace eprosima::fastdds::dds {
class DataWriter;
}

namespace foresight::learner_app {

/// Model ids on the weights topic (idl/foresight.idl WeightsChunk.model).
enum class Model : uint8_t { kHpn = 0, kOnline = 1, kFrozen = 2 };

class WeightBroadcaster {
 public:
  static constexpr uint32_t kChunksPerAck = 32;  ///< half the weights writer's KEEP_LAST depth (64)
  static constexpr int kAckWaitS = 2;
  /// `instance`: the learner instance every chunk names (actors take weights of one instance).
  /// `writer` nullptr: nothing is written, the publications are only counted (unit tests).
  WeightBroadcaster(eprosima::fastdds::dds::DataWriter* writer, size_t chunk_bytes, uint64_t instance);
  /// Writes every chunk of `blob` as version `version` of `model`; returns the chunk count.
  uint32_t publish(Model model, int64_t version, const std::vector<uint8_t>& blob);
  /// The largest blob published so far [bytes] (the announcement's bound for actors).
  uint64_t max_bytes() const { return max_bytes_; }
  /// Blobs of `model` published so far, and the version of the last (-1: none).
  uint64_t published(Model model) const { return published_[static_cast<size_t>(model)]; }
  int64_t last_version(Model model) const { return last_version_[static_cast<size_t>(model)]; }

 private:
  eprosima::fastdds::dds::DataWriter* writer_;
  size_t chunk_bytes_;
  uint64_t instance_;
  uint64_t max_bytes_ = 0;
  uint64_t published_[3] = {0, 0, 0};
  int64_t last_version_[3] = {-1, -1, -1};
};

}  // namespace foresight::learner_app
