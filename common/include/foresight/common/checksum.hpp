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

}  // namespace foresight
