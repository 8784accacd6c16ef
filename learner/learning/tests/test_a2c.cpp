// The A2C baseline (Conv3D+A2C) and the Conv2D+DQN network: the loss and the n-step returns on
// hand-computed cases, the on-policy buffer's refusal of stale data, the trainer's update,
// checkpoint and NaN guard, the conv2d plan, and QPolicy's refusal of another network's blob.
#include "a2c_loss.hpp"
#include "foresight/learner/a2c_trainer.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/on_policy_buffer.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/q_policy.hpp"
#include "learner_test_util.hpp"
#include "foresight/nets/vfn.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace foresight;
using namespace foresight::learner;
using namespace foresight::learner::testing;

namespace {

nets::NetworkShape actor_critic(int frames = 2) {
  nets::NetworkShape s = tiny_shape(frames);
  s.head = nets::Head::kActorCritic;
  return s;
}

/// A frame of 64 bytes all equal to `q` (decoded: q / 255 with value_max 1).
std::vector<uint8_t> frame_of(int q) { return std::vector<uint8_t>(64, static_cast<uint8_t>(q)); }

A2cConfig config(int n, double gamma, int lag = 2) {
  A2cConfig c;
  c.n_steps = n;
  c.gamma = gamma;
  c.max_policy_lag = lag;
  return c;
}

/// The constant value of frame k of row b of a stack vector (every pixel of a frame is equal).
float frame_value(const std::vector<float>& stacks, const nets::NetworkShape& s, int b, int k) {
  return stacks[static_cast<size_t>(b * s.stack_floats() + k * s.frame_floats())];
}

}  // namespace

TEST(A2cLoss, matchesAHandComputedCase) {
  // Row 0: uniform policy, V 1, G 3, action 2: log pi = -ln 5, A = 2, H = ln 5.
  // Row 1: logits (ln 4, 0, 0, 0, 0): pi = (1/2, 1/8 x 4), action 0, V 0.5, G 0: A = -0.5,
  //        log pi(a) = -ln 2, H = (1/2) ln 2 + 4 (1/8) ln 8 = 2 ln 2.
  const torch::Tensor logits = torch::tensor({0.0f, 0.0f, 0.0f, 0.0f, 0.0f, std::log(4.0f), 0.0f, 0.0f, 0.0f, 0.0f})
                                   .reshape({2, 5});
  const torch::Tensor values = torch::tensor({1.0f, 0.5f});
  const torch::Tensor actions = torch::tensor({int64_t{2}, int64_t{0}});
  const torch::Tensor returns = torch::tensor({3.0f, 0.0f});
  const A2cLossTerms t = a2c_loss(logits, values, actions, returns, 0.5, 0.01);
  const double ln2 = std::log(2.0), ln5 = std::log(5.0);
  const double policy = (ln5 * 2.0 + (-ln2 * 0.5)) / 2.0;  // mean of -log pi(a) A: 2 ln 5 and -(ln 2)/2
  const double value = (4.0 + 0.25) / 2.0;
  const double entropy = (ln5 + 2.0 * ln2) / 2.0;
  EXPECT_NEAR(t.policy.item<double>(), policy, 1e-6);
  EXPECT_NEAR(t.value.item<double>(), value, 1e-6);
  EXPECT_NEAR(t.entropy.item<double>(), entropy, 1e-6);
  EXPECT_NEAR(t.total.item<double>(), policy + 0.5 * value - 0.01 * entropy, 1e-6);
}

TEST(A2cLoss, theAdvantageIsDetachedInThePolicyTerm) {
  // d(policy term)/dV must be 0: only the value term moves V.
  torch::Tensor values = torch::tensor({1.0f}).set_requires_grad(true);
  const torch::Tensor logits = torch::zeros({1, 5});
  const A2cLossTerms t = a2c_loss(logits, values, torch::tensor({int64_t{0}}), torch::tensor({3.0f}), 0.0, 0.0);
  t.total.backward();
  EXPECT_EQ(values.grad().item<float>(), 0.0f);
}

