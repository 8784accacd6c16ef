// Blobs larger than one DDS sample (weights, later checkpoints) travel as chunks: ChunkSplitter
// cuts a blob on the sending side, ChunkAssembler puts it back together on the receiving side.
// Both sides agree on the layout: `chunks` pieces of ceil(total / chunks) bytes, the last one
// shorter, and one XXH3-64 of the whole blob (common/checksum.hpp), computed once per side.
// No DDS here: the processes copy chunks into and out of their IDL messages.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace foresight::net {

class ChunkSplitter {
 public:
  /// Plans the chunks of `blob` (kept by reference: it must outlive the splitter) for pieces of
  /// at most `max_chunk_bytes` (>= 1) and computes its checksum. An empty blob is one empty chunk.
  ChunkSplitter(const std::vector<uint8_t>& blob, size_t max_chunk_bytes);
  uint32_t chunks() const { return chunks_; }
  uint64_t total_bytes() const { return blob_.size(); }
  uint64_t checksum() const { return checksum_; }
  /// Start and length of chunk `i` (< chunks()).
  std::pair<const uint8_t*, size_t> chunk(uint32_t i) const;

 private:
  const std::vector<uint8_t>& blob_;
  uint32_t chunks_;
  size_t chunk_size_;
  uint64_t checksum_;
};

/// Reassembles one stream of versioned blobs (one per model id): chunks may come in any order;
/// an older version's late chunks are ignored, a newer version replaces an incomplete one. A
/// chunk that announces a blob above `max_total_bytes`, or more chunks than the blob has bytes,
/// is refused before anything is allocated (counted in `refused`): one forged message must not
/// make every actor allocate 4.6e18 bytes.
struct ChunkAssembler {
  static constexpr uint64_t kDefaultMaxTotalBytes = 1ULL << 30;  ///< 1 GiB: the VFN's blob is ~10 MB
  uint64_t max_total_bytes = kDefaultMaxTotalBytes;
  uint64_t refused = 0;  ///< chunks refused for an impossible size or count
  int64_t version = -1;
  uint32_t chunks = 0;
  uint64_t total_bytes = 0, checksum = 0;
  std::vector<uint8_t> data;
  std::vector<uint8_t> have;
  uint32_t received = 0;
  int64_t completed_version = -1;
  uint64_t corrupt = 0;  ///< complete versions whose checksum did not match

  /// Feeds one chunk; returns true when `out` holds a complete, verified blob of a newer version.
  bool add(int64_t chunk_version, uint32_t chunk, uint32_t chunk_count, uint64_t total, uint64_t sum,
           const std::vector<uint8_t>& bytes, std::vector<uint8_t>* out);
};

}  // namespace foresight::net
