// FNV-1a 64-bit checksum: weight blobs, checkpoint files, weight chunks on the wire, config hashes.
// Chainable: fnv1a64(b, nb, fnv1a64(a, na)) == fnv1a64(a + b).
#pragma once

#include <cstddef>
#include <cstdint>

namespace foresight {

constexpr uint64_t kFnv1a64Offset = 0xcbf29ce484222325ULL;

inline uint64_t fnv1a64(const void* data, size_t size, uint64_t hash = kFnv1a64Offset) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

/// A faster 64-bit checksum for large blobs on the wire (weight chunks): FNV-1a's xor-multiply
/// step applied to 64-bit little-endian words with a final avalanche, the tail bytes one by one.
/// About 8x the speed of byte-wise FNV-1a; not FNV-1a itself.
inline uint64_t word_checksum64(const void* data, size_t size, uint64_t hash = kFnv1a64Offset) {
  const auto* p = static_cast<const unsigned char*>(data);
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    __builtin_memcpy(&w, p + i, 8);
    hash = (hash ^ w) * 0x100000001b3ULL;
    hash ^= hash >> 29;
  }
  for (; i < size; ++i) hash = (hash ^ p[i]) * 0x100000001b3ULL;
  hash ^= hash >> 33;
  hash *= 0xff51afd7ed558ccdULL;
  hash ^= hash >> 33;
  return hash;
}

}  // namespace foresight
