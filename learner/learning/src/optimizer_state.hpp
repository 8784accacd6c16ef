// Internal: what the trainers share of a training step — the checks of a batch and its vectors on
// the device, the guarded gradient step, and the optimizer's state as the opaque bytes of a
// checkpoint's third block, and back.
#pragma once

#include "foresight/learner/trainer.hpp"
#include "foresight/nets/network_shape.hpp"

#include <torch/types.h>  // before clip_grad.h, which does not include what it uses
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/optimizer.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::learner {

/// What both trainers check of a batch before anything touches the network (`who`: "DqnTrainer",
/// "A2cTrainer"): its shape is the network's, its `size` is at least 1, each of `stack_vectors`
/// holds `size` stacks and each of `row_vectors` `size` values, and every action is in range.
inline void check_batch(const char* who, const nets::NetworkShape& network, const nets::NetworkShape& batch_shape,
                        int size, std::initializer_list<size_t> stack_vectors, std::initializer_list<size_t> row_vectors,
                        const std::vector<int64_t>& actions) {
  const std::string name(who);
  if (batch_shape != network) throw std::invalid_argument(name + "::update: batch shape differs from the network's");
  const size_t n = static_cast<size_t>(size);
  const size_t stack = static_cast<size_t>(network.stack_floats());
  bool sized = size >= 1;
  for (const size_t v : stack_vectors) sized &= v == n * stack;
  for (const size_t v : row_vectors) sized &= v == n;
  if (!sized) throw std::invalid_argument(name + "::update: batch vectors do not match its size");
  for (const int64_t a : actions)
    if (a < 0 || a >= network.actions) throw std::invalid_argument(name + "::update: action out of range");
}

/// A copy of the `n` values at `data` as a 1-D tensor on `device`.
inline torch::Tensor vector_to_device(const void* data, int64_t n, torch::Dtype type, const torch::Device& device) {
  return torch::from_blob(const_cast<void*>(data), {n}, torch::TensorOptions().dtype(type)).to(device).clone();
}

/// One guarded step: a NaN/inf `loss` or gradient norm throws NonFiniteLossError (naming `who`
/// and update `update`) with nothing applied and `*skipped` + 1; otherwise backward, clip the
/// global L2 gradient norm at `max_norm` (0: no clipping) and step. Returns the norm before
/// clipping.
inline double guarded_step(const torch::Tensor& loss, double loss_value, torch::optim::Optimizer& optimizer,
                           std::vector<torch::Tensor> parameters, double max_norm, const char* who, int64_t update,
                           int64_t* skipped) {
  if (!std::isfinite(loss_value)) {
    ++*skipped;
    throw NonFiniteLossError(std::string(who) + "::update: non-finite loss " + std::to_string(loss_value) +
                             " (update " + std::to_string(update) + " not applied)");
  }
  optimizer.zero_grad();
  loss.backward();
  const double norm = torch::nn::utils::clip_grad_norm_(
      parameters, max_norm > 0.0 ? max_norm : std::numeric_limits<double>::infinity());
  if (!std::isfinite(norm)) {
    optimizer.zero_grad();
    ++*skipped;
    throw NonFiniteLossError(std::string(who) + "::update: non-finite gradient norm (update " +
                             std::to_string(update) + " not applied)");
  }
  optimizer.step();
  return norm;
}

inline std::string save_optimizer_state(torch::optim::Optimizer& optimizer) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  std::ostringstream os;
  archive.save_to(os);
  return os.str();
}

/// Loads into `optimizer` (a fresh one over the network's parameters); throws on bad bytes.
inline void load_optimizer_state(torch::optim::Optimizer& optimizer, const std::string& bytes,
                                 const torch::Device& device) {
  torch::serialize::InputArchive archive;
  std::istringstream is(bytes);
  archive.load_from(is, device);
  optimizer.load(archive);
}

}  // namespace foresight::learner
