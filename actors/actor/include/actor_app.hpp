// The actor process as an application object (issue 24): its parts built from the fleet config —
// the environments, the decision policy, the DDS participant with the weights inbox, the
// transitions publisher in the followed learner's partition, the rate limiter's credit and the
// status reporter — and run() stepping them until stop(), a signal, --duration or --max-steps.
// actor_main.cpp reads the options and runs it.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace foresight::fleet {
struct FleetConfig;
}

namespace foresight::actor {

struct ActorOptions {
  int actor_id = 0;
  long long seed = -1;       ///< first episode seed; -1: 1000003 x actor id + 1000000007 x fleet.seed
  long long max_steps = -1;  ///< policy steps per env; -1: no limit
  double duration_s = 1e9;
  std::string stats_path;    ///< where run() writes what was sent at exit; empty: nowhere
};

class ActorApp {
 public:
  ActorApp(const fleet::FleetConfig& config, const ActorOptions& options);
  ~ActorApp();
  ActorApp(const ActorApp&) = delete;
  ActorApp& operator=(const ActorApp&) = delete;
  /// Steps the environments until stop(), a signal (install_stop_handlers), the duration or the
  /// step limit; drains what is held and writes the stats. Returns 0; throws cli::ConflictError when
  /// the learner's contract does not fit this actor (nothing was sent to it).
  int run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::actor
