// Double DQN: learning a tiny MDP end to end through the replay buffer, the target network's
// schedule, non-finite losses, the config reader.
#include "foresight/common/config.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <numeric>

using namespace foresight;
using namespace foresight::learner;
using namespace foresight::learner::testing;

namespace {

/// Two-state chain. In state 0 action 1 moves to state 1 (reward 0); in state 1 action 3 ends
/// the episode (reward +1); every other action stays put with reward -1. With gamma 0.95:
/// Q(0,1) = 0.95, Q(0,other) = -0.0975, Q(1,3) = 1, Q(1,other) = -0.05.
struct ChainMdp {
  static constexpr float kFrameValue[2] = {0.2f, 0.8f};
  nets::NetworkShape shape = tiny_shape(2);

  std::vector<float> frame(int state) const { return std::vector<float>(shape.frame_floats(), kFrameValue[state]); }
  std::vector<float> stack(int previous, int state) const {
    std::vector<float> s = frame(previous);
    const std::vector<float> f = frame(state);
    s.insert(s.end(), f.begin(), f.end());
    return s;
  }

  /// Random-policy episodes of at most 12 steps pushed into `replay`.
  void fill(ReplayBuffer& replay, int episodes, RandomStream& rng) const {
    for (int e = 0; e < episodes; ++e) {
      int state = 0;
      for (int t = 0; t < 12; ++t) {
        const int action = rng.integer(5);
        float reward = -1.0f;
        bool done = false;
        int next = state;
        if (state == 0 && action == 1) {
          reward = 0.0f;
          next = 1;
        } else if (state == 1 && action == 3) {
          reward = 1.0f;
          done = true;
        }
        replay.push(static_cast<uint64_t>(e), t, frame(state).data(), action, reward, done, false);
        if (done) break;
        state = next;
      }
    }
  }
};

DqnConfig chain_config() {
  DqnConfig c;
  c.learning_rate = 1e-3;
  c.batch_size = 32;
  c.target_update = 50;
  return c;
}

std::vector<float> q_of(DqnTrainer& trainer, const std::vector<float>& stack) {
  std::vector<float> q(5);
  trainer.q_values(stack.data(), 1, q.data());
  return q;
}

}  // namespace

TEST(DqnTrainer, learnsTheOptimalActionsOfATwoStateChain) {
  // Generate
  const ChainMdp mdp;
  ReplayBuffer replay(mdp.shape, ReplayConfig{4000, 1.0});
  RandomStream rng(11);
  mdp.fill(replay, 300, rng);
  ASSERT_GT(replay.sampleable(), 1000u);
  DqnTrainer trainer(mdp.shape, chain_config(), "cpu", 5);
  std::vector<double> losses;
  Batch batch;
  for (int i = 0; i < 500; ++i) {
    ASSERT_TRUE(replay.sample(trainer.config().batch_size, rng, &batch));
    losses.push_back(trainer.update(batch));
  }
  // Check: the loss falls, and the greedy actions are the optimal ones.
  const double first = std::accumulate(losses.begin(), losses.begin() + 20, 0.0) / 20;
  const double last = std::accumulate(losses.end() - 50, losses.end(), 0.0) / 50;
  EXPECT_LT(last, 0.3 * first) << "first " << first << " last " << last;
  EXPECT_EQ(trainer.updates(), 500);
  nets::QPolicy policy(mdp.shape, "cpu");
  policy.load_weights(trainer.online_weights());
  EXPECT_EQ(policy.greedy(mdp.stack(0, 0).data()), 1);
  EXPECT_EQ(policy.greedy(mdp.stack(0, 1).data()), 3);
  EXPECT_EQ(policy.greedy(mdp.stack(1, 1).data()), 3);
  // The Q-values themselves reach the analytic ones (seeds 1-8 all land within 0.01).
  const std::vector<float> q1 = q_of(trainer, mdp.stack(1, 1));
  EXPECT_NEAR(q1[3], 1.0, 0.05);
  EXPECT_NEAR(q1[0], -0.05, 0.05);
  const std::vector<float> q0 = q_of(trainer, mdp.stack(0, 0));
  EXPECT_NEAR(q0[1], 0.95, 0.05);
  EXPECT_NEAR(q0[4], -0.0975, 0.05);
}

TEST(DqnTrainer, targetNetworkChangesOnlyEveryTargetUpdateUpdates) {
  // Generate
  DqnConfig config;
  config.target_update = 5;
  DqnTrainer trainer(tiny_shape(), config, "cpu", 1);
  const Batch batch = random_batch(tiny_shape(), 16, 2);
  const std::vector<uint8_t> initial = trainer.target_weights();
  EXPECT_EQ(initial, trainer.online_weights());  // w- = w+ at the start
  // Check
  std::vector<uint8_t> held = initial;
  for (int i = 1; i <= 12; ++i) {
    trainer.update(batch);
    if (i % 5 == 0) {
      EXPECT_NE(trainer.target_weights(), held) << i;
      EXPECT_EQ(trainer.target_weights(), trainer.online_weights()) << i;  // hard copy, same version
      held = trainer.target_weights();
    } else {
      EXPECT_EQ(trainer.target_weights(), held) << i;
      EXPECT_NE(trainer.online_weights(), held) << i;
    }
  }
}

