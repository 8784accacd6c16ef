// Experience replay for the VFN. Every frame is stored once, as 8-bit, and each transition keeps
// only links (slot + generation) to its frame and to the next one; history stacks are rebuilt at
// sampling time by following per-stream links backwards, as DQN/Ape-X replay does. Eviction is
// FIFO; a link whose slot has been overwritten is detected by its generation and never followed.
// Re-balanced replay (Toghi et al. 2021): a push flagged `crashed` marks its transition and the
// `crash_steps_before` real transitions before it in the same stream (consecutive t) as
// crash-related; with `crash_share` s > 0 each draw comes from the crash-related ones with
// probability s (from the others with 1 - s), each class through its own sum tree.
// Not thread-safe: the learner process serialises pushes and samples.
#pragma once

#include "foresight/common/frame_codec.hpp"
#include "foresight/common/random.hpp"
#include "foresight/nets/network_shape.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <utility>
#include <vector>

namespace foresight {
class ConfigSection;
}

namespace foresight::learner {

struct ReplayConfig {
  int capacity = 8000;            ///< transitions (and frame slots) kept; paper default 8,000
  double frame_value_max = 1.0;   ///< the frame codec's value_max (ObservationConfig::frame_value_max)
  /// Probability that a draw comes from the crash-related transitions (if there are any), in
  /// [0, 1]; 0: one draw proportional to the sampling weight over every transition.
  double crash_share = 0;
  int crash_steps_before = 3;     ///< real steps before a crash step marked crash-related, >= 0
  /// VFN+P: M predicted frames stored with each frame (8-bit, the frame code) and appended to its
  /// stack: a stack is shape.frames - predicted_frames history frames, then the newest frame's
  /// predicted ones. 0: none (every frame of the stack is history).
  int predicted_frames = 0;
  /// K floats (rows x 5) stored with each frame: the HPN's training pairs (sample_prediction), and
  /// with a kinematic network input (shape.k_floats > 0) the K block of each stack. 0: none.
  int k_floats = 0;
};
// With shape.k_floats > 0 (the VFN reads K) a stack is its frames, then K of each history frame
// (oldest first), then for VFN+P the newest frame's K' for each predicted frame (FrameExtras::
// predicted_k, stored with the frame): shape.k_floats = shape.frames x k_floats.

/// What a push carries beside its frame, when the replay is configured for it (ReplayConfig).
struct FrameExtras {
  const float* k = nullptr;            ///< K of s_t, k_floats floats
  size_t k_size = 0;
  const uint8_t* predicted = nullptr;  ///< predicted_frames x C*H*W bytes (the frame code)
  size_t predicted_size = 0;
  /// VFN+P with a kinematic network input: the chain's K' of each predicted frame, predicted_frames x k_floats
  const float* predicted_k = nullptr;
  size_t predicted_k_size = 0;
};

/// The HPN's training pairs drawn from the replay (HpnBatch's layout): vm_in size x window x
/// [C][H][W] and k_in size x window x k_floats (oldest first), vm_out / k_out the next frame.
struct PredictionBatch {
  int size = 0, window = 0;
  std::vector<float> vm_in, k_in, vm_out, k_out;
};

/// What a sampling-weight function sees of a transition.
struct TransitionInfo {
  uint64_t stream;  ///< (actor, env, agent slot, episode) as one id chosen by the caller
  int t;            ///< policy step in the episode
  int action;
  float reward;
  bool done;
  bool unsafe;  ///< the safety prioritizer's masked action (stored as terminal)
  bool crash;   ///< crash-related: a crash step or one of the crash_steps_before real steps before it
};

/// A sampled minibatch, row-major. states/next_states: size x frames x [C][H][W] (the layout
/// QPolicy::q_values and DqnTrainer take); next_states rows of terminal transitions are zeros.
struct Batch {
  nets::NetworkShape shape{0, 0, 0, 0, 0};
  int size = 0;
  std::vector<float> states;
  std::vector<float> next_states;
  std::vector<int64_t> actions;
  std::vector<float> rewards;
  std::vector<float> dones;  ///< 1 for terminal or unsafe transitions, else 0
  std::vector<TransitionInfo> info;
};

enum class PushResult { kStored = 0, kBadFrameSize, kNonFinite, kBadAction, kBadStep, kBadExtras };
constexpr int kPushResultCount = 6;
const char* to_string(PushResult r);

struct ReplayStats {
  uint64_t pushes = 0;                                ///< calls to push
  uint64_t rejected[kPushResultCount] = {};  ///< by PushResult (index 0 unused)
  uint64_t clipped_values = 0;  ///< frame values outside [0, frame_value_max], stored clipped
  uint64_t orphaned = 0;        ///< transitions that can never get a next frame (step gap)
  size_t transitions = 0;       ///< live transitions (sampleable or waiting for the next frame)
  size_t sampleable = 0;
  size_t frames = 0;            ///< live frames
  size_t streams = 0;           ///< streams with a live latest frame
  size_t bytes = 0;             ///< memory reserved by the buffer (frames + metadata)
  size_t crash_transitions = 0;  ///< live crash-related transitions
  uint64_t sampled = 0;          ///< transitions drawn by sample()
  uint64_t crash_sampled = 0;    ///< of which crash-related
};

class ReplayBuffer {
 public:
  /// Throws std::invalid_argument for an invalid shape, capacity < 1, frame_value_max <= 0,
  /// crash_share outside [0, 1] or crash_steps_before < 0.
  ReplayBuffer(const nets::NetworkShape& shape, const ReplayConfig& config = {});

