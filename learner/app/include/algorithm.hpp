// The learning algorithm of an approach behind one interface (issue 24): store what arrives,
// update, the weights and checkpoints (its Trainer), what the status and --stats show. Two
// families: off-policy double DQN, whose steps go into the replay and whose updates the rate
// limiter paces (Trainee holds the replay: the HPN of VFN+P trains from it too), and on-policy
// A2C (on_policy_trainee.hpp), which trains once on each fresh n-step sample. make_algorithm() is
// the one place that reads learner.algorithm.
#pragma once

#include "foresight/common/random.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/learner/trainer.hpp"

#include "foresightPubSubTypes.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <string>

namespace foresight::learner_app {

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  /// Weights, target, checkpoints.
  virtual learner::Trainer& trainer() = 0;
  /// Off-policy: its steps live in the replay, the rate limiter (or the replay ratio) paces its
  /// updates and the replay's prefill gates them. On-policy: none of that.
  virtual bool replays() const = 0;
  /// Stores one received step (its frame as it arrived; a truncated step as not terminal, a final
  /// observation completing it).
  virtual void store(const foresight::msg::AgentStep& step) = 0;
  /// One update when it has the data: true when it ran (a non-finite loss is logged and skipped,
  /// and counts as run for DQN: its batch was drawn). `policy_version`: the learner's current one
  /// (on-policy freshness).
  virtual bool update(int64_t policy_version, double* loss) = 0;
  /// What the status shows as the replay: transitions held, capacity, rejected pushes.
  virtual size_t held() const = 0;
  virtual size_t held_capacity() const = 0;
  virtual uint64_t rejected() const = 0;
  /// Its counters for the --stats file ({} when none) and its log line ("" when none).
  virtual nlohmann::json stats() const { return nlohmann::json::object(); }
  virtual std::string summary() const { return ""; }
  /// Its start-up log line ("" when none).
  virtual std::string describe(const fleet::FleetConfig& config) const = 0;
};

/// Whether `config`'s algorithm replays (what the replay's size and the rate limiter follow).
bool algorithm_replays(const fleet::FleetConfig& config);

/// The algorithm of `config` on `device`; an off-policy one stores into and samples from `replay`
/// (which must outlive it), with extras (K, predictions) when `with_extras`.
std::unique_ptr<Algorithm> make_algorithm(const fleet::FleetConfig& config, const nets::NetworkShape& shape,
                                          const std::string& device, learner::ReplayBuffer& replay, bool with_extras);

}  // namespace foresight::learner_app
