// The learner's intake: takes transition batches and episode summaries off the DDS readers,
// validates them against the learner's observation (frame shape and code, action range, finite
// rewards, AV slot, finite K; episode summaries with finite values and short strings) and queues
// them for the training loop. Per-actor counters let tests and operators check that nothing was
// lost; refusals are counted per reason (common/rejections.hpp), and the first refusal of each
// reason and of each actor is logged at once.
#pragma once

#include "foresight/common/rejections.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

namespace foresight::learner_app {

struct FrameSpec {
  int channels, height, width;
  double value_max;  ///< the frame codec's value_max the learner decodes with
  int actions;
  int slots = 0;             ///< AV slots: a step's agent is below it (0: not checked)
  int k_floats = 0;          ///< VFN+P: K floats every step carries (0: none expected)
  int predicted_frames = 0;  ///< VFN+P: predicted frames every step carries (0: none expected)
  int predicted_k_floats = 0;  ///< VFN+P reading K: the K' floats of the predicted frames every step carries
};

class Ingest : public eprosima::fastdds::dds::DataReaderListener {
 public:
  /// The longest scenario or behaviour name an episode summary may carry.
  static constexpr size_t kMaxNameBytes = 64;

  explicit Ingest(const FrameSpec& spec) : spec_(spec), rejections_("learner") {}

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  /// Validates and queues one batch (also called directly by tests).
  void accept(const foresight::msg::TransitionBatch& batch);
  /// Validates and queues one episode summary (also called directly by tests).
  void accept(const foresight::msg::EpisodeSummary& episode);

  /// Hands every queued step to `f` (outside the lock), as f(step) or f(step, actor_instance)
  /// (the actor process that sent it: the rate limiter's grants), and moves the queued episodes
  /// to `episodes`.
  template <typename F>
  void drain(F&& f, std::vector<foresight::msg::EpisodeSummary>* episodes) {
    std::deque<foresight::msg::AgentStep> q;
    std::deque<uint64_t> from;
    {
      std::lock_guard<std::mutex> lock(mu_);
      q.swap(queue_);
      from.swap(queue_instances_);
      episodes->assign(episodes_.begin(), episodes_.end());
      episodes_.clear();
    }
    for (size_t i = 0; i < q.size(); ++i) {
      if constexpr (std::is_invocable_v<F, const foresight::msg::AgentStep&, uint64_t>) {
        f(q[i], from[i]);
      } else {
        f(q[i]);
      }
    }
  }

  /// {"actors": {id: {batches, steps, gaps, rejected, duplicates}}, "steps", "rejected", "episodes",
  /// "rejections": {reason: count}}
  nlohmann::json stats();
  uint64_t rejected();
  /// Batches missing from the sequence numbers of every actor instance so far (lost on the way).
  uint64_t gaps();
  /// Refusals per reason: batch_empty, batch_actors, batch_sequence_jump, batch_frames, step_frame,
  /// step_action, step_reward, step_slot, step_prediction, summary_values, summary_names,
  /// summary_unbacked.
  Rejections rejections();
  /// A batch whose sequence number is this far above the next expected one of its instance is
  /// refused (a forged jump made every later real batch a "duplicate"); this far below it, the
  /// instance's count starts again (no real batch is dropped for a forged base).
  static constexpr uint64_t kMaxSequenceJump = 1u << 20;
  /// Actor ids and instances per actor id remembered (forged ones cannot grow the learner).
  static constexpr size_t kMaxActors = 4096, kMaxInstancesPerActor = 8;
  /// Episode summaries held until their actor's transitions back them (at most this many).
  static constexpr size_t kMaxPendingSummaries = 256;

 private:
  /// Sequence numbers of one actor process (instance): a batch above the next expected one leaves
  /// gaps (remembered, at most kMaxMissing); one of them arriving late fills its gap; any other
  /// batch below it was received already (resent after a lost link) and is dropped as a duplicate.
  /// The first batch this learner sees of an instance starts its count (a restarted learner does not
  /// count what its predecessor received as gaps). A batch without an instance (0: an older actor)
  /// below the next expected number is taken as that actor's restart, as before instances. Each
  /// instance of an actor id keeps its own count (a forged instance cannot reset the real one's).
  struct Stream {
    uint64_t next_sequence = 0;
    uint64_t last_used = 0;  ///< the actor's batch count when last heard (the oldest goes first)
    std::set<uint64_t> missing;
  };
  struct PerActor {
    uint64_t batches = 0, steps = 0, gaps = 0, rejected = 0, duplicates = 0;
    uint64_t summarized_steps = 0;     ///< policy steps of the summaries taken (at most `steps`)
    std::map<uint64_t, Stream> streams;  ///< per actor instance
  };
  static constexpr size_t kMaxMissing = 65536;
  enum class Sequence { kNew, kDuplicate, kJump };
  /// Sequence bookkeeping of `b`.
  static Sequence sequence_ok(PerActor& a, const msg::TransitionBatch& b);
  /// Takes `e` if its actor's transitions back it (true), else false.
  bool take_summary(const msg::EpisodeSummary& e);
  void reject(PerActor& a, uint32_t actor, uint64_t steps, const std::string& reason, const std::string& what);

  FrameSpec spec_;
  std::mutex mu_;
  std::deque<foresight::msg::AgentStep> queue_;
  std::deque<uint64_t> queue_instances_;  ///< the actor instance of each queued step
  std::deque<foresight::msg::EpisodeSummary> episodes_;
  std::deque<foresight::msg::EpisodeSummary> pending_summaries_;  ///< not yet backed by transitions
  std::map<uint32_t, PerActor> actors_;
  Rejections rejections_;
  uint64_t steps_total_ = 0, episodes_total_ = 0, summaries_rejected_ = 0, duplicates_total_ = 0;
};

}  // namespace foresight::learner_app