  /// Stores the observation s_t of `stream` with the action taken and the reward received at
  /// s_t. Transition t becomes sampleable when frame t+1 of the same stream arrives, or at once
  /// if `done` or `unsafe` (no next state). Pushes of one stream must come in step order; several
  /// pushes at the same t (the real action plus masked unsafe ones) share one stored frame, the
  /// frame of the first. `crashed` (the AV crashed on this step): the transition and the
  /// crash_steps_before real transitions before it in the stream become crash-related. A
  /// rejected push changes nothing but the counters.
  PushResult push(uint64_t stream, int t, const float* frame, int action, float reward, bool done,
                  bool unsafe, bool crashed = false);
  /// Same, checking that the frame has `frame_floats` = C*H*W floats.
  PushResult push(uint64_t stream, int t, const float* frame, size_t frame_floats, int action,
                  float reward, bool done, bool unsafe, bool crashed = false);
  /// Same with a frame already encoded by codec() (the actor's bytes, as they arrive): stored as
  /// it is, `frame_bytes` must be C*H*W.
  PushResult push_encoded(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes, int action,
                          float reward, bool done, bool unsafe, bool crashed = false);
  /// Same with the frame's K and predicted frames (required, of the configured sizes, when the
  /// replay stores them: else kBadExtras; non-finite K: kNonFinite). Pushes that share a frame
  /// (same t) keep the first one's extras.
  PushResult push_encoded(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes, const FrameExtras& extras,
                          int action, float reward, bool done, bool unsafe, bool crashed);
  /// Truncation (the time limit, not a terminal state): the last step of such an episode is
  /// pushed with done = false, and its next state s_{t+1} arrives as a final observation — a frame
  /// (the codec's bytes, with extras when the replay stores them) at t = last t + 1 of the same
  /// stream that completes the waiting transition and adds none of its own. kBadStep when the
  /// stream is unknown or t does not follow its last step (the frame is then not stored).
  PushResult push_final_observation(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes,
                                    const FrameExtras* extras = nullptr);
  /// Same with a frame of floats (encoded here).
  PushResult push_final_observation(uint64_t stream, int t, const float* frame, size_t frame_floats,
                                    const FrameExtras* extras = nullptr);
  const FrameCodec& codec() const { return codec_; }

  /// Draws `batch` transitions with replacement, with probability proportional to the sampling
  /// weight (uniform by default); with crash_share s > 0, first the class (crash-related with
  /// probability s while both classes have weight), then proportional to the weight within it.
  /// Returns false (and leaves `out` empty) when nothing is sampleable. Throws
  /// std::invalid_argument for batch < 1. Counts the draws (stats().sampled, crash_sampled).
  bool sample(int batch, RandomStream& rng, Batch* out) const;

  /// Draws `batch` HPN training pairs with replacement, uniformly over the sampleable real
  /// transitions that have a next frame and whose stream `accept` takes (a held-out split): the
  /// window of `window` frames ending at s_t (the stream's earlier frames, the oldest repeated at an
  /// episode start or a gap) with their K, and frame t+1 with its K. False when the replay stores
  /// no K or too few pairs were found (out then empty). Throws std::invalid_argument for batch or
  /// window < 1.
  bool sample_prediction(int batch, int window, RandomStream& rng, const std::function<bool(uint64_t)>& accept,
                         PredictionBatch* out) const;

  /// Unnormalised sampling probability of a transition, evaluated once when it becomes
  /// sampleable (and for every live one when the function is set); negative or NaN counts as 0.
  /// An empty function restores uniform sampling.
  void set_sampling_weight(std::function<double(const TransitionInfo&)> weight);

  size_t size() const { return live_transitions_; }
  size_t sampleable() const { return sampleable_; }
  size_t crash_related() const { return crash_live_; }
  int capacity() const { return config_.capacity; }
  const nets::NetworkShape& shape() const { return shape_; }
  uint64_t rejected() const;
  ReplayStats stats() const;
  /// Memory reserved for `capacity` transitions of `shape`: frames (1 byte per value) + metadata.
  static size_t bytes_for(const nets::NetworkShape& shape, int capacity, int predicted_frames = 0, int k_floats = 0);

