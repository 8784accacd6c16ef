// The advantage actor-critic's training parameters (the fleet config's "learner.a2c" section).
// Torch-free, so that the fleet config reader validates them without linking the trainer.
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/nets/network_shape.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>

namespace foresight::learner {

/// Defaults (the paper gives none for its Conv3D+A2C baseline; learner/README.md "A2C" says why
/// each): n-step 5, gamma 0.95 (the paper's DQN discount), Adam lr 5e-4 (the paper's DQN step
/// size), entropy 0.01, value 0.5, gradient norm 0.5 (Mnih et al. 2016 and common A2C code),
/// 64 samples per update, data at most 2 policy versions old.
struct A2cConfig {
  int n_steps = 5;               ///< rewards summed before bootstrapping from V(s_{t+n}) [policy steps]
  double gamma = 0.95;           ///< discount per policy step (1 s)
  double entropy_coef = 0.01;    ///< weight of -H(pi) in the loss
  double value_coef = 0.5;       ///< weight of (G - V)^2 in the loss
  double learning_rate = 5e-4;   ///< Adam step size
  double adam_epsilon = 1e-5;
  double max_grad_norm = 0.5;    ///< global L2 gradient norm clip; 0 = off
  int batch_size = 64;           ///< n-step samples per update (each used once)
  int max_policy_lag = 2;        ///< [policy versions] older data is dropped (counted), never trained on
  int buffer_capacity = 4096;    ///< n-step samples held (waiting or ready); the oldest ready ones go first
  int keep_checkpoints = 3;      ///< checkpoints kept in a directory
};

/// Reads an "a2c" section (the keys above; unknown keys are a ConfigError; the section is
/// finished here).
A2cConfig read_a2c_config(ConfigSection section);
nlohmann::json to_json(const A2cConfig& config);
/// FNV-1a 64 of the training-relevant config and the shape (keep_checkpoints excluded).
uint64_t config_hash(const A2cConfig& config, const nets::NetworkShape& shape);

}  // namespace foresight::learner
