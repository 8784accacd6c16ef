// The shape of the Value Function Network (VFN, the authors' ConvNet3D) and its layer plan,
// computed without libtorch so that configuration code, the replay buffer and the transport can
// size buffers without pulling torch headers in.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace foresight::nets {

/// The network's convolutional trunk: the authors' ConvNet3D over the history stack (VFN,
/// Conv3D+DQN, Conv3D+A2C), or the Atari-DQN-like 2D CNN over the current frame (Conv2D+DQN).
enum class Trunk : uint8_t { kConv3d = 0, kConv2d = 1 };
/// What the network outputs: one Q-value per action (DQN), or an actor-critic's policy logits
/// per action and a state value (A2C).
enum class Head : uint8_t { kQ = 0, kActorCritic = 1 };

/// What the VFN sees: a stack of `frames` VelocityMap frames of `channels` x `height` x `width`
/// pixels, and how many Q-values (or policy logits) it returns (5 meta-actions: LANE_LEFT, IDLE,
/// LANE_RIGHT, FASTER, SLOWER); `trunk` and `head` say which network reads it.
struct NetworkShape {
  int channels;
  int frames;
  int height;
  int width;
  int actions = 5;
  Trunk trunk = Trunk::kConv3d;
  Head head = Head::kQ;
  /// The kinematic input (learner.kinematic_input, the paper's "VelocityMaps and kinematic state"):
  /// K floats appended to each stack after its frames — K (rows x 5) of every frame of the stack,
  /// oldest first (VFN+P: the chain's K' for the predicted ones) — read by a fully connected layer
  /// whose features join the convolutional ones before fc1. 0: VelocityMaps only.
  int k_floats = 0;

  /// Floats in one frame, [C][H][W].
  int64_t frame_floats() const { return static_cast<int64_t>(channels) * height * width; }
  /// Floats of the frames of one stack, [frames][C][H][W] (oldest frame first, as the environment writes it).
  int64_t frames_floats() const { return frame_floats() * frames; }
  /// Floats in one stack: the frames, then k_floats of K.
  int64_t stack_floats() const { return frames_floats() + k_floats; }
  bool operator==(const NetworkShape& o) const {
    return channels == o.channels && frames == o.frames && height == o.height && width == o.width &&
           actions == o.actions && trunk == o.trunk && head == o.head && k_floats == o.k_floats;
  }
  bool operator!=(const NetworkShape& o) const { return !(*this == o); }
};

/// The paper-scale input (1 summed channel, 10 frames, 64 x 500 px) and our `fast` preset
/// (4 separate layers, 3 frames, 32 x 128 px).
inline NetworkShape paper_network_shape() { return NetworkShape{1, 10, 64, 500, 5}; }
inline NetworkShape fast_network_shape() { return NetworkShape{4, 3, 32, 128, 5}; }

/// One Conv3d layer after clamping; dimensions are ordered (time, height, width).
struct Conv3dPlan {
  int in_channels;
  int out_channels;
  std::array<int, 3> kernel;
  std::array<int, 3> stride;
  std::array<int, 3> in_size;
  std::array<int, 3> out_size;
  bool clamped;  ///< the nominal kernel or stride did not fit in at least one dimension
};

/// "conv3d" | "conv2d", "q" | "actor-critic", and the network's name: "conv3d-q" (the VFN),
/// "conv2d-q", "conv3d-actor-critic", "conv2d-actor-critic".
std::string trunk_name(Trunk trunk);
std::string head_name(Head head);
std::string network_name(const NetworkShape& shape);

/// The whole network: three convolutions + ReLU, flatten, FC 512 + ReLU, then FC actions (Q-values
/// or policy logits) and, for an actor-critic, FC 1 (the state value) beside it. A Conv2d layer is
/// planned as a Conv3dPlan with time kernel, stride and extent 1.
struct VfnPlan {
  Trunk trunk = Trunk::kConv3d;
  Head head = Head::kQ;
  std::array<Conv3dPlan, 3> conv;
  int flat_features;  ///< conv3 out_channels * T * H * W
  int k_features = 0; ///< the kinematic branch's width (64; 0 without K): fc1 reads flat_features + k_features
  int hidden;         ///< 512
  int actions;
  int64_t parameters;  ///< weights and biases of every layer
};

/// Nominal kernels and strides (the authors' ConvNet3D): conv1 k(1,8,8) s(1,4,4) -> 32 maps,
/// conv2 k(3,4,4) s(1,2,2) -> 64 maps, conv3 k(3,3,3) s(1,1,1) -> 64 maps, no padding. The 2D
/// trunk (Atari DQN): conv1 k8 s4 -> 32, conv2 k4 s2 -> 64, conv3 k3 s1 -> 64, no padding, over
/// one frame (frames must be 1: std::invalid_argument otherwise).
/// Clamping rule, per layer and per dimension with input extent n: if n < k the kernel becomes
/// n and the stride 1 (the layer then spans that dimension and outputs 1); otherwise k and s are
/// kept and the output is floor((n - k) / s) + 1. Nothing is padded, so no layer ever sees
/// invented pixels. Throws std::invalid_argument if any size is not positive.
VfnPlan plan_vfn(const NetworkShape& shape);

/// A one-line description ("conv1 4->32 k(1,8,8) s(1,4,4) out(3,7,31); ...").
std::string describe(const VfnPlan& plan);

}  // namespace foresight::nets
