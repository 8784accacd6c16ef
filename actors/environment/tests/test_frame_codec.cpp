// The one frame code: exact round trip of codes, the error bound inside the
// range, clipping counted, and summed VelocityMap layers (values above 1) kept
// whole from actor to replay.
#include "foresight/common/frame_codec.hpp"
#include "foresight/env/env.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using foresight::FrameCodec;

TEST(FrameCodec, roundTripsEveryCodeAndBoundsTheError) {
  const FrameCodec c(4.0);
  for (int q = 0; q < 256; ++q) {
    uint8_t out;
    const float v = c.decode(static_cast<uint8_t>(q));
    EXPECT_EQ(c.encode(&v, 1, &out), 0u);
    EXPECT_EQ(out, q);
  }
  std::vector<float> v(1001);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = 4.0f * static_cast<float>(i) / 1000.0f;
  std::vector<uint8_t> q(v.size());
  EXPECT_EQ(c.encode(v.data(), v.size(), q.data()), 0u);
  std::vector<float> back(v.size());
  c.decode(q.data(), q.size(), back.data());
  for (size_t i = 0; i < v.size(); ++i)
    EXPECT_LE(std::fabs(back[i] - v[i]), 4.0 / 510 + 1e-6) << i;
}

TEST(FrameCodec, clipsAndCountsValuesOutsideTheRange) {
  const FrameCodec c(1.0);
  const float v[5] = {-0.5f, 1.5f, NAN, 0.5f, 1.0f};
  uint8_t q[5];
  EXPECT_EQ(c.encode(v, 5, q), 3u);
  EXPECT_EQ(q[0], 0);
  EXPECT_EQ(q[1], 255);
  EXPECT_EQ(q[2], 0);
  EXPECT_EQ(q[3], 128);
  EXPECT_EQ(q[4], 255);
  EXPECT_THROW(FrameCodec{0.0}, std::invalid_argument);
  EXPECT_THROW(FrameCodec{static_cast<double>(INFINITY)},
               std::invalid_argument);
}

TEST(FrameCodec, summedLayersKeepValuesAboveOne) {
  // Generate: a highway whose VM sums the layers; vehicles changing lanes are
  // drawn over the lane markings (1 + their speed value)
  const nlohmann::json root = {
      {"observation", {{"preset", "fast"}, {"layers", "summed"}}}};
  const auto ec = foresight::env::read_env_config(
      root, "test.json", foresight::sim::ScenarioKind::kHighway);
  foresight::env::MultiAgentEnv env(ec);
  env.reset(3);
  const FrameCodec codec(ec.observation.frame_value_max());
  ASSERT_EQ(codec.value_max(), 4.0);
  const size_t n = ec.observation.frame_floats();
  size_t above_one = 0;
  std::vector<foresight::sim::MetaAction> left(
      env.agent_count(), foresight::sim::MetaAction::kLaneLeft);
  for (int step = 0; step < 6 && !env.episode_done(); ++step) {
    env.step(left.data());
    for (int k = 0; k < env.agent_count(); ++k) {
      const float *f = env.vm_frame(k, 0);
      std::vector<uint8_t> q(n);
      // Check: nothing clipped, every value back within the code's resolution
      EXPECT_EQ(codec.encode(f, n, q.data()), 0u);
      for (size_t i = 0; i < n; ++i) {
        above_one += f[i] > 1.0f;
        EXPECT_NEAR(codec.decode(q[i]), f[i], 4.0 / 510 + 1e-6);
      }
    }
  }
  EXPECT_GT(above_one, 0u)
      << "the scene should have vehicles drawn over lane markings";
}