TEST(OnPolicyBuffer, nStepReturnsBootstrapAndEndAtTheTerminal) {
  // Stream of 7 steps, rewards r_t = t + 1, n = 3, gamma 0.5, done at t = 6; frames t*10.
  const nets::NetworkShape s = actor_critic(2);
  OnPolicyBuffer buf(s, config(3, 0.5), 1.0);
  for (int t = 0; t < 7; ++t) {
    const auto f = frame_of(t * 10);
    ASSERT_EQ(buf.push(42, t, f.data(), f.size(), t % 5, static_cast<float>(t + 1), t == 6, false, 0),
              PushResult::kStored);
    // t >= 3: step t-3 completes (n successors); the terminal completes the rest at once
    EXPECT_EQ(buf.ready(), t == 6 ? 7u : static_cast<size_t>(std::max(0, t - 2)));
  }
  A2cBatch b;
  ASSERT_TRUE(buf.take(7, 0, &b));
  EXPECT_EQ(b.size, 7);
  // t = 0: 1 + 0.5*2 + 0.25*3 = 2.75, bootstrap s_3 (frames 2 and 3), discount 0.125
  // t = 1: 2 + 1.5 + 1 = 4.5; t = 2: 3 + 2 + 1.25 = 6.25 (bootstrap s_4, s_5)
  // t = 3: 4 + 0.5*5 + 0.25*6 = 8, bootstrap s_6 (the terminal step: it has a state), discount 0.125
  // t = 4: 5 + 0.5*6 + 0.25*7 = 9.75, terminal; t = 5: 6 + 3.5 = 9.5; t = 6: 7
  const float want[7] = {2.75f, 4.5f, 6.25f, 8.0f, 9.75f, 9.5f, 7.0f};
  const float disc[7] = {0.125f, 0.125f, 0.125f, 0.125f, 0.0f, 0.0f, 0.0f};
  for (int i = 0; i < 7; ++i) {
    EXPECT_FLOAT_EQ(b.partial_returns[i], want[i]) << "t=" << i;
    EXPECT_FLOAT_EQ(b.bootstrap_discounts[i], disc[i]) << "t=" << i;
    EXPECT_EQ(b.actions[i], i % 5);
    // s_t = frames (t-1, t), the first repeated at the episode start
    EXPECT_NEAR(frame_value(b.states, s, i, 0), std::max(i - 1, 0) * 10 / 255.0, 1e-6);
    EXPECT_NEAR(frame_value(b.states, s, i, 1), i * 10 / 255.0, 1e-6);
    if (disc[i] > 0) {
      EXPECT_NEAR(frame_value(b.bootstrap_states, s, i, 0), (i + 2) * 10 / 255.0, 1e-6);
      EXPECT_NEAR(frame_value(b.bootstrap_states, s, i, 1), (i + 3) * 10 / 255.0, 1e-6);
    } else {
      EXPECT_EQ(frame_value(b.bootstrap_states, s, i, 1), 0.0f);
    }
  }
  EXPECT_EQ(buf.stats().streams, 0u);  // the terminal closed the stream
  EXPECT_EQ(buf.stats().used, 7u);
  EXPECT_FALSE(buf.take(1, 0, &b));  // each sample is used once
}

TEST(OnPolicyBuffer, aGapEndsTheWaitingStepsAtTheLastOneAndAMaskedStepIsTerminal) {
  const nets::NetworkShape s = actor_critic(2);
  OnPolicyBuffer buf(s, config(5, 1.0), 1.0);
  for (int t : {0, 1, 2}) {
    const auto f = frame_of(t);
    buf.push(7, t, f.data(), f.size(), 1, 1.0f, false, false, 3);
  }
  const auto masked = frame_of(100);
  ASSERT_EQ(buf.push(7, 3, masked.data(), masked.size(), 4, -5.0f, false, true, 3), PushResult::kStored);
  const auto f5 = frame_of(5);
  buf.push(7, 5, f5.data(), f5.size(), 1, 1.0f, false, false, 3);  // t = 3, 4 lost
  // the masked sample, then t = 0 (2 steps, bootstrap s_2) and t = 1 (1 step); t = 2 dropped
  A2cBatch b;
  ASSERT_TRUE(buf.take(3, 3, &b));
  EXPECT_FLOAT_EQ(b.partial_returns[0], -5.0f);
  EXPECT_EQ(b.bootstrap_discounts[0], 0.0f);
  EXPECT_EQ(b.actions[0], 4);
  EXPECT_NEAR(frame_value(b.states, s, 0, 0), 2 / 255.0, 1e-6);  // its history: s_2
  EXPECT_FLOAT_EQ(b.partial_returns[1], 2.0f);
  EXPECT_FLOAT_EQ(b.bootstrap_discounts[1], 1.0f);
  EXPECT_NEAR(frame_value(b.bootstrap_states, s, 1, 1), 2 / 255.0, 1e-6);
  EXPECT_FLOAT_EQ(b.partial_returns[2], 1.0f);
  EXPECT_EQ(buf.stats().incomplete_dropped, 1u);
  const auto f4 = frame_of(4);
  EXPECT_EQ(buf.push(7, 4, f4.data(), f4.size(), 1, 1.0f, false, false, 3), PushResult::kBadStep);  // behind
  EXPECT_EQ(buf.push(7, 6, f4.data(), 3, 1, 1.0f, false, false, 3), PushResult::kBadFrameSize);
  EXPECT_EQ(buf.push(7, 6, f4.data(), f4.size(), 5, 1.0f, false, false, 3), PushResult::kBadAction);
  EXPECT_EQ(buf.push(7, 6, f4.data(), f4.size(), 1, std::numeric_limits<float>::quiet_NaN(), false, false, 3),
            PushResult::kNonFinite);
}

