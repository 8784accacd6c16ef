#include "foresight/nets/vfn.hpp"

#include "foresight/nets/weights.hpp"

#include <torch/cuda.h>
#include <torch/nn/functional/activation.h>
#include <torch/utils.h>

#include <cstring>
#include <stdexcept>

namespace foresight::nets {
namespace {

torch::nn::Conv3dOptions conv_options(const Conv3dPlan& c) {
  return torch::nn::Conv3dOptions(c.in_channels, c.out_channels,
                                  /*kernel_size=*/{c.kernel[0], c.kernel[1], c.kernel[2]})
      .stride({c.stride[0], c.stride[1], c.stride[2]});
}

torch::nn::Conv2dOptions conv2d_options(const Conv3dPlan& c) {
  return torch::nn::Conv2dOptions(c.in_channels, c.out_channels, /*kernel_size=*/{c.kernel[1], c.kernel[2]})
      .stride({c.stride[1], c.stride[2]});
}

std::string shape_string(const std::vector<int64_t>& s) {
  std::string r = "[";
  for (size_t i = 0; i < s.size(); ++i) r += (i ? "," : "") + std::to_string(s[i]);
  return r + "]";
}

/// conv1 (kernel (1, kh, kw), stride (1, sh, sw), kh = 2 sh, kw = 2 sw in the authors' network)
/// computed as a convolution with kernel (1, kh/sh, kw/sw) and stride 1 over the input
/// rearranged space-to-depth: each sh x sw block of pixels becomes C*sh*sw channels. The result
/// is the same sum of products in another order (float rounding aside). It exists for speed:
/// libtorch 1.13's oneDNN path computes the weight gradient of the 4-input-channel, stride-4
/// convolution ~2x slower than that of the 64-channel stride-1 equivalent (docs/learner.md).
/// Used only when gradients are recorded; inference takes the direct convolution, which is
/// faster there.
torch::Tensor space_to_depth_conv1(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                                   const Conv3dPlan& c) {
  const int64_t sh = c.stride[1], sw = c.stride[2];
  const int64_t bh = c.kernel[1] / sh, bw = c.kernel[2] / sw;
  // Rows and columns past the last window are never read by the direct convolution: crop them.
  const int64_t hc = sh * (c.out_size[1] - 1 + bh), wc = sw * (c.out_size[2] - 1 + bw);
  const int64_t n = x.size(0), ch = x.size(1), t = x.size(2);
  torch::Tensor xs = x.narrow(3, 0, hc).narrow(4, 0, wc);
  xs = xs.reshape({n, ch, t, hc / sh, sh, wc / sw, sw})
           .permute({0, 1, 4, 6, 2, 3, 5})
           .reshape({n, ch * sh * sw, t, hc / sh, wc / sw});
  const int64_t o = weight.size(0);
  const torch::Tensor ws = weight.reshape({o, ch, 1, bh, sh, bw, sw})
                               .permute({0, 1, 4, 6, 2, 3, 5})
                               .reshape({o, ch * sh * sw, 1, bh, bw});
  return torch::conv3d(xs, ws, bias);
}

}  // namespace

VfnImpl::VfnImpl(const NetworkShape& s) : shape(s), plan(plan_vfn(s)) {
  if (s.trunk == Trunk::kConv2d) {
    conv2d_1 = register_module("conv2d_1", torch::nn::Conv2d(conv2d_options(plan.conv[0])));
    conv2d_2 = register_module("conv2d_2", torch::nn::Conv2d(conv2d_options(plan.conv[1])));
    conv2d_3 = register_module("conv2d_3", torch::nn::Conv2d(conv2d_options(plan.conv[2])));
  } else {
    const Conv3dPlan& c = plan.conv[0];
    // Only with several input channels: with one (the summed VM, the paper's input) the direct
    // convolution measured faster (docs/learner.md).
    conv1_space_to_depth = c.in_channels > 1 && c.kernel[0] == 1 && c.stride[0] == 1 &&
                           (c.stride[1] > 1 || c.stride[2] > 1) && c.kernel[1] % c.stride[1] == 0 &&
                           c.kernel[2] % c.stride[2] == 0;
    conv1 = register_module("conv1", torch::nn::Conv3d(conv_options(plan.conv[0])));
    conv2 = register_module("conv2", torch::nn::Conv3d(conv_options(plan.conv[1])));
    conv3 = register_module("conv3", torch::nn::Conv3d(conv_options(plan.conv[2])));
  }
  if (plan.k_features > 0) kin = register_module("kin", torch::nn::Linear(s.k_floats, plan.k_features));
  fc1 = register_module("fc1", torch::nn::Linear(plan.flat_features + plan.k_features, plan.hidden));
  const bool actor_critic = s.head == Head::kActorCritic;
  fc2 = register_module(actor_critic ? "policy" : "fc2", torch::nn::Linear(plan.hidden, plan.actions));
  if (actor_critic) value = register_module("value", torch::nn::Linear(plan.hidden, 1));
}

torch::Tensor VfnImpl::features(torch::Tensor x) {
  torch::Tensor k;
  if (shape.k_floats > 0) {  // (B, stack_floats): the frames, then K
    if (x.dim() != 2 || x.size(1) != shape.stack_floats())
      throw std::invalid_argument("VFN with a kinematic input: expected (B, " + std::to_string(shape.stack_floats()) +
                                  ") stacks");
    const int64_t b = x.size(0);
    k = x.narrow(1, shape.frames_floats(), shape.k_floats);
    x = x.narrow(1, 0, shape.frames_floats())
            .reshape({b, shape.frames, shape.channels, shape.height, shape.width})
            .permute({0, 2, 1, 3, 4})
            .contiguous();
  }
  if (shape.trunk == Trunk::kConv2d) {
    x = x.squeeze(2);  // (B, C, 1, H, W) -> (B, C, H, W)
    x = torch::relu(conv2d_1->forward(x));
    x = torch::relu(conv2d_2->forward(x));
    x = torch::relu(conv2d_3->forward(x));
  } else {
    if (conv1_space_to_depth && torch::GradMode::is_enabled())
      x = torch::relu(space_to_depth_conv1(x, conv1->weight, conv1->bias, plan.conv[0]));
    else
      x = torch::relu(conv1->forward(x));
    x = torch::relu(conv2->forward(x));
    x = torch::relu(conv3->forward(x));
  }
  x = x.flatten(1);
  if (shape.k_floats > 0) x = torch::cat({x, torch::relu(kin->forward(k))}, 1);
  return torch::relu(fc1->forward(x));
}

torch::Tensor VfnImpl::forward(torch::Tensor x) { return fc2->forward(features(std::move(x))); }

std::pair<torch::Tensor, torch::Tensor> VfnImpl::forward_actor_critic(torch::Tensor x) {
  if (shape.head != Head::kActorCritic) throw std::logic_error("forward_actor_critic on a Q network");
  const torch::Tensor h = features(std::move(x));
  return {fc2->forward(h), value->forward(h).squeeze(1)};
}

Vfn make_vfn(const NetworkShape& shape, int64_t* parameter_count) {
  Vfn net(shape);
  if (parameter_count != nullptr) {
    int64_t n = 0;
    for (const auto& p : net->parameters()) n += p.numel();
    *parameter_count = n;
  }
  return net;
}

torch::Device parse_device(const std::string& device) {
  torch::Device d(torch::kCPU);
  try {
    d = torch::Device(device);
  } catch (const std::exception&) {
    throw std::invalid_argument("unknown device '" + device + "' (expected cpu or cuda[:N])");
  }
  if (d.is_cuda() && !torch::cuda::is_available())
    throw std::invalid_argument("device '" + device + "' requested but libtorch sees no CUDA device");
  if (!d.is_cpu() && !d.is_cuda()) throw std::invalid_argument("unsupported device '" + device + "'");
  return d;
}

torch::Tensor stacks_to_input(const float* stacks, int batch, const NetworkShape& shape,
                              const torch::Device& device) {
  if (stacks == nullptr || batch < 1) throw std::invalid_argument("stacks_to_input: empty batch");
  // from_blob does not copy and the data is const: every path below copies before anything
  // could write (to() to another device copies; on the CPU contiguous() after permute copies).
  if (shape.k_floats > 0) {  // split by the network (VfnImpl::features); clone: the blob is const
    auto flat = torch::from_blob(const_cast<float*>(stacks), {batch, shape.stack_floats()},
                                 torch::TensorOptions().dtype(torch::kFloat32));
    return device.is_cpu() ? flat.clone() : flat.to(device);
  }
  auto raw = torch::from_blob(const_cast<float*>(stacks),
                              {batch, shape.frames, shape.channels, shape.height, shape.width},
                              torch::TensorOptions().dtype(torch::kFloat32));
  return raw.to(device).permute({0, 2, 1, 3, 4}).contiguous();
}

std::vector<uint8_t> serialize_weights(Vfn& net, int64_t version) {
  const auto named = net->named_parameters(/*recurse=*/true);
  WeightsWriter writer(version, static_cast<uint32_t>(named.size()));
  for (const auto& item : named) {
    torch::Tensor t = item.value().detach().to(torch::kCPU, torch::kFloat32).contiguous();
    writer.add(item.key(), t.sizes().vec(), t.data_ptr<float>());
  }
  return writer.finish();
}

StagedWeights stage_weights(Vfn& net, const std::vector<uint8_t>& bytes) {
  const WeightsView view = parse_weights(bytes);
  const auto named = net->named_parameters(/*recurse=*/true);
  if (view.parameters.size() != named.size())
    throw std::runtime_error("weights blob has " + std::to_string(view.parameters.size()) +
                             " parameters, the network " + std::to_string(named.size()));
  StagedWeights staged;
  staged.version = view.version;
  staged.values.reserve(named.size());
  size_t i = 0;
  for (const auto& item : named) {
    const ParameterView& p = view.parameters[i++];
    const std::vector<int64_t> expected = item.value().sizes().vec();
    if (p.name != item.key())
      throw std::runtime_error("weights blob parameter '" + p.name + "' where the network has '" + item.key() + "'");
    if (p.shape != expected)
      throw std::runtime_error("weights blob shape mismatch for " + p.name + ": " + shape_string(p.shape) +
                               " vs network " + shape_string(expected));
    torch::Tensor t = torch::empty(expected, torch::TensorOptions().dtype(torch::kFloat32));
    std::memcpy(t.data_ptr<float>(), p.data, static_cast<size_t>(p.numel) * sizeof(float));
    if (!torch::isfinite(t).all().item<bool>())
      throw std::runtime_error("weights blob has non-finite values in " + p.name);
    staged.values.push_back(std::move(t));
  }
  return staged;
}

void apply_weights(Vfn& net, const StagedWeights& staged) {
  torch::NoGradGuard no_grad;
  auto params = net->parameters(/*recurse=*/true);
  for (size_t i = 0; i < params.size(); ++i) params[i].copy_(staged.values[i]);
}

void copy_weights(Vfn& from, Vfn& to) {
  torch::NoGradGuard no_grad;
  auto src = from->parameters(/*recurse=*/true);
  auto dst = to->parameters(/*recurse=*/true);
  if (src.size() != dst.size()) throw std::logic_error("copy_weights: different networks");
  for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
}

}  // namespace foresight::nets
