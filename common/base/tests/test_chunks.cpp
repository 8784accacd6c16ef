// Weight chunks: the splitter's layout, reassembly in any order, checksum verification, stale
// versions ignored.
#include "foresight/common/checksum.hpp"
#include "foresight/common/chunks.hpp"

#include <gtest/gtest.h>

using foresight::net::ChunkAssembler;
using foresight::net::ChunkSplitter;

namespace {
/// A blob cut by the product's splitter.
struct Blob {
  std::vector<uint8_t> data;
  uint64_t sum;
  std::vector<std::vector<uint8_t>> chunks;
  Blob(size_t n, size_t max_chunk, uint8_t seed) : data(n) {
    for (size_t i = 0; i < n; ++i) data[i] = static_cast<uint8_t>(i * 7 + seed);
    const ChunkSplitter s(data, max_chunk);
    sum = s.checksum();
    for (uint32_t c = 0; c < s.chunks(); ++c) {
      const auto [p, len] = s.chunk(c);
      chunks.emplace_back(p, p + len);
    }
  }
};
}  // namespace

TEST(ChunkSplitter, cutsEvenPiecesNoLargerThanTheLimit) {
  // Generate
  std::vector<uint8_t> blob(10007);
  for (size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<uint8_t>(i);
  const ChunkSplitter s(blob, 2600);
  // Check: ceil(10007 / 2600) = 4 pieces of ceil(10007 / 4) = 2502 bytes, the last 2501
  ASSERT_EQ(s.chunks(), 4u);
  EXPECT_EQ(s.total_bytes(), 10007u);
  EXPECT_EQ(s.checksum(), foresight::xxh3_64(blob.data(), blob.size()));
  std::vector<uint8_t> joined;
  for (uint32_t c = 0; c < s.chunks(); ++c) {
    const auto [p, len] = s.chunk(c);
    EXPECT_LE(len, 2600u);
    EXPECT_EQ(len, c < 3 ? 2502u : 2501u);
    joined.insert(joined.end(), p, p + len);
  }
  EXPECT_EQ(joined, blob);
  EXPECT_THROW(s.chunk(4), std::out_of_range);
}

TEST(ChunkSplitter, handlesEmptyAndExactlyDividedBlobs) {
  const std::vector<uint8_t> empty;
  const ChunkSplitter e(empty, 100);
  EXPECT_EQ(e.chunks(), 1u);
  EXPECT_EQ(e.chunk(0).second, 0u);
  const std::vector<uint8_t> four_k(4096, 1);
  const ChunkSplitter f(four_k, 1024);
  EXPECT_EQ(f.chunks(), 4u);
  for (uint32_t c = 0; c < 4; ++c) EXPECT_EQ(f.chunk(c).second, 1024u);
  EXPECT_THROW(ChunkSplitter(four_k, 0), std::invalid_argument);
}

TEST(ChunkAssembler, reassemblesChunksArrivingInAnyOrder) {
  Blob b(10007, 2600, 1);
  ASSERT_EQ(b.chunks.size(), 4u);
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
  Blob b(5000, 2500, 3);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  auto bad = b.chunks[1];
  bad[17] ^= 1;
  EXPECT_FALSE(a.add(1, 0, 2, b.data.size(), b.sum, b.chunks[0], &out));
  EXPECT_FALSE(a.add(1, 1, 2, b.data.size(), b.sum, bad, &out));
  EXPECT_EQ(a.corrupt, 1u);
  // the next version still goes through
  Blob c(5000, 2500, 4);
  EXPECT_FALSE(a.add(2, 1, 2, c.data.size(), c.sum, c.chunks[1], &out));
  EXPECT_TRUE(a.add(2, 0, 2, c.data.size(), c.sum, c.chunks[0], &out));
  EXPECT_EQ(out, c.data);
}

TEST(ChunkAssembler, aNewerVersionReplacesAnIncompleteOne) {
  Blob old_blob(3000, 1000, 5), new_blob(3000, 1000, 6);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  EXPECT_FALSE(a.add(1, 0, 3, 3000, old_blob.sum, old_blob.chunks[0], &out));
  for (uint32_t c = 0; c < 2; ++c) EXPECT_FALSE(a.add(2, c, 3, 3000, new_blob.sum, new_blob.chunks[c], &out));
  EXPECT_FALSE(a.add(1, 1, 3, 3000, old_blob.sum, old_blob.chunks[1], &out));  // late chunk of v1: ignored
  EXPECT_TRUE(a.add(2, 2, 3, 3000, new_blob.sum, new_blob.chunks[2], &out));
  EXPECT_EQ(out, new_blob.data);
}

TEST(ChunkAssembler, refusesAnImpossibleSizeBeforeAllocatingAndKeepsWorking) {
  // issue 12, item 1: one WeightsChunk announcing 4.6e18 bytes made every actor abort (bad_alloc)
  Blob b(3000, 1000, 7);
  ChunkAssembler a;
  std::vector<uint8_t> out;
  EXPECT_FALSE(a.add(9, 0, 3, 4600000000000000000ULL, b.sum, b.chunks[0], &out));
  EXPECT_FALSE(a.add(9, 0, 3, ChunkAssembler::kDefaultMaxTotalBytes + 1, b.sum, b.chunks[0], &out));
  EXPECT_FALSE(a.add(9, 0, 4000, 3000, b.sum, b.chunks[0], &out)) << "more chunks than bytes";
  EXPECT_FALSE(a.add(9, 0, 3, 10, b.sum, b.chunks[0], &out)) << "a chunk larger than the blob";
  EXPECT_EQ(a.refused, 4u);
  EXPECT_EQ(a.data.capacity(), 0u) << "nothing was allocated";
  EXPECT_EQ(a.version, -1) << "the refused chunks did not claim a version";
  for (uint32_t c = 0; c < 3; ++c) EXPECT_EQ(a.add(2, c, 3, 3000, b.sum, b.chunks[c], &out), c == 2);
  EXPECT_EQ(out, b.data);
  // an empty blob (one empty chunk) is still fine
  ChunkAssembler e;
  const std::vector<uint8_t> none;
  EXPECT_TRUE(e.add(1, 0, 1, 0, foresight::xxh3_64(none.data(), 0), none, &out));
  EXPECT_TRUE(out.empty());
}

TEST(Checksum, xxh3MatchesKnownValuesAndDependsOnEveryByte) {
  // XXH3-64, seed 0: the published value for the empty input, and "abc" as libxxhash 0.8.1 gives it
  EXPECT_EQ(foresight::xxh3_64("", 0), 0x2d06800538d394c2ULL);
  EXPECT_EQ(foresight::xxh3_64("abc", 3), 0x78af5f94892f3950ULL);
  std::vector<uint8_t> d(1001, 9);
  const uint64_t h = foresight::xxh3_64(d.data(), d.size());
  for (size_t i : {0u, 7u, 8u, 999u, 1000u}) {
    d[i] ^= 0x40;
    EXPECT_NE(foresight::xxh3_64(d.data(), d.size()), h) << i;
    d[i] ^= 0x40;
  }
  EXPECT_EQ(foresight::xxh3_64(d.data(), d.size()), h);
}