TEST(OnPolicyBuffer, refusesDataOlderThanTheAllowedPolicyLagAndCountsIt) {
  // One-step terminal samples (done at once) of versions -1 (no weights yet), 0..6 and 9 (ahead).
  const nets::NetworkShape s = actor_critic(2);
  OnPolicyBuffer buf(s, config(1, 0.9, /*lag=*/2), 1.0);
  const auto f = frame_of(1);
  uint64_t stream = 0;
  for (int64_t v : {int64_t{-1}, int64_t{0}, int64_t{1}, int64_t{2}, int64_t{3}, int64_t{4}, int64_t{5},
                    int64_t{6}, int64_t{9}})
    buf.push(stream++, 0, f.data(), f.size(), 0, static_cast<float>(v), true, false, v);
  EXPECT_EQ(buf.ready(), 9u);
  A2cBatch b;
  // learner at version 6, lag 2: only 4, 5, 6 are fresh; 4 are not enough for a batch of 4
  EXPECT_FALSE(buf.take(4, 6, &b));
  EXPECT_EQ(buf.stats().stale_dropped, 6u);  // -1, 0, 1, 2, 3 and 9
  ASSERT_TRUE(buf.take(3, 6, &b));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(b.policy_versions[i], 4 + i);
  EXPECT_EQ(buf.stats().used, 3u);
  EXPECT_EQ(buf.stats().ready, 0u);
}

TEST(OnPolicyBuffer, holdsAtMostBufferCapacitySamples) {
  const nets::NetworkShape s = actor_critic(2);
  A2cConfig c = config(1, 0.9);
  c.buffer_capacity = 4;
  OnPolicyBuffer buf(s, c, 1.0);
  const auto f = frame_of(1);
  for (uint64_t k = 0; k < 10; ++k) buf.push(k, 0, f.data(), f.size(), 0, static_cast<float>(k), true, false, 0);
  EXPECT_EQ(buf.ready(), 4u);
  EXPECT_EQ(buf.stats().overflow_dropped, 6u);
  A2cBatch b;
  ASSERT_TRUE(buf.take(4, 0, &b));
  EXPECT_FLOAT_EQ(b.partial_returns[0], 6.0f);  // the oldest went first
}

TEST(A2cTrainer, updateAppliesTheLossOfItsOwnOutputsWithTheNStepTarget) {
  const nets::NetworkShape s = actor_critic(2);
  A2cConfig c = config(3, 0.9);
  c.max_grad_norm = 0;  // no clipping: the loss is what it is
  A2cTrainer trainer(s, c, "cpu", 5);
  // a batch: random stacks, two bootstrapped rows and one terminal
  const Batch r = random_batch(s, 3, 11);
  A2cBatch b;
  b.shape = s;
  b.size = 3;
  b.states = r.states;
  b.bootstrap_states = r.next_states;
  std::fill(b.bootstrap_states.begin() + 2 * s.stack_floats(), b.bootstrap_states.end(), 0.0f);
  b.actions = {0, 3, 4};
  b.partial_returns = {1.0f, -0.5f, 2.0f};
  b.bootstrap_discounts = {0.729f, 0.81f, 0.0f};
  std::vector<float> logits(15), values(3), boot_logits(15), boot_values(3);
  trainer.evaluate(b.states.data(), 3, logits.data(), values.data());
  trainer.evaluate(b.bootstrap_states.data(), 3, boot_logits.data(), boot_values.data());
  double expected = 0;
  for (int i = 0; i < 3; ++i) {
    const double g = b.partial_returns[i] + b.bootstrap_discounts[i] * boot_values[i];
    double z = 0;
    for (int a = 0; a < 5; ++a) z += std::exp(logits[i * 5 + a]);
    double h = 0;
    for (int a = 0; a < 5; ++a) {
      const double p = std::exp(logits[i * 5 + a]) / z;
      h -= p * std::log(p);
    }
    const double log_pi = logits[i * 5 + b.actions[i]] - std::log(z);
    expected += (-log_pi * (g - values[i]) + c.value_coef * (g - values[i]) * (g - values[i]) - c.entropy_coef * h) / 3;
  }
  const std::vector<uint8_t> before = trainer.online_weights();
  EXPECT_NEAR(trainer.update(b), expected, 1e-4);
  EXPECT_EQ(trainer.updates(), 1);
  EXPECT_NE(trainer.online_weights(), before);
  EXPECT_EQ(trainer.target_weights(), trainer.online_weights());  // no frozen copy
  EXPECT_GT(trainer.last_update().entropy, 0.0);
}