TEST(DqnTrainer, refusesANonFiniteLossWithoutApplyingIt) {
  DqnTrainer trainer(tiny_shape(), DqnConfig{}, "cpu", 1);
  Batch batch = random_batch(tiny_shape(), 8, 3);
  trainer.update(batch);
  const std::vector<uint8_t> before = trainer.online_weights();
  batch.rewards[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(trainer.update(batch), NonFiniteLossError);
  EXPECT_EQ(trainer.online_weights(), before);
  EXPECT_EQ(trainer.updates(), 1);
  EXPECT_EQ(trainer.skipped_updates(), 1);
  batch.rewards[2] = 0.0f;
  EXPECT_NO_THROW(trainer.update(batch));
  EXPECT_EQ(trainer.updates(), 2);
}

TEST(DqnTrainer, rejectsBatchesOfAnotherShape) {
  DqnTrainer trainer(tiny_shape(2), DqnConfig{}, "cpu", 1);
  EXPECT_THROW(trainer.update(random_batch(tiny_shape(3), 4, 1)), std::invalid_argument);
  Batch batch = random_batch(tiny_shape(2), 4, 1);
  batch.actions[0] = 5;
  EXPECT_THROW(trainer.update(batch), std::invalid_argument);
  batch = random_batch(tiny_shape(2), 4, 1);
  batch.rewards.pop_back();
  EXPECT_THROW(trainer.update(batch), std::invalid_argument);
  EXPECT_EQ(trainer.updates(), 0);
  EXPECT_THROW(DqnTrainer(tiny_shape(), DqnConfig{}, "nonsense", 1), std::invalid_argument);
}

TEST(DqnTrainer, mseLossAndVanillaDqnTargetsRun) {
  DqnConfig config;
  config.loss = DqnLoss::kMse;
  config.double_dqn = false;
  config.grad_clip_norm = 0.0;
  DqnTrainer trainer(tiny_shape(), config, "cpu", 1);
  const Batch batch = random_batch(tiny_shape(), 8, 4);
  const double l0 = trainer.update(batch);
  for (int i = 0; i < 30; ++i) trainer.update(batch);
  EXPECT_LT(trainer.last_update().loss, l0);
  EXPECT_GT(trainer.last_update().grad_norm, 0.0);
}

TEST(DqnTrainer, sameSeedSameWeights) {
  DqnTrainer a(tiny_shape(), DqnConfig{}, "cpu", 77), b(tiny_shape(), DqnConfig{}, "cpu", 77),
      c(tiny_shape(), DqnConfig{}, "cpu", 78);
  EXPECT_EQ(a.online_weights(), b.online_weights());
  EXPECT_NE(a.online_weights(), c.online_weights());
}

TEST(DqnConfig, readsValidatedKeysWithPaperDefaults) {
  // Defaults
  const nlohmann::json empty = nlohmann::json::object();
  const DqnConfig d = read_dqn_config(ConfigSection(&empty, "test.json", "dqn"));
  EXPECT_DOUBLE_EQ(d.learning_rate, 5e-4);
  EXPECT_EQ(d.batch_size, 64);
  EXPECT_DOUBLE_EQ(d.gamma, 0.95);
  EXPECT_EQ(d.target_update, 300);
  EXPECT_EQ(d.loss, DqnLoss::kMse);  // the paper's Eq. 1 (the ablation in docs/learner.md)
  EXPECT_DOUBLE_EQ(d.grad_clip_norm, 10.0);
  EXPECT_TRUE(d.double_dqn);
  // Overrides
  const nlohmann::json j = {{"learning_rate", 1e-3}, {"loss", "mse"}, {"target_update", 10}, {"double_dqn", false}};
  const DqnConfig c = read_dqn_config(ConfigSection(&j, "test.json", "dqn"));
  EXPECT_DOUBLE_EQ(c.learning_rate, 1e-3);
  EXPECT_EQ(c.loss, DqnLoss::kMse);
  EXPECT_EQ(c.target_update, 10);
  EXPECT_FALSE(c.double_dqn);
  EXPECT_NE(config_hash(c, tiny_shape()), config_hash(d, tiny_shape()));
  EXPECT_NE(config_hash(d, tiny_shape(2)), config_hash(d, tiny_shape(3)));
  // Errors: typo, out of range, wrong type
  const nlohmann::json typo = {{"learning_rat", 1e-3}};
  EXPECT_THROW(read_dqn_config(ConfigSection(&typo, "test.json", "dqn")), ConfigError);
  const nlohmann::json range = {{"gamma", 1.5}};
  EXPECT_THROW(read_dqn_config(ConfigSection(&range, "test.json", "dqn")), ConfigError);
  const nlohmann::json type = {{"loss", "l1"}};
  EXPECT_THROW(read_dqn_config(ConfigSection(&type, "test.json", "dqn")), ConfigError);
}
