// The VFN weight blob exchanged between the trainer, the weight broadcast and the actors'
// QPolicy: a small self-describing little-endian format with a trailing checksum, so that a
// truncated or corrupted blob is rejected before it touches a network.
//
//   u32 magic 'FSWB' (0x42575346)   u32 format version (2)   i64 policy version   u32 count
//   count x { u32 name length, name bytes, u32 ndim, i64 dims[ndim], f32 data[prod(dims)] }
//   u64 XXH3-64 of every byte before it (format 1, still read: FNV-1a 64)
#pragma once

#include "foresight/common/checksum.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace foresight::nets {

constexpr uint32_t kWeightsMagic = 0x42575346u;  // "FSWB" read as little-endian bytes
constexpr uint32_t kWeightsFormatVersion = 2;  ///< what WeightsWriter writes (XXH3-64 trailer)
constexpr uint32_t kWeightsFormatFnv1a = 1;    ///< older blobs (FNV-1a 64 trailer), still parsed
using foresight::xxh3_64;                      // common/checksum.hpp
/// 16 lower-case hex digits.
std::string hex64(uint64_t value);

/// Builds a blob parameter by parameter (no copy of the data beyond the output buffer).
class WeightsWriter {
 public:
  WeightsWriter(int64_t version, uint32_t count);
  void add(const std::string& name, const std::vector<int64_t>& shape, const float* data);
  /// Appends the checksum; throws std::logic_error if fewer or more than `count` were added.
  std::vector<uint8_t> finish();

 private:
  std::vector<uint8_t> bytes_;
  uint32_t count_;
  uint32_t added_ = 0;
};

/// One parameter of a parsed blob; `data` points into the blob (unaligned: memcpy it).
struct ParameterView {
  std::string name;
  std::vector<int64_t> shape;
  int64_t numel;
  const uint8_t* data;
};

struct WeightsView {
  int64_t version;
  std::vector<ParameterView> parameters;
};

/// Checks the structure (magic, format version, bounds of every field, no trailing bytes,
/// checksum) and returns views into `bytes`. Throws std::runtime_error naming what is wrong.
WeightsView parse_weights(const uint8_t* bytes, size_t size);
inline WeightsView parse_weights(const std::vector<uint8_t>& bytes) {
  return parse_weights(bytes.data(), bytes.size());
}

}  // namespace foresight::nets
