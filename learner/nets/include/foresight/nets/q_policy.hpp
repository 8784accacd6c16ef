// What an actor runs: the network's outputs for observation stacks, with weights received from the
// learner — the VFN's (or the Conv2D DQN's) Q-values, or an actor-critic's policy logits, as the
// shape's trunk and head say. libtorch stays behind a pimpl so that actor code compiles without
// its headers.
#pragma once

#include "foresight/nets/network_shape.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace foresight::nets {

/// "cuda" when libtorch sees a CUDA device, else "cpu".
std::string default_device();
/// libtorch's intra-op threads: `threads` > 0 as given; 0: $OMP_NUM_THREADS when it is set (the
/// tests and the launchers' actors pin it to 1), else every core. Returns the count in use.
int set_intra_op_threads(int threads);
/// Seeds the generator the networks' initial weights are drawn from (libtorch's global one), so
/// that an untrained QPolicy made after it is the same network in every process.
void seed_initial_weights(uint64_t seed);

class QPolicy {
 public:
  /// `device` is a libtorch device string ("cpu", "cuda", "cuda:1"); throws std::invalid_argument
  /// for an unknown or unavailable device or an invalid shape. Until load_weights() succeeds the
  /// network holds libtorch's default random initialisation and version() is -1.
  explicit QPolicy(const NetworkShape& shape, const std::string& device = default_device());
  ~QPolicy();
  QPolicy(QPolicy&&) noexcept;
  QPolicy& operator=(QPolicy&&) noexcept;

  /// Replaces the weights with a blob from DqnTrainer::online_weights()/target_weights().
  /// Throws std::runtime_error on a malformed blob, a name or shape mismatch or a non-finite
  /// value; the current weights and version are then unchanged.
  void load_weights(const std::vector<uint8_t>& bytes);

  /// `stacks`: batch x (frames x [C][H][W]) floats, frames oldest first (the environment's
  /// layout); `out`: batch x actions Q-values (an actor-critic: policy logits, pi = softmax).
  /// Throws std::invalid_argument for batch < 1.
  void q_values(const float* stacks, int batch, float* out);
  /// argmax of the Q-values (logits) of one stack (the lowest index on ties).
  int greedy(const float* stack);

  /// The policy version carried by the last loaded blob (the trainer's update count), -1 before.
  int64_t version() const;
  const NetworkShape& shape() const;
  std::string device() const;
  int64_t parameter_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::nets
