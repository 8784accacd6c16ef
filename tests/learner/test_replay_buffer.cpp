// ReplayBuffer: frames stored once, stacks rebuilt from links, terminal/unsafe handling,
// eviction safety, malformed pushes, re-balanced sampling.
#include "foresight/learner/replay_buffer.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>

using namespace foresight;
using namespace foresight::learner;

namespace {

const nets::NetworkShape kShape{2, 3, 4, 5, 5};  // 2 channels, 3 frames, 4 x 5 px

/// A frame whose every value is code/255 (exact after 8-bit storage).
std::vector<float> frame_of(int code) { return std::vector<float>(kShape.frame_floats(), code / 255.0f); }

/// The code of frame k of the stack in row b, checking the frame is uniform.
int code_at(const std::vector<float>& stacks, int b, int k) {
  const size_t n = static_cast<size_t>(kShape.frame_floats());
  const float* f = stacks.data() + (static_cast<size_t>(b) * kShape.frames + k) * n;
  for (size_t i = 1; i < n; ++i) EXPECT_EQ(f[i], f[0]);
  return static_cast<int>(std::lround(f[0] * 255.0f));
}

PushResult push(ReplayBuffer& r, uint64_t stream, int t, int code, bool done = false, bool unsafe = false,
                int action = 1, float reward = 0.0f) {
  const std::vector<float> f = frame_of(code);
  return r.push(stream, t, f.data(), action, reward, done, unsafe);
}

}  // namespace

TEST(ReplayBuffer, storesEachFrameOnce) {
  // Generate: one stream of 10 steps, then a masked unsafe action at the last step.
  ReplayBuffer r(kShape, ReplayConfig{100, 1.0});
  for (int t = 0; t < 10; ++t) ASSERT_EQ(push(r, 7, t, 10 + t), PushResult::kStored);
  // Check: 10 frames for 10 transitions (not 10 x (frames + next frames)); the last waits for t=10.
  ReplayStats s = r.stats();
  EXPECT_EQ(s.frames, 10u);
  EXPECT_EQ(s.transitions, 10u);
  EXPECT_EQ(s.sampleable, 9u);
  ASSERT_EQ(push(r, 7, 9, 99, false, /*unsafe=*/true, 0, -5.0f), PushResult::kStored);
  s = r.stats();
  EXPECT_EQ(s.frames, 10u);  // the unsafe transition shares frame t=9
  EXPECT_EQ(s.transitions, 11u);
  EXPECT_EQ(s.sampleable, 10u);
  // Memory: one byte per frame value, plus metadata.
  EXPECT_GE(s.bytes, 100u * kShape.frame_floats());
  EXPECT_LT(s.bytes, 100u * kShape.frame_floats() + 100u * 400u);
}

TEST(ReplayBuffer, paperPresetFitsTheMemoryBudget) {
  const nets::NetworkShape paper_vm{4, 3, 64, 500, 5};  // the paper raster with 4 layers
  const size_t bytes = ReplayBuffer::bytes_for(paper_vm, 8000);
  EXPECT_GE(bytes, 8000u * 128000u);  // 1.024 GB of 8-bit frames
  EXPECT_LE(bytes, 2000000000u);
  ReplayBuffer r(paper_vm, ReplayConfig{8000, 1.0});  // pages are committed only as written
  std::vector<float> f(paper_vm.frame_floats(), 0.5f);
  for (int t = 0; t < 3; ++t) EXPECT_EQ(r.push(1, t, f.data(), 0, 0.0f, false, false), PushResult::kStored);
  EXPECT_LE(r.stats().bytes, 2000000000u);
}

TEST(ReplayBuffer, rebuildsStacksPerStreamAcrossInterleavedPushes) {
  // Generate: streams A (codes 10+t) and B (codes 100+t) pushed alternately.
  ReplayBuffer r(kShape, ReplayConfig{64, 1.0});
  for (int t = 0; t < 8; ++t) {
    ASSERT_EQ(push(r, 0xA, t, 10 + t), PushResult::kStored);
    ASSERT_EQ(push(r, 0xB, t, 100 + t), PushResult::kStored);
  }
  RandomStream rng(1);
  Batch b;
  ASSERT_TRUE(r.sample(256, rng, &b));
  // Check: frames t-2, t-1, t of the own stream, the first frame repeated before t=0.
  std::map<uint64_t, int> seen;
  for (int i = 0; i < b.size; ++i) {
    const int base = b.info[i].stream == 0xA ? 10 : 100;
    const int t = b.info[i].t;
    ++seen[b.info[i].stream];
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(code_at(b.states, i, k), base + std::max(t - 2 + k, 0)) << "t " << t << " k " << k;
      EXPECT_EQ(code_at(b.next_states, i, k), base + std::max(t - 1 + k, 0)) << "t " << t << " k " << k;
    }
    EXPECT_EQ(b.dones[i], 0.0f);
    EXPECT_LT(t, 7);  // t=7 has no next frame yet
  }
  EXPECT_GT(seen[0xA], 64);
  EXPECT_GT(seen[0xB], 64);
}

