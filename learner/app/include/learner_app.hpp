// The learner process as an application object (issue 24): the checkpoint directory's lock, the
// trainee (networks, replay, rate limiter), the DDS participant that claims the domain, the
// intake in its own partition, the broadcaster, status, checkpointer and checkpoint server, and the
// training loop (training_loop.hpp) that run() drives until stop(), a signal or a limit.
// learner_main.cpp reads the options and runs it.
#pragma once

#include <memory>
#include <string>

namespace foresight::fleet {
struct FleetConfig;
}

namespace foresight::learner_app {

struct LearnerOptions {
  double duration_s = 1e9;
  long long max_updates = -1;   ///< -1: no limit
  long long max_episodes = -1;  ///< counting the resumed checkpoint's; -1: no limit
  std::string stats_path;       ///< what was received per actor and rejected, as JSON at exit
  std::string episodes_path;    ///< one CSV line per episode
};

class LearnerApp {
 public:
  /// Takes the checkpoint directory's lock (cli::ConflictError when another learner holds it),
  /// claims the domain and resumes the newest valid checkpoint.
  LearnerApp(const fleet::FleetConfig& config, const LearnerOptions& options);
  ~LearnerApp();
  LearnerApp(const LearnerApp&) = delete;
  LearnerApp& operator=(const LearnerApp&) = delete;
  /// Trains until stop(), a signal or a limit; the final checkpoint; the stats file. Its exit code.
  int run();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::learner_app
