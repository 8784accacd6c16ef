// ReplayBuffer: frames stored once, stacks rebuilt from links, terminal/unsafe handling,
// eviction safety, malformed pushes, re-balanced sampling.
#include "foresight/learner/replay_buffer.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <deque>
#include <map>
#include <set>
#include <tuple>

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
                int action = 1, float reward = 0.0f, bool crashed = false) {
  const std::vector<float> f = frame_of(code);
  return r.push(stream, t, f.data(), action, reward, done, unsafe, crashed);
}

/// A crash step: terminal, crashed.
PushResult push_crash(ReplayBuffer& r, uint64_t stream, int t, int code, int action = 1) {
  return push(r, stream, t, code, /*done=*/true, false, action, -1.0f, /*crashed=*/true);
}

ReplayConfig rebalanced(int capacity, double crash_share, int crash_steps_before) {
  ReplayConfig c{capacity, 1.0};
  c.crash_share = crash_share;
  c.crash_steps_before = crash_steps_before;
  return c;
}

/// The crash flag of every sampleable transition, by (stream, t, unsafe), from many draws.
std::map<std::tuple<uint64_t, int, bool>, bool> crash_flags(const ReplayBuffer& r, int draws, uint64_t seed) {
  RandomStream rng(seed);
  Batch b;
  std::map<std::tuple<uint64_t, int, bool>, bool> flags;
  if (!r.sample(draws, rng, &b)) return flags;
  for (const TransitionInfo& info : b.info) flags[{info.stream, info.t, info.unsafe}] = info.crash;
  return flags;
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

TEST(ReplayBuffer, aCrashMarksItsStepAndTheStepsBeforeItInTheSameStream) {
  // Generate: A and B interleaved, t=0..7, A crashes at t=7; C has a gap (t=3 lost) and crashes
  // at t=5; D has a masked unsafe action (pushed before the real one) at t=1 and crashes at t=3.
  ReplayBuffer r(kShape, rebalanced(128, 0.0, 3));
  for (int t = 0; t < 8; ++t) {
    ASSERT_EQ(t < 7 ? push(r, 0xA, t, 10 + t) : push_crash(r, 0xA, t, 10 + t), PushResult::kStored);
    ASSERT_EQ(push(r, 0xB, t, 100 + t, t == 7), PushResult::kStored);
  }
  for (int t : {0, 1, 2, 4}) push(r, 0xC, t, 50 + t);
  push_crash(r, 0xC, 5, 55);
  push(r, 0xD, 0, 60);
  push(r, 0xD, 1, 0, false, /*unsafe=*/true, 0, -5.0f);
  push(r, 0xD, 1, 61);
  push(r, 0xD, 2, 62);
  push_crash(r, 0xD, 3, 63);
  // Check: A t=4..7, C t=4..5 (the gap stops the walk), D t=0..3 without the unsafe one.
  const std::set<std::tuple<uint64_t, int, bool>> want{
      {0xA, 4, false}, {0xA, 5, false}, {0xA, 6, false}, {0xA, 7, false}, {0xC, 4, false}, {0xC, 5, false},
      {0xD, 0, false}, {0xD, 1, false}, {0xD, 2, false}, {0xD, 3, false}};
  const auto flags = crash_flags(r, 20000, 11);
  EXPECT_EQ(flags.size(), r.sampleable());  // every sampleable transition was seen
  for (const auto& [key, crash] : flags) EXPECT_EQ(crash, want.count(key) == 1) << std::hex << std::get<0>(key) << " t " << std::dec << std::get<1>(key);
  EXPECT_EQ(r.crash_related(), want.size());  // C t=2 (orphaned, not sampleable) is not marked
  EXPECT_EQ(r.stats().crash_transitions, want.size());

  // crash_steps_before 0: only the crash step itself; a weight that depends on the mark sees it
  // also for transitions marked after they became sampleable.
  ReplayBuffer r0(kShape, rebalanced(64, 0.0, 0));
  for (int t = 0; t < 4; ++t) push(r0, 1, t, 10 + t);
  push_crash(r0, 1, 4, 14);
  EXPECT_EQ(r0.crash_related(), 1u);
  ReplayBuffer r5(kShape, rebalanced(64, 0.0, 5));
  r5.set_sampling_weight([](const TransitionInfo& info) { return info.crash ? 1.0 : 0.0; });
  for (int t = 0; t < 10; ++t) push(r5, 1, t, 10 + t);
  push(r5, 2, 0, 20, /*done=*/true);
  push_crash(r5, 1, 10, 20);
  EXPECT_EQ(r5.crash_related(), 6u);
  RandomStream rng(12);
  Batch b;
  ASSERT_TRUE(r5.sample(500, rng, &b));
  std::set<int> ts;
  for (const TransitionInfo& info : b.info) {
    EXPECT_TRUE(info.crash);
    EXPECT_EQ(info.stream, 1u);
    ts.insert(info.t);
  }
  EXPECT_EQ(ts, (std::set<int>{5, 6, 7, 8, 9, 10}));
}

TEST(ReplayBuffer, rebalancedSamplingDrawsTheConfiguredCrashShare) {
  // Generate: 2,000 one-step episodes, 100 of them (5 %) crashes; half of the others take action 4.
  auto fill = [](ReplayBuffer& r, bool crash_flags_on) {
    for (int i = 0; i < 2000; ++i) {
      const bool crash = i % 20 == 7;
      if (crash && crash_flags_on)
        push_crash(r, static_cast<uint64_t>(i), 0, i % 250, 2);
      else
        push(r, static_cast<uint64_t>(i), 0, i % 250, true, false, i % 2 ? 4 : 1);
    }
  };
  auto share_of = [](const ReplayBuffer& r, uint64_t seed, int* fours_of_rest = nullptr) {
    RandomStream rng(seed);
    Batch b;
    int crash = 0, rest = 0, fours = 0;
    for (int k = 0; k < 20; ++k) {
      EXPECT_TRUE(r.sample(1000, rng, &b));
      for (int i = 0; i < b.size; ++i) {
        EXPECT_EQ(b.info[i].crash, b.info[i].stream % 20 == 7);
        crash += b.info[i].crash;
        rest += !b.info[i].crash;
        fours += !b.info[i].crash && b.actions[i] == 4;
      }
    }
    if (fours_of_rest != nullptr) *fours_of_rest = fours * 10000 / std::max(rest, 1);  // per 10,000
    return crash / 20000.0;
  };
  // Check: 30 % of 20,000 draws within 4 binomial standard deviations (0.0032 each)
  const double tol = 4 * std::sqrt(0.3 * 0.7 / 20000);
  ReplayBuffer r(kShape, rebalanced(4096, 0.3, 3));
  fill(r, true);
  EXPECT_EQ(r.crash_related(), 100u);
  EXPECT_NEAR(share_of(r, 21), 0.3, tol);
  EXPECT_EQ(r.stats().sampled, 20000u);
  EXPECT_NEAR(static_cast<double>(r.stats().crash_sampled) / 20000.0, 0.3, tol);
  // The sampling weight still applies within each class: of the others, 900 take action 4 (weight
  // 3) and 1,000 action 1 (weight 1), P(action 4 | not crash) = 2700/3700.
  r.set_sampling_weight([](const TransitionInfo& info) { return info.action == 4 ? 3.0 : 1.0; });
  int fours = 0;
  EXPECT_NEAR(share_of(r, 22, &fours), 0.3, tol);
  EXPECT_NEAR(fours / 10000.0, 2700.0 / 3700.0, 4 * std::sqrt(0.73 * 0.27 / 14000));
  // A class without weight is never drawn: all from the other one.
  r.set_sampling_weight([](const TransitionInfo& info) { return info.crash ? 0.0 : 1.0; });
  EXPECT_EQ(share_of(r, 23), 0.0);
  r.set_sampling_weight([](const TransitionInfo& info) { return info.crash ? 1.0 : 0.0; });
  EXPECT_EQ(share_of(r, 24), 1.0);

  // crash_share 0: proportional over everything (5 %), draw for draw what a buffer without
  // crash flags gives.
  const double tol0 = 4 * std::sqrt(0.05 * 0.95 / 20000);
  ReplayBuffer r0(kShape, rebalanced(4096, 0.0, 3));
  ReplayBuffer plain(kShape, ReplayConfig{4096, 1.0});
  fill(r0, true);
  fill(plain, false);
  EXPECT_NEAR(share_of(r0, 25), 0.05, tol0);
  RandomStream ra(26), rb(26);
  Batch ba, bb;
  ASSERT_TRUE(r0.sample(5000, ra, &ba));
  ASSERT_TRUE(plain.sample(5000, rb, &bb));
  for (int i = 0; i < ba.size; ++i) ASSERT_EQ(ba.info[i].stream, bb.info[i].stream) << i;
  EXPECT_THROW(ReplayBuffer(kShape, rebalanced(16, 1.5, 3)), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(kShape, rebalanced(16, -0.1, 3)), std::invalid_argument);
  EXPECT_THROW(ReplayBuffer(kShape, rebalanced(16, 0.3, -1)), std::invalid_argument);
}

TEST(ReplayBuffer, evictingCrashRelatedTransitionsKeepsBothTreesConsistent) {
  // Generate: capacity 64; episodes of 5 to 9 steps from 3 interleaved streams, every third one
  // crashing, far past the capacity, then only safe episodes until every crash is evicted. After
  // each push: only live, sampleable transitions are drawn, with the right mark.
  ReplayBuffer r(kShape, rebalanced(64, 0.5, 3));
  std::deque<std::pair<uint64_t, int>> live;  // the last 64 transitions pushed (FIFO eviction)
  std::map<std::pair<uint64_t, int>, bool> crash;  // what should be crash-related
  std::set<std::pair<uint64_t, int>> ready;         // terminal or with its next frame pushed
  RandomStream rng(31);
  Batch b;
  uint64_t episode = 0;
  auto check = [&] {
    size_t want_crash = 0;
    std::set<std::pair<uint64_t, int>> alive(live.begin(), live.end());
    for (const auto& k : live) want_crash += crash[k];
    ASSERT_EQ(r.crash_related(), want_crash);
    ASSERT_EQ(r.size(), live.size());
    if (!r.sample(64, rng, &b)) return;
    for (const TransitionInfo& info : b.info) {
      const std::pair<uint64_t, int> key(info.stream, info.t);
      ASSERT_EQ(alive.count(key), 1u) << "a dead slot was sampled";
      ASSERT_EQ(ready.count(key), 1u) << "a transition without its next state was sampled";
      ASSERT_EQ(info.crash, crash[key]);
    }
  };
  auto run_episodes = [&](int n, bool crashes) {
    std::vector<int> len(3), t(3, 0);
    std::vector<uint64_t> id(3);
    for (int s = 0; s < 3; ++s) {
      len[s] = 5 + static_cast<int>(episode % 5);
      id[s] = ++episode;
    }
    for (int done = 0; done < n;) {
      for (int s = 0; s < 3; ++s) {
        const bool last = t[s] == len[s] - 1;
        const bool crashed = crashes && last && id[s] % 3 == 0;
        ASSERT_EQ(push(r, id[s], t[s], static_cast<int>(id[s] % 200), last, false, 1, 0.0f, crashed), PushResult::kStored);
        live.emplace_back(id[s], t[s]);
        if (t[s] > 0) ready.emplace(id[s], t[s] - 1);
        if (last) ready.emplace(id[s], t[s]);
        if (live.size() > 64) live.pop_front();
        if (crashed)
          for (int k = 0; k <= 3 && t[s] - k >= 0; ++k) crash[{id[s], t[s] - k}] = true;
        check();
        if (++t[s] == len[s]) {
          t[s] = 0;
          len[s] = 5 + static_cast<int>(episode % 5);
          id[s] = ++episode;
          ++done;
        }
      }
    }
  };
  run_episodes(120, true);
  EXPECT_GT(r.crash_related(), 0u);
  run_episodes(30, false);
  EXPECT_EQ(r.crash_related(), 0u);
  ASSERT_TRUE(r.sample(500, rng, &b));
  for (const TransitionInfo& info : b.info) EXPECT_FALSE(info.crash);
}