TEST(ReplayBuffer, terminalAndUnsafeTransitionsHaveNoNextState) {
  // Generate: t=0..3 with done at 3, a masked unsafe action at t=1.
  ReplayBuffer r(kShape, ReplayConfig{64, 1.0});
  push(r, 1, 0, 10);
  push(r, 1, 1, 11, false, false, /*action=*/3);
  push(r, 1, 1, 0, false, /*unsafe=*/true, /*action=*/0, -5.0f);
  push(r, 1, 2, 12);
  push(r, 1, 3, 13, /*done=*/true);
  EXPECT_EQ(r.sampleable(), 5u);
  RandomStream rng(2);
  Batch b;
  ASSERT_TRUE(r.sample(200, rng, &b));
  // Check
  for (int i = 0; i < b.size; ++i) {
    const TransitionInfo& info = b.info[i];
    const bool terminal = info.unsafe || info.t == 3;
    EXPECT_EQ(b.dones[i], terminal ? 1.0f : 0.0f) << info.t;
    if (info.unsafe) {
      EXPECT_EQ(info.t, 1);
      EXPECT_EQ(b.actions[i], 0);
      EXPECT_EQ(b.rewards[i], -5.0f);
      EXPECT_EQ(code_at(b.states, i, 2), 11);  // its state is s_1, the frame shared with the real push
    }
    if (terminal) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(code_at(b.next_states, i, k), 0);
    }
  }
}

TEST(ReplayBuffer, evictionNeverFollowsALinkIntoAnOverwrittenSlot) {
  // Generate: capacity 4. A t=0..2 fill slots 0-2, B t=0..1 take slot 3 and then slot 0, so
  // A's frame t=0 is gone and its slot holds B's frame: A t=1's history must not read it.
  ReplayBuffer r(kShape, ReplayConfig{4, 1.0});
  push(r, 0xA, 0, 10);
  push(r, 0xA, 1, 11);
  push(r, 0xA, 2, 12);
  push(r, 0xB, 0, 100);
  push(r, 0xB, 1, 101);
  RandomStream rng(3);
  Batch b;
  ASSERT_TRUE(r.sample(200, rng, &b));
  // Check
  int a1 = 0;
  for (int i = 0; i < b.size; ++i) {
    const bool is_a = b.info[i].stream == 0xA;
    EXPECT_FALSE(is_a && b.info[i].t == 0) << "evicted transition sampled";
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(code_at(b.states, i, k) >= 100, !is_a);
      EXPECT_EQ(code_at(b.next_states, i, k) >= 100, !is_a);
    }
    if (is_a && b.info[i].t == 1) {
      ++a1;
      for (int k = 0; k < 3; ++k) EXPECT_EQ(code_at(b.states, i, k), 11);  // t=0 evicted: pad with t=1
      EXPECT_EQ(code_at(b.next_states, i, 2), 12);
      EXPECT_EQ(code_at(b.next_states, i, 0), 11);
    }
  }
  EXPECT_GT(a1, 0);
  EXPECT_EQ(r.stats().frames, 4u);
  EXPECT_EQ(r.size(), 4u);
}

