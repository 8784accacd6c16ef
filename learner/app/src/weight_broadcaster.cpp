#include "weight_broadcaster.hpp"

#include "foresight/common/chunks.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/publisher/DataWriter.hpp>

#include <algorithm>

namespace foresight::learner_app {

WeightBroadcaster::WeightBroadcaster(eprosima::fastdds::dds::DataWriter* writer, size_t chunk_bytes, uint64_t instance)
    : writer_(writer), chunk_bytes_(chunk_bytes), instance_(instance) {}

uint32_t WeightBroadcaster::publish(Model model, int64_t version, const std::vector<uint8_t>& blob) {
  const net::ChunkSplitter split(blob, chunk_bytes_);
  msg::WeightsChunk m;
  m.model(static_cast<uint8_t>(model));
  m.version(version);
  m.chunks(split.chunks());
  m.total_bytes(split.total_bytes());
  m.checksum(split.checksum());
  m.learner_instance(instance_);
  max_bytes_ = std::max<uint64_t>(max_bytes_, blob.size());
  ++published_[static_cast<size_t>(model)];
  last_version_[static_cast<size_t>(model)] = version;
  if (writer_ == nullptr) return split.chunks();  // no DDS (the training loop's unit tests)
  for (uint32_t c = 0; c < split.chunks(); ++c) {
    const auto [p, n] = split.chunk(c);
    m.chunk(c);
    m.bytes().assign(p, p + n);
    writer_->write(&m);
    // The writer keeps the last 64 chunks (weights_writer, KEEP_LAST): a blob of more chunks than
    // that (a paper-scale VFN: 186 MB, 178 chunks) would overwrite chunks the readers have not
    // acknowledged yet and no reader would complete it. Wait for them every kChunksPerAck chunks,
    // at most kAckWaitS (a reader that stopped acknowledging delays a big blob, never blocks it).
    if ((c + 1) % kChunksPerAck == 0 && c + 1 < split.chunks()) {
      writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(kAckWaitS, 0));
    }
  }
  return split.chunks();
}

}  // namespace foresight::learner_app
