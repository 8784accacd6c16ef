// Checksums. XXH3-64 (xxHash, libxxhash) for everything large and integrity-checked: weight blobs,
// weight chunks on the wire, checkpoint files — one pass per side. FNV-1a 64 stays for small
// identities (config hashes, instance ids) and for reading files written before XXH3.
#pragma once

#include <cstddef>
#include <cstdint>

namespace foresight {

/// XXH3-64 with seed 0 (the value `xxh64sum -H3` prints).
uint64_t xxh3_64(const void* data, size_t size);

constexpr uint64_t kFnv1a64Offset = 0xcbf29ce484222325ULL;

/// FNV-1a 64; chainable: fnv1a64(b, nb, fnv1a64(a, na)) == fnv1a64(a + b).
inline uint64_t fnv1a64(const void* data, size_t size, uint64_t hash = kFnv1a64Offset) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

}  // namespace foresight
