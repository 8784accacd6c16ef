// QPolicy: what an actor runs with the weights the trainer publishes.
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/nets/weights.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>

using namespace foresight;
using namespace foresight::learner;
using namespace foresight::learner::testing;

namespace {

std::vector<float> q_of(nets::QPolicy& p, const std::vector<float>& stacks, int batch) {
  std::vector<float> q(static_cast<size_t>(batch) * p.shape().actions);
  p.q_values(stacks.data(), batch, q.data());
  return q;
}

}  // namespace

TEST(QPolicy, givesTheTrainersOnlineQValuesAfterLoadingItsWeights) {
  // Generate: a trainer a few updates in, and a policy on another initialisation.
  const nets::NetworkShape shape = nets::fast_network_shape();
  DqnTrainer trainer(shape, DqnConfig{}, "cpu", 3);
  const Batch batch = random_batch(shape, 8, 1);
  for (int i = 0; i < 2; ++i) trainer.update(batch);
  nets::QPolicy policy(shape, "cpu");
  EXPECT_EQ(policy.version(), -1);
  RandomStream rng(9);
  const std::vector<float> stacks = random_floats(static_cast<size_t>(3 * shape.stack_floats()), rng);
  std::vector<float> expected(3 * 5);
  trainer.q_values(stacks.data(), 3, expected.data());
  EXPECT_NE(q_of(policy, stacks, 3), expected);
  // Check
  policy.load_weights(trainer.online_weights());
  EXPECT_EQ(policy.version(), 2);
  EXPECT_EQ(q_of(policy, stacks, 3), expected);  // bit for bit: same network, same inputs
  EXPECT_EQ(policy.parameter_count(), 527525);
}

TEST(QPolicy, greedyIsTheArgmaxOfQValues) {
  const nets::NetworkShape shape = tiny_shape(3);
  nets::QPolicy policy(shape, "cpu");
  RandomStream rng(5);
  for (int i = 0; i < 10; ++i) {
    const std::vector<float> stack = random_floats(static_cast<size_t>(shape.stack_floats()), rng);
    const std::vector<float> q = q_of(policy, stack, 1);
    const int best = static_cast<int>(std::max_element(q.begin(), q.end()) - q.begin());
    EXPECT_EQ(policy.greedy(stack.data()), best);
  }
}

TEST(QPolicy, rejectsMalformedBlobsAndKeepsItsWeights) {
  // Generate
  const nets::NetworkShape shape = tiny_shape();
  DqnTrainer trainer(shape, DqnConfig{}, "cpu", 1);
  nets::QPolicy policy(shape, "cpu");
  const std::vector<uint8_t> good = trainer.online_weights();
  policy.load_weights(good);
  RandomStream rng(2);
  const std::vector<float> stacks = random_floats(static_cast<size_t>(4 * shape.stack_floats()), rng);
  const std::vector<float> before = q_of(policy, stacks, 4);

  std::vector<std::vector<uint8_t>> bad;
  bad.emplace_back();                                            // empty
  bad.emplace_back(good.begin(), good.begin() + good.size() / 2);  // truncated
  bad.push_back(good);
  bad.back()[good.size() / 3] ^= 0x01;  // one flipped bit
  bad.push_back(DqnTrainer(tiny_shape(4), DqnConfig{}, "cpu", 1).online_weights());  // other shape
  {  // well-formed, right shapes, but a NaN in the last parameter
    const nets::WeightsView v = nets::parse_weights(good);
    nets::WeightsWriter w(99, static_cast<uint32_t>(v.parameters.size()));
    for (const auto& p : v.parameters) {
      std::vector<float> data(static_cast<size_t>(p.numel));
      std::memcpy(data.data(), p.data, data.size() * sizeof(float));
      if (&p == &v.parameters.back()) data[0] = std::numeric_limits<float>::quiet_NaN();
      w.add(p.name, p.shape, data.data());
    }
    bad.push_back(w.finish());
  }
  // Check
  for (size_t i = 0; i < bad.size(); ++i) {
    EXPECT_THROW(policy.load_weights(bad[i]), std::runtime_error) << "blob " << i;
    EXPECT_EQ(q_of(policy, stacks, 4), before) << "blob " << i;
    EXPECT_EQ(policy.version(), 0);
  }
}

TEST(QPolicy, deviceSelection) {
  EXPECT_TRUE(nets::default_device() == "cpu" || nets::default_device() == "cuda");
  EXPECT_THROW(nets::QPolicy(tiny_shape(), "tpu-of-dreams"), std::invalid_argument);
  EXPECT_THROW(nets::QPolicy(tiny_shape(), ""), std::invalid_argument);
  if (nets::default_device() == "cpu") {
    EXPECT_THROW(nets::QPolicy(tiny_shape(), "cuda"), std::invalid_argument);
  } else {
    nets::QPolicy gpu(tiny_shape(), "cuda");
    nets::QPolicy cpu(tiny_shape(), "cpu");
    cpu.load_weights(DqnTrainer(tiny_shape(), DqnConfig{}, "cpu", 1).online_weights());
    gpu.load_weights(DqnTrainer(tiny_shape(), DqnConfig{}, "cpu", 1).online_weights());
    RandomStream rng(1);
    const auto s = random_floats(static_cast<size_t>(tiny_shape().stack_floats()), rng);
    const auto a = q_of(cpu, s, 1), b = q_of(gpu, s, 1);
    for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-4);
  }
  EXPECT_THROW(nets::QPolicy(nets::NetworkShape{1, 0, 8, 8, 5}, "cpu"), std::invalid_argument);
  nets::QPolicy p(tiny_shape(), "cpu");
  float q[5];
  EXPECT_THROW(p.q_values(nullptr, 1, q), std::invalid_argument);
}
