#include "foresight/common/chunks.hpp"

#include "foresight/common/checksum.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace foresight::net {

ChunkSplitter::ChunkSplitter(const std::vector<uint8_t>& blob, size_t max_chunk_bytes) : blob_(blob) {
  if (max_chunk_bytes == 0) throw std::invalid_argument("ChunkSplitter: max_chunk_bytes must be >= 1");
  chunks_ = static_cast<uint32_t>(std::max<size_t>(1, (blob.size() + max_chunk_bytes - 1) / max_chunk_bytes));
  // Even pieces (the receiver derives the same size from total and count).
  chunk_size_ = (blob.size() + chunks_ - 1) / chunks_;
  checksum_ = xxh3_64(blob.data(), blob.size());
}

std::pair<const uint8_t*, size_t> ChunkSplitter::chunk(uint32_t i) const {
  if (i >= chunks_) throw std::out_of_range("ChunkSplitter: no chunk " + std::to_string(i));
  const size_t begin = std::min(blob_.size(), static_cast<size_t>(i) * chunk_size_);
  const size_t end = std::min(blob_.size(), begin + chunk_size_);
  return {blob_.data() + begin, end - begin};
}

bool ChunkAssembler::add(int64_t chunk_version, uint32_t chunk, uint32_t chunk_count, uint64_t total, uint64_t sum,
                         const std::vector<uint8_t>& bytes, std::vector<uint8_t>* out) {
  if (chunk_version <= completed_version || chunk_count == 0 || chunk >= chunk_count) return false;
  if (total > max_total_bytes || chunk_count > std::max<uint64_t>(total, 1) || bytes.size() > total) {
    ++refused;
    return false;
  }
  if (chunk_version != version) {
    if (chunk_version < version) return false;  // an older version's late chunk
    version = chunk_version;
    chunks = chunk_count;
    total_bytes = total;
    checksum = sum;
    data.assign(total, 0);
    have.assign(chunk_count, 0);
    received = 0;
  }
  if (chunk_count != chunks || total != total_bytes || have[chunk]) return false;
  const uint64_t chunk_size = (total_bytes + chunks - 1) / chunks;
  const uint64_t offset = chunk * chunk_size;
  if (offset + bytes.size() > total_bytes) return false;
  // An empty blob is one empty chunk: data() may then be null, and memcpy must not see it (UBSan).
  if (!bytes.empty()) std::memcpy(data.data() + offset, bytes.data(), bytes.size());
  have[chunk] = 1;
  if (++received < chunks) return false;
  if (xxh3_64(data.data(), data.size()) != checksum) {
    ++corrupt;
    version = -1;
    return false;
  }
  completed_version = version;
  out->swap(data);
  return true;
}

}  // namespace foresight::net