TEST(ReplayBuffer, transitionsSharingAFrameAreRetiredWithIt) {
  // Capacity 2. The unsafe push of X reuses X's frame t=0; Z's frame then overwrites that slot.
  ReplayBuffer r(kShape, ReplayConfig{2, 1.0});
  push(r, 1, 0, 10);
  push(r, 2, 0, 20);
  push(r, 1, 0, 0, false, /*unsafe=*/true, 0, -5.0f);
  EXPECT_EQ(r.sampleable(), 1u);
  push(r, 3, 0, 30, /*done=*/true);
  // Check: only Z is left, and only Z is ever sampled.
  EXPECT_EQ(r.sampleable(), 1u);
  EXPECT_EQ(r.size(), 1u);
  RandomStream rng(4);
  Batch b;
  ASSERT_TRUE(r.sample(20, rng, &b));
  for (int i = 0; i < b.size; ++i) {
    EXPECT_EQ(b.info[i].stream, 3u);
    EXPECT_EQ(code_at(b.states, i, 2), 30);
  }
}

TEST(ReplayBuffer, countsAndRejectsMalformedPushes) {
  ReplayBuffer r(kShape, ReplayConfig{16, 1.0});
  std::vector<float> f = frame_of(10);
  ASSERT_EQ(r.push(1, 0, f.data(), 1, 0.0f, false, false), PushResult::kStored);
  // Generate and check, one per reason
  EXPECT_EQ(r.push(1, 1, f.data(), f.size() - 1, 1, 0.0f, false, false), PushResult::kBadFrameSize);
  EXPECT_EQ(r.push(1, 1, nullptr, 1, 0.0f, false, false), PushResult::kBadFrameSize);
  EXPECT_EQ(r.push(1, 1, f.data(), -1, 0.0f, false, false), PushResult::kBadAction);
  EXPECT_EQ(r.push(1, 1, f.data(), 5, 0.0f, false, false), PushResult::kBadAction);
  EXPECT_EQ(r.push(1, 1, f.data(), 1, std::numeric_limits<float>::infinity(), false, false), PushResult::kNonFinite);
  std::vector<float> nan = f;
  nan[7] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(r.push(1, 1, nan.data(), 1, 0.0f, false, false), PushResult::kNonFinite);
  EXPECT_EQ(r.push(1, 0, f.data(), 1, 0.0f, false, false), PushResult::kBadStep);  // duplicate real step
  EXPECT_EQ(r.push(1, -1, f.data(), 1, 0.0f, false, false), PushResult::kBadStep);
  ASSERT_EQ(r.push(1, 1, f.data(), 1, 0.0f, false, false), PushResult::kStored);
  EXPECT_EQ(r.push(1, 0, f.data(), 1, 0.0f, false, true), PushResult::kBadStep);  // back in time
  const ReplayStats s = r.stats();
  EXPECT_EQ(r.rejected(), 9u);
  EXPECT_EQ(s.rejected[static_cast<int>(PushResult::kBadFrameSize)], 2u);
  EXPECT_EQ(s.rejected[static_cast<int>(PushResult::kBadAction)], 2u);
  EXPECT_EQ(s.rejected[static_cast<int>(PushResult::kNonFinite)], 2u);
  EXPECT_EQ(s.rejected[static_cast<int>(PushResult::kBadStep)], 3u);
  EXPECT_EQ(s.pushes, 11u);
  EXPECT_EQ(s.frames, 2u);  // nothing rejected was stored
  EXPECT_EQ(s.transitions, 2u);
}

TEST(ReplayBuffer, quantisesAndClipsToTheConfiguredRange) {
  // frame_value_max 2: the summed-layer VM (road + vehicle) keeps values above 1.
  ReplayBuffer r(kShape, ReplayConfig{8, 2.0});
  std::vector<float> f(kShape.frame_floats(), 2.0f);
  f[0] = 3.0f;   // clipped to 2
  f[1] = -1.0f;  // clipped to 0
  f[2] = 1.0f;
  r.push(1, 0, f.data(), 0, 1.0f, true, false);
  RandomStream rng(5);
  Batch b;
  ASSERT_TRUE(r.sample(1, rng, &b));
  EXPECT_FLOAT_EQ(b.states[2 * kShape.frame_floats() + 0], 2.0f);
  EXPECT_FLOAT_EQ(b.states[2 * kShape.frame_floats() + 1], 0.0f);
  EXPECT_NEAR(b.states[2 * kShape.frame_floats() + 2], 1.0f, 1.01f / 255.0f);  // half a 2/255 step
  EXPECT_FLOAT_EQ(b.states[2 * kShape.frame_floats() + 3], 2.0f);
  EXPECT_EQ(r.stats().clipped_values, 2u);
}

