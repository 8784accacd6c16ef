#include "foresight/nets/network_shape.hpp"

#include <sstream>
#include <stdexcept>

namespace foresight::nets {
namespace {

constexpr int kHidden = 512;
constexpr int kKinematicFeatures = 64;  // the kinematic branch: K -> 64 features (ReLU), joined before fc1

struct Nominal {
  int out_channels;
  std::array<int, 3> kernel;
  std::array<int, 3> stride;
};
// The authors' ConvNet3D, dimensions (time, height, width).
constexpr Nominal kLayers[3] = {
    {32, {1, 8, 8}, {1, 4, 4}},
    {64, {3, 4, 4}, {1, 2, 2}},
    {64, {3, 3, 3}, {1, 1, 1}},
};
// The Atari-DQN-like 2D CNN (Conv2D+DQN), as (time, height, width) with time 1.
constexpr Nominal kLayers2d[3] = {
    {32, {1, 8, 8}, {1, 4, 4}},
    {64, {1, 4, 4}, {1, 2, 2}},
    {64, {1, 3, 3}, {1, 1, 1}},
};

}  // namespace

std::string trunk_name(Trunk trunk) { return trunk == Trunk::kConv2d ? "conv2d" : "conv3d"; }
std::string head_name(Head head) { return head == Head::kActorCritic ? "actor-critic" : "q"; }
std::string network_name(const NetworkShape& shape) { return trunk_name(shape.trunk) + "-" + head_name(shape.head); }

VfnPlan plan_vfn(const NetworkShape& shape) {
  if (shape.channels < 1 || shape.frames < 1 || shape.height < 1 || shape.width < 1 || shape.actions < 1) {
    std::ostringstream s;
    s << "VFN shape must be positive, got channels " << shape.channels << " frames " << shape.frames
      << " height " << shape.height << " width " << shape.width << " actions " << shape.actions;
    throw std::invalid_argument(s.str());
  }
  if (shape.trunk == Trunk::kConv2d && shape.frames != 1)
    throw std::invalid_argument("the conv2d network reads the current frame only (frames 1), got frames " +
                                std::to_string(shape.frames));
  const Nominal* layers = shape.trunk == Trunk::kConv2d ? kLayers2d : kLayers;
  VfnPlan plan{};
  plan.trunk = shape.trunk;
  plan.head = shape.head;
  std::array<int, 3> size = {shape.frames, shape.height, shape.width};
  int in_channels = shape.channels;
  int64_t params = 0;
  for (int l = 0; l < 3; ++l) {
    Conv3dPlan& c = plan.conv[l];
    c.in_channels = in_channels;
    c.out_channels = layers[l].out_channels;
    c.in_size = size;
    c.clamped = false;
    for (int d = 0; d < 3; ++d) {
      int k = layers[l].kernel[d];
      int s = layers[l].stride[d];
      if (size[d] < k) {  // does not fit: span the whole extent
        k = size[d];
        s = 1;
        c.clamped = true;
      }
      c.kernel[d] = k;
      c.stride[d] = s;
      c.out_size[d] = (size[d] - k) / s + 1;
    }
    params += static_cast<int64_t>(c.out_channels) * c.in_channels * c.kernel[0] * c.kernel[1] * c.kernel[2] +
              c.out_channels;
    size = c.out_size;
    in_channels = c.out_channels;
  }
  plan.flat_features = in_channels * size[0] * size[1] * size[2];
  plan.hidden = kHidden;
  plan.actions = shape.actions;
  if (shape.k_floats < 0) throw std::invalid_argument("plan_vfn: negative k_floats");
  plan.k_features = shape.k_floats > 0 ? kKinematicFeatures : 0;
  params += static_cast<int64_t>(shape.k_floats) * plan.k_features + plan.k_features;  // the kinematic branch
  params += static_cast<int64_t>(plan.flat_features + plan.k_features) * kHidden + kHidden;
  params += static_cast<int64_t>(kHidden) * shape.actions + shape.actions;
  if (shape.head == Head::kActorCritic) params += kHidden + 1;  // the value head
  plan.parameters = params;
  return plan;
}

std::string describe(const VfnPlan& plan) {
  std::ostringstream s;
  const bool two_d = plan.trunk == Trunk::kConv2d;
  const int first = two_d ? 1 : 0;  // a Conv2d layer prints (height, width) only
  auto dims = [&](const std::array<int, 3>& d) {
    for (int i = first; i < 3; ++i) s << (i > first ? "," : "") << d[i];
  };
  if (two_d) s << "2d: ";
  for (int l = 0; l < 3; ++l) {
    const Conv3dPlan& c = plan.conv[l];
    s << "conv" << l + 1 << ' ' << c.in_channels << "->" << c.out_channels << " k(";
    dims(c.kernel);
    s << ") s(";
    dims(c.stride);
    s << ") out(";
    dims(c.out_size);
    s << ')' << (c.clamped ? " clamped" : "") << "; ";
  }
  if (plan.k_features > 0) s << "K fc ->" << plan.k_features << " joined; ";
  s << "fc " << plan.flat_features + plan.k_features << "->" << plan.hidden << "; fc " << plan.hidden << "->" << plan.actions;
  if (plan.head == Head::kActorCritic) s << " (policy logits); fc " << plan.hidden << "->1 (value)";
  s << "; " << plan.parameters << " parameters";
  return s.str();
}

}  // namespace foresight::nets
