// Weight chunks: reassembly in any order, checksum verification, stale versions ignored.
#include "foresight/common/dds.hpp"

#include <gtest/gtest.h>

using foresight::net::ChunkAssembler;
using foresight::word_checksum64;

namespace {
struct Blob {
  std::vector<uint8_t> data;
  uint64_t sum;
  std::vector<std::vector<uint8_t>> chunks;
  Blob(size_t n, uint32_t k, uint8_t seed) : data(n) {
    for (size_t i = 0; i < n; ++i) data[i] = static_cast<uint8_t>(i * 7 + seed);
    sum = word_checksum64(data.data(), data.size());
    const size_t size = (n + k - 1) / k;
    for (uint32_t c = 0; c < k; ++c) {
      const size_t b = c * size, e = std::min(n, b + size);
      chunks.emplace_back(data.begin() + static_cast<long>(b), data.begin() + static_cast<long>(e));
    }
  }
};
}  // namespace

TEST(ChunkAssembler, reassemblesChunksArrivingInAnyOrder) {
  Blob b(10007, 4, 1);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  for (uint32_t c : {2u, 0u, 3u}) EXPECT_FALSE(a.add(5, c, 4, b.data.size(), b.sum, b.chunks[c], &out));
  EXPECT_TRUE(a.add(5, 1, 4, b.data.size(), b.sum, b.chunks[1], &out));
  EXPECT_EQ(out, b.data);
  // a repeated or older version is not delivered again
  EXPECT_FALSE(a.add(5, 1, 4, b.data.size(), b.sum, b.chunks[1], &out));
  EXPECT_FALSE(a.add(4, 0, 4, b.data.size(), b.sum, b.chunks[0], &out));
}

TEST(ChunkAssembler, rejectsACorruptedBlobAndCountsIt) {
  Blob b(5000, 2, 3);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  auto bad = b.chunks[1];
  bad[17] ^= 1;
  EXPECT_FALSE(a.add(1, 0, 2, b.data.size(), b.sum, b.chunks[0], &out));
  EXPECT_FALSE(a.add(1, 1, 2, b.data.size(), b.sum, bad, &out));
  EXPECT_EQ(a.corrupt, 1u);
  // the next version still goes through
  Blob c(5000, 2, 4);
  EXPECT_FALSE(a.add(2, 1, 2, c.data.size(), c.sum, c.chunks[1], &out));
  EXPECT_TRUE(a.add(2, 0, 2, c.data.size(), c.sum, c.chunks[0], &out));
  EXPECT_EQ(out, c.data);
}

TEST(ChunkAssembler, aNewerVersionReplacesAnIncompleteOne) {
  Blob old_blob(3000, 3, 5), new_blob(3000, 3, 6);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  EXPECT_FALSE(a.add(1, 0, 3, 3000, old_blob.sum, old_blob.chunks[0], &out));
  for (uint32_t c = 0; c < 2; ++c) EXPECT_FALSE(a.add(2, c, 3, 3000, new_blob.sum, new_blob.chunks[c], &out));
  EXPECT_FALSE(a.add(1, 1, 3, 3000, old_blob.sum, old_blob.chunks[1], &out));  // late chunk of v1: ignored
  EXPECT_TRUE(a.add(2, 2, 3, 3000, new_blob.sum, new_blob.chunks[2], &out));
  EXPECT_EQ(out, new_blob.data);
}

TEST(Checksum, wordChecksumDependsOnEveryByte) {
  std::vector<uint8_t> d(1001, 9);
  const uint64_t h = word_checksum64(d.data(), d.size());
  for (size_t i : {0u, 7u, 8u, 999u, 1000u}) {
    d[i] ^= 0x40;
    EXPECT_NE(word_checksum64(d.data(), d.size()), h) << i;
    d[i] ^= 0x40;
  }
  EXPECT_EQ(word_checksum64(d.data(), d.size()), h);
}
