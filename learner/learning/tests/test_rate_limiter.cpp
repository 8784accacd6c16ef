// The rate limiter (Reverb's SampleToInsertRatio): grants and waits, the band, the step budget, and
// the credit split over actor processes.
#include "foresight/learner/rate_limiter.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

using foresight::learner::GrantBook;
using foresight::learner::Grants;
using foresight::learner::RateLimiter;
using foresight::learner::RateLimiterConfig;

namespace {
RateLimiterConfig spi(double samples_per_insert, int64_t min_size = 100, double tolerance = 64) {
  RateLimiterConfig c;
  c.samples_per_insert = samples_per_insert;
  c.min_size_to_sample = min_size;
  c.tolerance = tolerance;
  return c;
}
}  // namespace

TEST(RateLimiter, waitsForTheMinimumSizeThenGrantsWithinTheBand) {
  RateLimiter r(spi(4, 100, 64));
  EXPECT_FALSE(r.can_sample(32));
  // before any sample: min_size + tolerance / spi inserts are granted
  EXPECT_EQ(r.ceiling(), 100 + 16);
  r.inserted(99);
  EXPECT_FALSE(r.can_sample(32));
  r.inserted(1);
  // at min_size: diff 0, a batch of 32 leaves diff -32 >= -64: allowed; a second one too; a third not
  EXPECT_TRUE(r.can_sample(32));
  r.sampled(32);
  EXPECT_TRUE(r.can_sample(32));
  r.sampled(32);
  EXPECT_FALSE(r.can_sample(32));  // the learner is ahead: it waits
  // 64 samples drawn: inserts up to 100 + (64 + 64) / 4 = 132
  EXPECT_EQ(r.ceiling(), 132);
  EXPECT_EQ(r.credit(), 32);
  r.inserted(8);  // diff 4 * 8 - 64 = -32: one more batch of 32 would be -64: allowed
  EXPECT_TRUE(r.can_sample(32));
  r.inserted(24);
  EXPECT_EQ(r.credit(), 0);  // the actors are ahead: they wait
}

// Held to the band from both sides, samples / inserts after the prefill converges to the ratio,
// whatever the order the two sides run in.
TEST(RateLimiter, holdsTheRatioWhicheverSideIsFaster) {
  for (const int actor_burst : {1, 7, 50}) {
    RateLimiter r(spi(2, 200, 128));
    long updates = 0;
    while (r.inserts() < 20000) {
      for (int i = 0; i < actor_burst && r.credit() > 0; ++i) r.inserted(1);
      while (r.can_sample(64)) {
        r.sampled(64);
        ++updates;
      }
    }
    EXPECT_NEAR(r.ratio(), 2.0, 128.0 / (20000 - 200) + 1e-9) << actor_burst;
    EXPECT_NEAR(static_cast<double>(updates), 2.0 * (20000 - 200) / 64, 3.0) << actor_burst;
  }
}

TEST(RateLimiter, stopsGrantingAtTheStepBudget) {
  RateLimiterConfig c = spi(1, 10, 1000);
  c.max_inserts = 50;
  RateLimiter r(c);
  EXPECT_EQ(r.ceiling(), 50);
  r.inserted(50);
  EXPECT_TRUE(r.budget_spent());
  EXPECT_EQ(r.credit(), 0);
  // actors that step 3 AVs at once can leave the last 1 or 2 steps unused: those count as spent
  c.budget_slack = 2;
  RateLimiter s(c);
  s.inserted(47);
  EXPECT_FALSE(s.budget_spent());
  s.inserted(1);
  EXPECT_TRUE(s.budget_spent());
}

TEST(RateLimiter, offAllowsEverythingAfterThePrefill) {
  RateLimiter r(spi(0, 10, 0));
  EXPECT_FALSE(r.enabled());
  EXPECT_FALSE(r.can_sample(64));
  r.inserted(10);
  for (int i = 0; i < 100; ++i) r.sampled(64);
  EXPECT_TRUE(r.can_sample(64));
  EXPECT_GT(r.credit(), 1000000000);
}

TEST(RateLimiter, resumesFromCheckpointCounts) {
  RateLimiter r(spi(4, 100, 64));
  r.restore(1100, 4000);
  EXPECT_EQ(r.ceiling(), 100 + (4000 + 64) / 4);
  EXPECT_TRUE(r.can_sample(32));  // diff 4 * 1000 - 4000 = 0
}

TEST(RateLimiter, rejectsAnInvalidConfig) {
  EXPECT_THROW(RateLimiter{spi(-1)}, std::invalid_argument);
  EXPECT_THROW(RateLimiter{spi(1, 0)}, std::invalid_argument);
  EXPECT_THROW(RateLimiter{spi(1, 10, -1)}, std::invalid_argument);
}

TEST(GrantBook, splitsTheCreditOverActiveSendersAndLeavesRoomForANewcomer) {
  GrantBook book(10.0);
  book.received(7, 100, 0.0);
  book.received(9, 40, 1.0);
  Grants g = book.grants(60, 2.0);
  ASSERT_EQ(g.instances.size(), 2u);
  EXPECT_EQ(g.instances[0], 7u);
  EXPECT_EQ(g.ceilings[0], 130u);  // 100 received + 60 / 2
  EXPECT_EQ(g.ceilings[1], 70u);
  EXPECT_EQ(g.newcomer, 20u);      // 60 / 3
  // instance 7 goes quiet for longer than 10 s: it leaves the list, the other gets all the credit
  book.received(9, 0, 12.0);
  g = book.grants(60, 12.0);
  ASSERT_EQ(g.instances.size(), 1u);
  EXPECT_EQ(g.ceilings[0], 100u);
  // no credit: every ceiling is what was received
  g = book.grants(-5, 12.0);
  EXPECT_EQ(g.ceilings[0], 40u);
  EXPECT_EQ(g.newcomer, 0u);
}

TEST(GrantBook, staysBoundedUnderForgedInstances) {
  GrantBook book(10.0);
  for (uint64_t i = 0; i < 3 * GrantBook::kMaxSenders; ++i) book.received(i + 1, 1, static_cast<double>(i) * 0.001);
  const Grants g = book.grants(100, 12.3);
  EXPECT_LE(g.instances.size(), GrantBook::kMaxSenders);
  EXPECT_LE(book.active(12.3), GrantBook::kMaxSenders);
}
