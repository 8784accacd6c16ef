// Internal: the A2C loss on tensors, shared by A2cTrainer and its tests (torch headers stay out
// of public headers).
#pragma once

#include <torch/types.h>

namespace foresight::learner {

struct A2cLossTerms {
  torch::Tensor total;        ///< policy + value_coef value - entropy_coef entropy (scalar)
  torch::Tensor policy;       ///< mean[-log pi(a|s) A], A = returns - values detached
  torch::Tensor value;        ///< mean[(returns - values)^2]
  torch::Tensor entropy;      ///< mean[H(pi(.|s))]
};

/// logits (B, actions), values (B), actions (B, int64), returns (B, no gradient).
A2cLossTerms a2c_loss(const torch::Tensor& logits, const torch::Tensor& values, const torch::Tensor& actions,
                      const torch::Tensor& returns, double value_coef, double entropy_coef);

}  // namespace foresight::learner
