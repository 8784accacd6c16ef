// Internal: what the trainers share of a training step — the guarded gradient step, and the
// optimizer's state as the opaque bytes of a checkpoint's third block, and back.
#pragma once

#include "foresight/learner/trainer.hpp"

#include <torch/types.h>  // before clip_grad.h, which does not include what it uses
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/optimizer.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace foresight::learner {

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
