// The learner's intake: takes transition batches and episode summaries off the DDS readers,
// validates them against the learner's observation (frame shape and code, action range, finite
// rewards) and queues them for the training loop. Per-actor counters let tests and operators
// check that nothing was lost; the first rejection of each actor is logged at once.
#pragma once

#include "foresightPubSubTypes.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace foresight::learner_app {

struct FrameSpec {
  int channels, height, width;
  double value_max;  ///< the frame codec's value_max the learner decodes with
  int actions;
  int k_floats = 0;          ///< VFN+P: K floats every step carries (0: none expected)
  int predicted_frames = 0;  ///< VFN+P: predicted frames every step carries (0: none expected)
};

class Ingest : public eprosima::fastdds::dds::DataReaderListener {
 public:
  explicit Ingest(const FrameSpec& spec) : spec_(spec) {}

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  /// Validates and queues one batch (also called directly by tests).
  void accept(const foresight::msg::TransitionBatch& batch);

  /// Hands every queued step to `f` (outside the lock) and moves the queued episodes to `episodes`.
  template <typename F>
  void drain(F&& f, std::vector<foresight::msg::EpisodeSummary>* episodes) {
    std::deque<foresight::msg::AgentStep> q;
    {
      std::lock_guard<std::mutex> lock(mu_);
      q.swap(queue_);
      episodes->assign(episodes_.begin(), episodes_.end());
      episodes_.clear();
    }
    for (const auto& s : q) f(s);
  }

  /// {"actors": {id: {batches, steps, gaps, rejected}}, "steps", "rejected", "episodes"}
  nlohmann::json stats();
  uint64_t rejected();

 private:
  struct PerActor {
    uint64_t batches = 0, steps = 0, gaps = 0, rejected = 0, next_sequence = 0;
  };
  void reject(PerActor& a, uint32_t actor, uint64_t steps, const std::string& what);

  FrameSpec spec_;
  std::mutex mu_;
  std::deque<foresight::msg::AgentStep> queue_;
  std::deque<foresight::msg::EpisodeSummary> episodes_;
  std::map<uint32_t, PerActor> actors_;
  uint64_t rejected_ = 0, steps_total_ = 0, episodes_total_ = 0;
};

}  // namespace foresight::learner_app