 private:
  static constexpr uint32_t kNone = 0xffffffffu;
  struct Link {
    uint32_t slot = kNone;
    uint64_t gen = 0;  ///< 0: no link; generations start at 1
  };
  struct FrameMeta {
    uint64_t gen = 0;
    Link prev;                                     ///< frame t-1 of the same stream
    std::vector<std::pair<uint32_t, uint64_t>> late_users;  ///< transitions pushed after the frame
  };
  struct TransMeta {
    uint64_t gen = 0;
    Link frame;
    Link next;  ///< frame t+1; none for terminal/unsafe
    Link prev;  ///< the real transition at t-1 of the same stream; none across a gap
    TransitionInfo info{};
    bool ready = false;
  };
  struct StreamState {
    int last_t;
    Link frame;    ///< the frame of last_t
    Link pending;  ///< the real (not unsafe) transition at last_t, if any
    bool has_real;
    Link prev_real;  ///< the real transition at last_t - 1, if consecutive
  };

  bool frame_live(const Link& l) const { return l.gen != 0 && frames_[l.slot].gen == l.gen; }
  bool trans_live(const Link& l) const { return l.gen != 0 && trans_[l.slot].gen == l.gen; }
  /// One of f32 (encoded here) or u8 (stored as it is) holds the frame of `size` values.
  PushResult push_frame(uint64_t stream, int t, const float* f32, const uint8_t* u8, size_t size,
                        const FrameExtras* extras, int action, float reward, bool done, bool unsafe, bool crashed);
  /// The checks every frame push makes (size, finite values, extras); kStored when it passes.
  PushResult check_frame(const float* f32, const uint8_t* u8, size_t size, const FrameExtras* extras) const;
  PushResult final_observation(uint64_t stream, int t, const float* f32, const uint8_t* u8, size_t size,
                               const FrameExtras* extras);
  Link store_frame(const float* f32, const uint8_t* u8, const FrameExtras* extras, Link prev);
  /// The `n` frame slots ending at `last`, oldest first (missing/stale links repeat the oldest reached).
  void history_slots(Link last, int n, uint32_t* slots) const;
  Link store_transition(Link frame, Link prev, const TransitionInfo& info, bool ready);
  void make_ready(uint32_t slot);
  void invalidate(uint32_t slot);
  /// Marks the crash_steps_before live real transitions before `crash` (following prev links).
  void mark_before_crash(Link crash);
  /// The sum tree of a transition's class: crash_tree_ for crash-related ones when re-balancing.
  std::vector<double>& tree_of(const TransitionInfo& info) { return rebalance_ && info.crash ? crash_tree_ : tree_; }
  void set_weight(std::vector<double>& tree, uint32_t slot, double w);
  /// A leaf (slot) drawn proportionally to the weights of `tree` (whose total is > 0).
  uint32_t draw(const std::vector<double>& tree, RandomStream& rng) const;
  double weight_of(const TransitionInfo& info) const;
  void write_stack(Link last, float* out) const;
  void prune_streams();

  nets::NetworkShape shape_;
  ReplayConfig config_;
  size_t frame_bytes_;
  std::unique_ptr<uint8_t[]> pixels_;  // capacity x frame_bytes_, touched only as filled
  std::unique_ptr<uint8_t[]> predicted_;  // capacity x predicted_frames x frame_bytes_ (VFN+P)
  std::unique_ptr<float[]> k_;            // capacity x k_floats
  std::unique_ptr<float[]> predicted_k_;  // capacity x predicted_frames x k_floats (VFN+P reading K)
  bool k_in_stack_ = false;               // shape.k_floats > 0
  int history_frames_;                    // shape.frames - predicted_frames
  std::vector<FrameMeta> frames_;
  std::vector<TransMeta> trans_;
  std::vector<double> tree_;  // sum tree over transition slots, leaves at [leaves_, 2 leaves_)
  std::vector<double> crash_tree_;  // the same over crash-related slots when rebalance_ (tree_: the others)
  size_t leaves_;
  bool rebalance_;  // crash_share > 0
  uint64_t frame_head_ = 0;  // frames ever stored (next generation - 1)
  uint64_t trans_head_ = 0;
  size_t live_frames_ = 0;
  size_t live_transitions_ = 0;
  size_t sampleable_ = 0;
  size_t crash_live_ = 0;
  mutable uint64_t sampled_ = 0, crash_sampled_ = 0;  // counted by the (logically const) sample()
  std::unordered_map<uint64_t, StreamState> streams_;
  std::function<double(const TransitionInfo&)> weight_;
  FrameCodec codec_;
  ReplayStats counters_;
};

}  // namespace foresight::learner