TEST(ReplayBuffer, storesEncodedFramesAsTheyArrive) {
  // Generate: bytes in the code of value_max 4 (summed layers), as an actor sends them
  ReplayBuffer r(kShape, ReplayConfig{8, 4.0});
  std::vector<uint8_t> q(static_cast<size_t>(kShape.frame_floats()));
  for (size_t i = 0; i < q.size(); ++i) q[i] = static_cast<uint8_t>(i * 7);
  ASSERT_EQ(r.push_encoded(1, 0, q.data(), q.size(), 1, 0.5f, true, false), PushResult::kStored);
  EXPECT_EQ(r.push_encoded(2, 0, q.data(), q.size() - 1, 1, 0.5f, true, false), PushResult::kBadFrameSize);
  EXPECT_EQ(r.push_encoded(3, 0, nullptr, q.size(), 1, 0.5f, true, false), PushResult::kBadFrameSize);
  // Check: each byte comes back as byte * 4 / 255, exactly the codec's value
  RandomStream rng(5);
  Batch b;
  ASSERT_TRUE(r.sample(1, rng, &b));
  const float* s_t = b.states.data() + 2 * kShape.frame_floats();
  for (size_t i = 0; i < q.size(); ++i) EXPECT_EQ(s_t[i], r.codec().decode(q[i])) << i;
  EXPECT_FLOAT_EQ(r.codec().decode(255), 4.0f);
  EXPECT_EQ(r.stats().clipped_values, 0u);
  EXPECT_EQ(r.rejected(), 2u);
}

TEST(ReplayBuffer, samplingWeightRebalancesTransitions) {
  // Generate: 100 terminal transitions, half of them with action 4.
  ReplayBuffer r(kShape, ReplayConfig{128, 1.0});
  for (int i = 0; i < 100; ++i) push(r, static_cast<uint64_t>(i), 0, i, true, false, i % 2 ? 4 : 1);
  r.set_sampling_weight([](const TransitionInfo& info) { return info.action == 4 ? 3.0 : 1.0; });
  // Check: P(action 4) = 3/4
  RandomStream rng(6);
  Batch b;
  ASSERT_TRUE(r.sample(4000, rng, &b));
  int fours = 0;
  for (int64_t a : b.actions) fours += a == 4;
  EXPECT_NEAR(fours / 4000.0, 0.75, 0.03);
  // A weight of zero excludes; weights apply to later transitions too.
  r.set_sampling_weight([](const TransitionInfo& info) { return info.action == 4 ? 0.0 : -1.0; });
  EXPECT_FALSE(r.sample(1, rng, &b));
  r.set_sampling_weight([](const TransitionInfo& info) { return info.action == 2 ? 1.0 : 0.0; });
  push(r, 1000, 0, 5, true, false, 2);
  ASSERT_TRUE(r.sample(50, rng, &b));
  for (int64_t a : b.actions) EXPECT_EQ(a, 2);
  r.set_sampling_weight({});  // uniform again
  ASSERT_TRUE(r.sample(500, rng, &b));
  fours = 0;
  for (int64_t a : b.actions) fours += a == 4;
  EXPECT_NEAR(fours / 500.0, 50.0 / 101.0, 0.08);
}

TEST(ReplayBuffer, emptyAndGappedStreams) {
  ReplayBuffer r(kShape, ReplayConfig{16, 1.0});
  RandomStream rng(7);
  Batch b;
  EXPECT_FALSE(r.sample(4, rng, &b));
  EXPECT_EQ(b.size, 0);
  EXPECT_THROW(r.sample(0, rng, &b), std::invalid_argument);
  // A step went missing (t=1 lost in transport): t=0 can never get its next state.
  push(r, 1, 0, 10);
  push(r, 1, 2, 12);
  push(r, 1, 3, 13);
  EXPECT_EQ(r.sampleable(), 1u);  // t=2 only
  EXPECT_EQ(r.stats().orphaned, 1u);
  ASSERT_TRUE(r.sample(5, rng, &b));
  for (int i = 0; i < b.size; ++i) {
    EXPECT_EQ(b.info[i].t, 2);
    EXPECT_EQ(code_at(b.states, i, 0), 12);  // no link across the gap: padded with t=2
    EXPECT_EQ(code_at(b.states, i, 1), 12);
  }
  EXPECT_THROW(ReplayBuffer(kShape, ReplayConfig{0, 1.0}), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(kShape, ReplayConfig{4, 0.0}), std::invalid_argument);
}
