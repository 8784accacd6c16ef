// Advantage actor-critic (A2C, the paper's Conv3D+A2C baseline) on the ConvNet3D trunk (or the
// 2D one) with a policy head (logits) and a value head: one Adam step per batch of fresh n-step
// samples (OnPolicyBuffer), each used once. libtorch stays behind a pimpl.
//
//   G = partial_return + discount * V(s_boot)   (V(s_boot) without gradient; discount 0: terminal)
//   A = G - V(s)                                (detached in the policy term)
//   loss = mean[-log pi(a|s) A] + value_coef mean[(G - V(s))^2] - entropy_coef mean[H(pi(.|s))]
#pragma once

#include "foresight/learner/a2c_config.hpp"
#include "foresight/learner/on_policy_buffer.hpp"
#include "foresight/learner/trainer.hpp"
#include "foresight/nets/network_shape.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace foresight::learner {

struct A2cUpdateStats {
  double loss = 0.0;
  double policy_loss = 0.0;  ///< mean -log pi(a|s) A
  double value_loss = 0.0;   ///< mean (G - V)^2
  double entropy = 0.0;      ///< mean H(pi) [nats]
  double grad_norm = 0.0;    ///< before clipping
  double mean_value = 0.0;   ///< mean V(s)
  double mean_return = 0.0;  ///< mean G
};

class A2cTrainer : public Trainer {
 public:
  /// `shape.head` must be Head::kActorCritic. Seeds libtorch's global generator with `seed` before
  /// initialising the network. Throws std::invalid_argument for another head, an invalid config,
  /// an unknown/unavailable device or an invalid shape.
  A2cTrainer(const nets::NetworkShape& shape, const A2cConfig& config, const std::string& device, uint64_t seed);
  ~A2cTrainer() override;
  A2cTrainer(A2cTrainer&&) noexcept;
  A2cTrainer& operator=(A2cTrainer&&) noexcept;

  /// One Adam step on the batch (formulas above, gradient norm clipped at max_grad_norm). Returns
  /// the loss. Throws NonFiniteLossError (nothing applied, skipped_updates() + 1) on a NaN/inf loss
  /// or gradient norm, std::invalid_argument when the batch does not match the network.
  double update(const A2cBatch& batch);
  const A2cUpdateStats& last_update() const;

  /// Policy logits (batch x actions) and values (batch) of the network, stacks as QPolicy takes them.
  void evaluate(const float* stacks, int batch, float* logits, float* values);

  std::vector<uint8_t> online_weights() const override;
  /// The same network (A2C has no frozen copy), version = updates().
  std::vector<uint8_t> target_weights() const override;
  /// Replaces the network's weights (the optimizer's moments are kept); throws std::runtime_error
  /// and changes nothing on a bad blob.
  void set_weights(const std::vector<uint8_t>& blob);

  int64_t updates() const override;
  int64_t skipped_updates() const override;
  int64_t parameter_count() const;
  const nets::NetworkShape& shape() const override;
  const A2cConfig& config() const;
  std::string device() const;

  /// vfn-<updates>.ckpt (the network as online and target blob, the Adam state) and its .json
  /// record ("model": "a2c", the a2c config and its hash, `metadata` under "metrics"); keeps the
  /// newest keep_checkpoints.
  std::string save_checkpoint(const std::string& dir, const nlohmann::json& metadata) override;
  /// Resumes network, Adam state and update count from the newest valid checkpoint in `dir`.
  /// Throws nets::CheckpointShapeMismatch for a checkpoint of another network.
  bool load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::learner
