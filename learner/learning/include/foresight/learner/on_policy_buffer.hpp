// The A2C learner's intake (on-policy): consecutive steps of each stream become n-step samples
// that are trained on once, and only while fresh. Per stream (stream id, policy step t, in order)
// the buffer keeps the steps that still wait for their n successors and the frames their history
// stacks need. A step t becomes a sample when step t+n arrives (partial return
// sum_{i<n} gamma^i r_{t+i}, bootstrap from V(s_{t+n}) at update time, discount gamma^n) or when a
// done step t+j (j < n) arrives (the return ends there: no bootstrap). A masked unsafe step (the
// safety prioritizer's, if on) is a one-step terminal sample at once (r_unsafe, no next state).
// A step gap in a stream (a lost batch) ends the waiting steps with the return up to the last
// step before the gap, bootstrapped from it; the step just before the gap has no successor and is
// dropped (counted). History stacks follow the replay's rule (ReplayBuffer): frames t-N+1..t of
// the stream, oldest first, the oldest frame reached repeated where the stream has none (episode
// start, gap). Frames are stored once, in the bytes that arrived, shared by the samples that use
// them. take() refuses data whose policy version is more than max_policy_lag versions behind the
// learner's (or ahead of it, or -1: the actor had no weights yet): dropped and counted, never
// trained on. Not thread-safe (the learner process serialises pushes and takes).
#pragma once

#include "foresight/common/frame_codec.hpp"
#include "foresight/learner/a2c_config.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/nets/network_shape.hpp"

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <unordered_map>
#include <vector>

namespace foresight::learner {

/// n-step samples, row-major: states and bootstrap_states are size x frames x [C][H][W] (the
/// layout QPolicy::q_values takes). The n-step return of row i is
/// G_i = partial_returns[i] + bootstrap_discounts[i] * V(bootstrap_states[i]); rows whose return
/// ends at a terminal have discount 0 and zero bootstrap states.
struct A2cBatch {
  nets::NetworkShape shape{0, 0, 0, 0, 0};
  int size = 0;
  std::vector<float> states;
  std::vector<float> bootstrap_states;
  std::vector<int64_t> actions;
  std::vector<float> partial_returns;      ///< sum_{i<k} gamma^i r_{t+i}
  std::vector<float> bootstrap_discounts;  ///< gamma^k, or 0 (terminal)
  std::vector<int64_t> policy_versions;    ///< of the weights that chose each action
};

struct OnPolicyStats {
  uint64_t pushes = 0;
  uint64_t rejected[kPushResultCount] = {0, 0, 0, 0, 0};  ///< by PushResult (index 0 unused)
  uint64_t samples = 0;             ///< n-step samples completed
  uint64_t used = 0;                ///< taken for an update (each once)
  uint64_t stale_dropped = 0;       ///< refused by take(): policy version outside the allowed lag
  uint64_t incomplete_dropped = 0;  ///< steps that never got a successor (a step gap after them)
  uint64_t overflow_dropped = 0;    ///< evicted beyond buffer_capacity (oldest ready first)
  size_t ready = 0;                 ///< samples waiting for take()
  size_t waiting = 0;               ///< steps waiting for their successors
  size_t streams = 0;
};

class OnPolicyBuffer {
 public:
  /// The shape's frames are the history stack length; n_steps, gamma, max_policy_lag and
  /// buffer_capacity come from `config`. Throws std::invalid_argument for an invalid shape or
  /// config, or frame_value_max <= 0.
  OnPolicyBuffer(const nets::NetworkShape& shape, const A2cConfig& config, double frame_value_max);

  /// One received step: frame s_t as it arrived (frame_bytes = C*H*W, the frame code's bytes),
  /// the action taken, the reward received, done, unsafe (masked by the prioritizer) and the
  /// policy version that chose the action. Real steps of a stream come in t order (a repeated or
  /// earlier t is kBadStep); masked ones come before the real step of their t. A rejected push
  /// changes nothing but the counters.
  PushResult push(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes, int action, float reward,
                  bool done, bool unsafe, int64_t policy_version);

  /// Drops every ready sample whose policy version is not in [current_version - max_policy_lag,
  /// current_version] (counted stale_dropped), then, if at least `batch` fresh ones are ready,
  /// moves the oldest `batch` into `out` (used once) and returns true; otherwise false, `out`
  /// untouched. Throws std::invalid_argument for batch < 1 or a null `out`.
  bool take(int batch, int64_t current_version, A2cBatch* out);

  size_t ready() const { return ready_.size(); }
  OnPolicyStats stats() const;
  const FrameCodec& codec() const { return codec_; }
  const nets::NetworkShape& shape() const { return shape_; }

 private:
  using Frame = std::shared_ptr<const std::vector<uint8_t>>;
  struct Step {
    int t;
    Frame frame;
    int action;
    float reward;
    bool done;
    int64_t version;
  };
  struct Stream {
    std::deque<Step> steps;    ///< consecutive t; the waiting ones from index `waiting_from` on
    size_t waiting_from = 0;
    uint64_t last_push = 0;
  };
  struct Sample {
    std::vector<Frame> state, bootstrap;  ///< history stacks, oldest first; bootstrap empty: terminal
    int action;
    float partial_return;
    float discount;
    int64_t version;
  };

  /// The history stack of steps[i] (frames i-N+1..i, the oldest kept repeated before the first).
  std::vector<Frame> stack_of(const Stream& s, size_t i) const;
  /// steps[i] becomes a sample whose return runs over steps i..i+k-1, bootstrapped from steps[i+k]
  /// when `bootstrap`.
  void complete(const Stream& s, size_t i, size_t k, bool bootstrap);
  /// A gap: the waiting steps end at the last one (bootstrapped from it), which is dropped.
  void cut(Stream& s);
  /// History no waiting step needs any more.
  void trim(Stream& s);
  /// Evicts beyond buffer_capacity: the oldest ready samples, else the least recently pushed stream.
  void enforce_capacity();
  void write_stack(const std::vector<Frame>& frames, float* out) const;
  bool fresh(int64_t version, int64_t current) const;

  nets::NetworkShape shape_;
  A2cConfig config_;
  size_t frame_bytes_;
  FrameCodec codec_;
  std::unordered_map<uint64_t, Stream> streams_;
  std::deque<Sample> ready_;
  size_t waiting_ = 0;
  uint64_t pushes_ = 0;
  OnPolicyStats counters_;
};

}  // namespace foresight::learner
