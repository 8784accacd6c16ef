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
#include <vector>

namespace foresight::nets {

/// The authors' ConvNet3D (Conv3D+DQN / VFN): input (B, C, frames, H, W) float, output (B, actions).
struct VfnImpl : torch::nn::Module {
  explicit VfnImpl(const NetworkShape& shape);
  torch::Tensor forward(torch::Tensor x);

  NetworkShape shape;
  VfnPlan plan;
  /// conv1 has a time kernel of 1 and spatial kernels that are multiples of their strides, so
  /// while training it runs as the equivalent space-to-depth convolution (see vfn.cpp).
  bool conv1_space_to_depth = false;
  torch::nn::Conv3d conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Vfn);

/// Builds the network for `shape` on the CPU (move it with ->to(device)); the parameter count
/// goes to `parameter_count` when given.
Vfn make_vfn(const NetworkShape& shape, int64_t* parameter_count = nullptr);

/// Parses a device string; throws std::invalid_argument if unknown or unavailable.
torch::Device parse_device(const std::string& device);

/// Environment layout (B, frames, C, H, W) floats -> network input (B, C, frames, H, W) on `device`.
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