TEST(A2cTrainer, refusesANonFiniteLossWithoutApplyingIt) {
  const nets::NetworkShape s = actor_critic(2);
  A2cTrainer trainer(s, A2cConfig{}, "cpu", 1);
  const Batch r = random_batch(s, 2, 3);
  A2cBatch b{s, 2, r.states, r.next_states, {0, 1}, {1.0f, std::numeric_limits<float>::quiet_NaN()}, {0.5f, 0.5f}, {}};
  const std::vector<uint8_t> before = trainer.online_weights();
  EXPECT_THROW(trainer.update(b), NonFiniteLossError);
  EXPECT_EQ(trainer.updates(), 0);
  EXPECT_EQ(trainer.skipped_updates(), 1);
  EXPECT_EQ(trainer.online_weights(), before);
  b.actions = {0, 5};
  EXPECT_THROW(trainer.update(b), std::invalid_argument);
  EXPECT_THROW(A2cTrainer(tiny_shape(2), A2cConfig{}, "cpu", 1), std::invalid_argument);  // a Q network
  EXPECT_THROW(DqnTrainer(s, DqnConfig{}, "cpu", 1), std::invalid_argument);              // and the reverse
}

TEST(A2cTrainer, checkpointResumesNetworkOptimizerAndUpdatesAndEvaluatorsReadIt) {
  const nets::NetworkShape s = actor_critic(2);
  TempDir dir("a2c_ckpt");
  A2cTrainer a(s, A2cConfig{}, "cpu", 1);
  const Batch r = random_batch(s, 4, 2);
  A2cBatch b{s, 4, r.states, r.next_states, {0, 1, 2, 3}, {1, 0, -1, 2}, {0.5f, 0.5f, 0, 0.9f}, {}};
  for (int i = 0; i < 3; ++i) a.update(b);
  const std::string path = a.save_checkpoint(dir.str(), nlohmann::json{{"approach", "conv3d-a2c"}});
  A2cTrainer resumed(s, A2cConfig{}, "cpu", 99);
  nlohmann::json meta;
  ASSERT_TRUE(resumed.load_latest_checkpoint(dir.str(), &meta));
  EXPECT_EQ(resumed.updates(), 3);
  EXPECT_EQ(meta["model"], "a2c");
  EXPECT_EQ(meta["shape"]["network"], "conv3d-actor-critic");
  EXPECT_EQ(resumed.online_weights(), a.online_weights());
  // the same Adam moments: the next step is the same
  EXPECT_FLOAT_EQ(static_cast<float>(resumed.update(b)), static_cast<float>(a.update(b)));
  EXPECT_EQ(resumed.online_weights(), a.online_weights());
  // an evaluator takes the weights; a Q network's shape is another network's checkpoint
  std::vector<uint8_t> w;
  ASSERT_TRUE(nets::load_checkpoint_weights(dir.str(), -1, s, &w, nullptr));
  nets::QPolicy policy(s, "cpu");
  policy.load_weights(w);
  EXPECT_EQ(policy.version(), 3);
  EXPECT_THROW(nets::load_checkpoint_weights(dir.str(), -1, tiny_shape(2), &w, nullptr), nets::CheckpointShapeMismatch);
  (void)path;
}

