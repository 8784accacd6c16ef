// Internal: the VFN as a libtorch module, and what moves weights and observations in and out of
// it. Included only by learner sources and tests (torch headers stay out of public headers).
#pragma once

#include "foresight/nets/network_shape.hpp"

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace foresight::nets {

/// The decision networks, by shape.trunk and shape.head (network_shape.hpp). Input (B, C, frames,
/// H, W) float. Trunk: the authors' ConvNet3D (conv1..conv3, Conv3D+DQN / VFN / Conv3D+A2C) or the
/// 2D CNN over the one frame (conv2d_1..conv2d_3, Conv2D+DQN); then fc1 (512) and the head: fc2
/// (Q-values, B x actions) or, for an actor-critic, "policy" (logits, B x actions) and "value"
/// (B x 1). The parameter names differ between the networks, so a blob of one never loads into
/// another.
struct VfnImpl : torch::nn::Module {
  explicit VfnImpl(const NetworkShape& shape);
  /// Q-values, or an actor-critic's policy logits.
  torch::Tensor forward(torch::Tensor x);
  /// An actor-critic's (logits B x actions, value B); std::logic_error for a Q network.
  std::pair<torch::Tensor, torch::Tensor> forward_actor_critic(torch::Tensor x);
  /// The trunk and fc1: (B, hidden) features after the ReLU.
  torch::Tensor features(torch::Tensor x);

  NetworkShape shape;
  VfnPlan plan;
  /// conv1 has a time kernel of 1 and spatial kernels that are multiples of their strides, so
  /// while training it runs as the equivalent space-to-depth convolution (see vfn.cpp).
  bool conv1_space_to_depth = false;
  torch::nn::Conv3d conv1{nullptr}, conv2{nullptr}, conv3{nullptr};      ///< conv3d trunk
  torch::nn::Conv2d conv2d_1{nullptr}, conv2d_2{nullptr}, conv2d_3{nullptr};  ///< conv2d trunk
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};  ///< fc2: Q-values or (registered "policy") logits
  torch::nn::Linear value{nullptr};               ///< actor-critic only
  torch::nn::Linear kin{nullptr};                 ///< the kinematic branch (shape.k_floats > 0)
};
TORCH_MODULE(Vfn);

/// Builds the network for `shape` on the CPU (move it with ->to(device)); the parameter count
/// goes to `parameter_count` when given.
Vfn make_vfn(const NetworkShape& shape, int64_t* parameter_count = nullptr);

/// Parses a device string; throws std::invalid_argument if unknown or unavailable.
torch::Device parse_device(const std::string& device);

/// Environment layout (B, frames, C, H, W) floats -> network input (B, C, frames, H, W) on `device`;
/// with a kinematic input (shape.k_floats > 0) the stacks as they are, (B, stack_floats), which
/// the network splits into frames and K.
torch::Tensor stacks_to_input(const float* stacks, int batch, const NetworkShape& shape,
                              const torch::Device& device);

/// Every named parameter of `net`, in registration order, as a weights blob.
std::vector<uint8_t> serialize_weights(Vfn& net, int64_t version);

/// A checked blob, ready to copy into a network: one CPU tensor per parameter.
struct StagedWeights {
  int64_t version = -1;
  std::vector<torch::Tensor> values;
};
/// Checks names, shapes and finiteness against `net`; throws std::runtime_error, touching nothing.
StagedWeights stage_weights(Vfn& net, const std::vector<uint8_t>& bytes);
void apply_weights(Vfn& net, const StagedWeights& staged);
/// w_to = w_from (same shape).
void copy_weights(Vfn& from, Vfn& to);

}  // namespace foresight::nets
