// The double-DQN training parameters (the fleet config's "learner.dqn" section). Torch-free, so
// that the fleet config reader (learner/fleet) can validate them without linking the trainer.
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/nets/network_shape.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>

namespace foresight::learner {

enum class DqnLoss { kHuber, kMse };

/// Defaults: paper Table "Simulation parameters" (Adam lr 5e-4, batch 64, gamma 0.95, target
/// update 300) and its squared TD error (Eq. 1: docs/learner.md has the ablation against Huber);
/// gradient clipping as in the DQN literature (the paper is silent).
struct DqnConfig {
  double learning_rate = 5e-4;  ///< Adam step size
  double adam_epsilon = 1e-8;
  int batch_size = 64;          ///< transitions per update (what the caller samples)
  double gamma = 0.95;          ///< discount per policy step (1 s)
  int target_update = 300;      ///< updates between hard copies w- = w+
  DqnLoss loss = DqnLoss::kMse;
  double huber_delta = 1.0;     ///< Huber transition point (smooth L1 beta), in reward units
  double grad_clip_norm = 10.0; ///< max global L2 norm of the gradient; 0 = no clipping
  bool double_dqn = true;       ///< false: vanilla DQN target max_a Q_target(s', a)
  int keep_checkpoints = 3;     ///< checkpoints kept in a directory (older ones deleted)
};

/// Reads a "dqn" section: learning_rate, adam_epsilon, batch_size, gamma, target_update,
/// loss ("huber"|"mse"), huber_delta, grad_clip_norm, double_dqn, keep_checkpoints; unknown keys
/// are a ConfigError (the section is finished here).
DqnConfig read_dqn_config(ConfigSection section);
nlohmann::json to_json(const DqnConfig& config);
/// FNV-1a 64 of the training-relevant config and the shape (keep_checkpoints excluded).
uint64_t config_hash(const DqnConfig& config, const nets::NetworkShape& shape);

}  // namespace foresight::learner