TEST(Conv2dPlan, fastShapeFollowsTheAtariKernelsAndClampsTheThirdLayer) {
  nets::NetworkShape s = nets::fast_network_shape();
  s.frames = 1;
  s.trunk = nets::Trunk::kConv2d;
  const nets::VfnPlan plan = nets::plan_vfn(s);
  // 32x128: k8 s4 -> 7x31; k4 s2 -> 2x14; k3 does not fit 2 rows: k(2,3) s1 -> 1x12; 64*12 = 768
  EXPECT_EQ(plan.conv[0].out_size, (std::array<int, 3>{1, 7, 31}));
  EXPECT_EQ(plan.conv[1].out_size, (std::array<int, 3>{1, 2, 14}));
  EXPECT_EQ(plan.conv[2].kernel, (std::array<int, 3>{1, 2, 3}));
  EXPECT_TRUE(plan.conv[2].clamped);
  EXPECT_FALSE(plan.conv[1].clamped);
  EXPECT_EQ(plan.flat_features, 768);
  // 32*4*64+32 + 64*32*16+64 + 64*64*6+64 + 768*512+512 + 512*5+5
  EXPECT_EQ(plan.parameters, 8224 + 32832 + 24640 + 393728 + 2565);
  EXPECT_EQ(nets::describe(plan),
            "2d: conv1 4->32 k(8,8) s(4,4) out(7,31); conv2 32->64 k(4,4) s(2,2) out(2,14); conv3 64->64 k(2,3) "
            "s(1,1) out(1,12) clamped; fc 768->512; fc 512->5; 461989 parameters");
  nets::Vfn net = nets::make_vfn(s);
  const torch::Tensor out = net->forward(torch::rand({2, 4, 1, 32, 128}));
  EXPECT_EQ(out.sizes().vec(), (std::vector<int64_t>{2, 5}));
  int64_t n = 0;
  for (const auto& p : net->named_parameters()) {
    n += p.value().numel();
    if (p.key() == "conv2d_1.weight") {
      EXPECT_EQ(p.value().dim(), 4);  // a real Conv2d
    }
  }
  EXPECT_EQ(n, plan.parameters);
  s.frames = 3;
  EXPECT_THROW(nets::plan_vfn(s), std::invalid_argument);  // the current frame only
  s.frames = 1;
  s.head = nets::Head::kActorCritic;
  EXPECT_EQ(nets::plan_vfn(s).parameters, plan.parameters + 513);  // the value head
}

TEST(QPolicy, rejectsABlobOfAnotherNetworkKindAndRunsItsOwn) {
  nets::NetworkShape conv3d = nets::fast_network_shape();
  conv3d.frames = 1;  // the same input for all three
  nets::NetworkShape conv2d = conv3d;
  conv2d.trunk = nets::Trunk::kConv2d;
  nets::NetworkShape ac = conv3d;
  ac.head = nets::Head::kActorCritic;
  const std::vector<uint8_t> w3 = DqnTrainer(conv3d, DqnConfig{}, "cpu", 1).online_weights();
  const std::vector<uint8_t> w2 = DqnTrainer(conv2d, DqnConfig{}, "cpu", 1).online_weights();
  A2cTrainer a2c(ac, A2cConfig{}, "cpu", 1);
  const std::vector<uint8_t> wa = a2c.online_weights();
  nets::QPolicy p3(conv3d, "cpu"), p2(conv2d, "cpu"), pa(ac, "cpu");
  for (auto* blob : {&w2, &wa}) EXPECT_THROW(p3.load_weights(*blob), std::runtime_error);
  for (auto* blob : {&w3, &wa}) EXPECT_THROW(p2.load_weights(*blob), std::runtime_error);
  for (auto* blob : {&w3, &w2}) EXPECT_THROW(pa.load_weights(*blob), std::runtime_error);
  EXPECT_EQ(p3.version(), -1);
  try {
    p2.load_weights(w3);
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("conv2d_1.weight"), std::string::npos) << e.what();
  }
  p2.load_weights(w2);
  pa.load_weights(wa);
  // the actor-critic policy gives the trainer's logits
  RandomStream rng(3);
  const std::vector<float> stacks = random_floats(static_cast<size_t>(2 * ac.stack_floats()), rng);
  std::vector<float> q(10), logits(10), values(2);
  pa.q_values(stacks.data(), 2, q.data());
  a2c.evaluate(stacks.data(), 2, logits.data(), values.data());
  EXPECT_EQ(q, logits);
}
