#include "foresight/common/checksum.hpp"

#include <xxhash.h>

namespace foresight {

uint64_t xxh3_64(const void* data, size_t size) { return XXH3_64bits(data, size); }

}  // namespace foresight
