// The learner's training loop (paper Algorithm 4, the learner's side), without DDS of its own: it
// drains the intake into the trainee, trains (the HPN's warm-up, then VFN updates within the rate
// limiter), moves the semi-sequential schedule and publishes weights, schedules, statuses and
// announcements through the parts it is given, saves checkpoints and learning-curve points, and
// ends on stop(), a stop signal, a limit or the step budget, with a final checkpoint.
// learner_main.cpp makes the parts and binds them to DDS; the unit tests give them no writers
// (tests/unit/test_process_parts.cpp, LearnerLoop.*).
#pragma once

#include "checkpointer.hpp"
#include "episode_log.hpp"
#include "ingest.hpp"
#include "learner_status.hpp"
#include "trainee.hpp"
#include "weight_broadcaster.hpp"

#include "foresight/learner/schedule.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <vector>

namespace foresight::learner_app {

struct LoopLimits {
  double duration_s = 1e9;       ///< seconds of training in this run
  long long max_updates = -1;    ///< -1: no limit
  long long max_episodes = -1;   ///< episodes received over every run of the checkpoint directory; -1: no limit
  long long max_env_steps = 0;   ///< fleet.max_env_steps (the rate limiter's budget; only named in the log here)
};

class TrainingLoop {
 public:
  enum class Ended { kStopped, kDuration, kUpdates, kEpisodes, kStepBudget };
  /// What the loop drives. `announce(version, hpn_version, max_weights_bytes)` publishes the
  /// learner's announcement (empty: none).
  struct Parts {
    Trainee& trainee;
    Ingest& ingest;
    WeightBroadcaster& weights;
    StatusReporter& status;
    Checkpointer& checkpoints;
    learner::SemiSequentialSchedule& schedule;
    EpisodeLog& episodes;
    std::function<void(int64_t, int64_t, uint64_t)> announce;
  };
  /// `progress`: what the resumed checkpoint says (Checkpointer::resume), carried on by the loop.
  TrainingLoop(Parts parts, RunProgress& progress, LoopLimits limits);

  /// The first broadcast: the announcement, online and frozen weights, the HPN's when due, the schedule.
  void broadcast_first();
  /// Trains until stop(), a stop signal (stop_requested()), a limit or the step budget; then takes
  /// what is still queued and writes the final checkpoint and curve point. Returns why it ended.
  Ended run();
  /// Ends run() at its next iteration (any thread).
  void stop() { stop_ = true; }
  /// Seconds the learner waited on the rate limiter for data (ahead of the actors).
  double rate_wait_s() const { return rate_wait_s_; }

 private:
  void take_queued();
  bool should_end(Ended* why) const;  ///< true (and why) once stop(), a signal, a limit or the budget ends the run
  void train_step();

  Parts p_;
  RunProgress& progress_;
  LoopLimits limits_;
  std::atomic<bool> stop_{false};
  double t0_ = 0, train_s_at_start_ = 0, rate_wait_s_ = 0;
  bool steps_spent_ = false;
  std::vector<foresight::msg::EpisodeSummary> new_episodes_;
};

}  // namespace foresight::learner_app
