// What the learner trains and from what: the approach's algorithm (algorithm.hpp: double DQN, or
// on-policy A2C), the replay that stores each frame once (in the bytes the actors sent), and the
// rate limiter that holds the samples drawn at learner.samples_per_insert per AV step received
// (or, with it off, within max_replay_ratio) for an algorithm that replays. VFN+P: the HPN trains
// alone for prediction.warmup_updates before the first VFN update (its samples count for the rate
// limiter), then beside the VFN.
#pragma once

#include "algorithm.hpp"
#include "hpn_trainee.hpp"
#include "ingest.hpp"

#include "foresight/common/random.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/rate_limiter.hpp"
#include "foresight/learner/replay_buffer.hpp"

#include <cstdint>
#include <memory>

namespace foresight::learner_app {

/// Refuses (ConfigError naming `path`, the key and the bytes) a replay whose memory need is beyond
/// 90 % of this machine's physical memory: the replay commits its pages as it fills, so such a
/// config passed --check-config and died of out-of-memory an hour later without naming the key.
void check_memory(const fleet::FleetConfig& config, const std::string& path);

class Trainee {
 public:
  explicit Trainee(const fleet::FleetConfig& config);
  /// Stores one received step (its frame as it arrived) of actor process `actor_instance`. A
  /// truncated step (the time limit) is stored as not terminal; a final observation completes it.
  /// Without the rate limiter nothing paces the actors: steps past fleet.max_env_steps are not
  /// stored (counted in `over_budget`), so no approach trains on more AV steps than the budget.
  void push(const foresight::msg::AgentStep& step, uint64_t actor_instance = 0, double now = 0);
  enum class Step { kNone, kHpnOnly, kUpdated };
  /// One update when the replay is filled past prefill and the rate limiter (or the replay ratio)
  /// allows: kUpdated for a VFN update, kHpnOnly for an HPN warm-up update, kNone if nothing ran.
  /// A non-finite loss is logged and skipped (nothing applied). A2C: when enough fresh samples
  /// are ready, fresh meaning at most a2c.max_policy_lag versions behind `policy_version` (the
  /// learner's current one).
  Step train_once(int64_t policy_version = 0);
  /// The last train_once() ran nothing because the rate limiter held the learner back (it is
  /// ahead of the data), not because the replay is still below the prefill.
  bool waiting_for_data() const { return waiting_; }
  /// The credit split over the actor processes, for the Schedule message (rate limiter on): what
  /// the rate limiter allows, and while the replay is below the prefill (a resumed learner starts
  /// with an empty replay but its checkpoint's counts) at least what fills it.
  learner::Grants grants(double now) const;
  /// The replay holds fewer sampleable transitions than the prefill (a resumed learner at first).
  bool below_prefill() const { return replay.sampleable() < static_cast<size_t>(prefill_); }
  /// Whether the VFN+P warm-up is over (always true without prediction).
  bool warmed_up() const;
  FrameSpec frame_spec() const;
  void log_start(const fleet::FleetConfig& config) const;
  /// The on-policy learner's counters for the --stats file ({} for DQN), and its log line ("").
  nlohmann::json algorithm_stats() const;
  std::string algorithm_summary() const;
  /// What the status shows as the replay: its transitions, capacity and rejected pushes, or the
  /// on-policy buffer's samples held (waiting and ready), a2c.buffer_capacity and rejected pushes.
  size_t held() const;
  size_t held_capacity() const;
  uint64_t rejected_steps() const;

  nets::NetworkShape shape;

  learner::ReplayBuffer replay;  ///< (unused by an on-policy algorithm)

 private:
  std::unique_ptr<Algorithm> algorithm_;

 public:
  learner::Trainer& trainer;
  std::unique_ptr<HpnTrainee> hpn;  ///< VFN+P: the HPN trained beside the VFN (null without prediction)
  uint64_t received = 0, sampled = 0, transitions_at_start = 0;
  /// AV steps received (real ones: not masked unsafe copies, not final observations), resumed ones
  /// included: the exploration schedule's clock and the rate limiter's inserts
  uint64_t env_steps = 0;
  uint64_t over_budget = 0;  ///< steps received past the budget without the rate limiter, not stored
  learner::RateLimiter limiter;
  double loss = 0;

 private:
  int prefill_, batch_size_, slots_, warmup_updates_;
  double max_replay_ratio_;
  bool waiting_ = false;
  learner::GrantBook grant_book_;
  std::string device_;
};

}  // namespace foresight::learner_app
