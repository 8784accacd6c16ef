// Fuzz target: the chunk assembler (common/chunks.hpp) that every weights receiver runs.
// Byte 0 even: raw chunks, records {i64 version, u32 chunk, u32 chunks, u64 total, u64 checksum,
// u16 n, n bytes} fed to ChunkAssembler::add (bounded to 1 MiB blobs so that a run stays fast);
// a returned blob must be of the announced size and checksum.
// Byte 0 odd: the round trip: the rest is {u16 max chunk bytes, u8 order seed, blob}; the blob is
// cut by ChunkSplitter, its chunks are delivered in a shuffled order with duplicates and a stale
// version's chunks mixed in, and the assembled blob must equal the original.
#include "fuzz_util.hpp"

#include "foresight/common/checksum.hpp"
#include "foresight/common/chunks.hpp"

#include <algorithm>
#include <cstdlib>

namespace {
using foresight::net::ChunkAssembler;
using foresight::net::ChunkSplitter;

void raw(foresight::fuzz::Bytes& in) {
  ChunkAssembler a;
  a.max_total_bytes = 1 << 20;
  while (!in.empty()) {
    const int64_t version = in.get<int64_t>();
    const uint32_t chunk = in.get<uint32_t>(), chunks = in.get<uint32_t>();
    const uint64_t total = in.get<uint64_t>() % (2u << 20), sum = in.get<uint64_t>();
    const std::vector<uint8_t> bytes = in.take(in.get<uint16_t>());
    std::vector<uint8_t> out;
    if (a.add(version, chunk, chunks, total, sum, bytes, &out)) {
      if (out.size() != total || foresight::xxh3_64(out.data(), out.size()) != sum) std::abort();
    }
  }
}

void round_trip(foresight::fuzz::Bytes& in) {
  const size_t max_chunk = 1 + in.get<uint16_t>() % 4096;
  uint32_t seed = in.get<uint8_t>();
  const std::vector<uint8_t> blob = in.rest();
  const ChunkSplitter split(blob, max_chunk);
  std::vector<uint32_t> order(split.chunks());
  for (uint32_t i = 0; i < split.chunks(); ++i) order[i] = i;
  auto next = [&seed] { return seed = seed * 1664525u + 1013904223u; };
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[next() % i]);
  if (!order.empty() && (seed & 1)) order.insert(order.begin() + next() % order.size(), order[next() % order.size()]);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  bool done = false;
  std::vector<uint8_t> stale{1, 2, 3};
  for (size_t k = 0; k < order.size(); ++k) {
    const auto [p, n] = split.chunk(order[k]);
    const std::vector<uint8_t> bytes(p, p + n);
    if (a.add(5, order[k], split.chunks(), split.total_bytes(), split.checksum(), bytes, &out)) {
      if (done) std::abort();  // completed twice
      done = true;
    }
    if (k == order.size() / 2) {  // once version 5 has begun, a late chunk of version 4 changes nothing
      std::vector<uint8_t> ignored;
      if (a.add(4, 0, 1, stale.size(), foresight::xxh3_64(stale.data(), stale.size()), stale, &ignored)) std::abort();
    }
  }
  if (!done || out != blob) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  foresight::fuzz::Bytes in(data + 1, size - 1);
  if (data[0] & 1)
    round_trip(in);
  else
    raw(in);
  return 0;
}
