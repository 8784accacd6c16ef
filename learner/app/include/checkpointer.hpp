// The learner's checkpoints: periodic and final, with the run's progress (version, phase,
// transitions, recent crash rate and DT, config hash) in the record, announced on the checkpoints
// topic with what a reader on another host needs to pull one (version, updates, size, XXH3-64 of
// the file, the record, the learner instance; checkpoint_server.hpp serves them). The files
// themselves are the trainer's save_checkpoint (atomic, nets/checkpoint.hpp). A periodic save
// with nothing new since the last one (no update, no transition) is skipped.
#pragma once

#include "hpn_trainee.hpp"

#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/trainer.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace eprosima::fastdds::dds {
class DataWriter;
}

namespace foresight::learner_app {

/// What a checkpoint records of the run beside the networks.
struct RunProgress {
  int64_t version = 0;
  uint64_t phase = 0;
  uint64_t transitions = 0;
  uint64_t episodes = 0;  ///< episode summaries received, over every run of this checkpoint directory
  double train_s = 0;     ///< seconds of training behind the newest checkpoint, over every run (resumes add up)
  uint64_t env_steps = 0;  ///< AV steps received (real ones), over every run: the exploration clock, fleet.max_env_steps
  uint64_t samples = 0;    ///< transitions drawn for updates (VFN and HPN warm-up), over every run: the rate limiter's
  double recent_crash_percent = 0, recent_dt = 0, recent_masked = 0;
};

class Checkpointer {
 public:
  /// `run` is written into every record as it is (the approach and its safety section: what
  /// foresight-eval needs to run the checkpoint as it was trained).
  Checkpointer(learner::Trainer& trainer, std::string dir, double every_s, std::string scenario,
               uint64_t config_hash, eprosima::fastdds::dds::DataWriter* announcements, uint64_t instance,
               nlohmann::json run = {});
  /// VFN+P: the HPN is saved in the same checkpoint file, and a checkpoint resumes only with it.
  void also_hpn(HpnTrainee* hpn) { hpn_ = hpn; }
  /// Resumes the trainer from the newest valid checkpoint; its progress goes to `progress`.
  bool resume(RunProgress* progress);
  /// Saves when every_s has passed since the last save (or the start) and something changed.
  void maybe_save(double now, const RunProgress& p);
  /// Saves now; `why` goes to the log ("periodic", "final").
  void save(const char* why, const RunProgress& p);
  /// The greedy learning curve: every `every_env_steps` AV steps a checkpoint is also copied into
  /// `dir` (never pruned), for foresight-eval --checkpoint-dir DIR --updates N (deploy/curve.sh).
  void keep_curve(std::string dir, uint64_t every_env_steps);
  /// Saves and copies a curve checkpoint when p.env_steps has reached the next multiple.
  void maybe_curve(const RunProgress& p);
  /// The run's last checkpoint (after save("final")) joins the curve too: a budget in AV steps
  /// ends a few steps short of the next multiple, and the curve would miss its end.
  void final_curve(const RunProgress& p);

 private:
  learner::Trainer& trainer_;
  std::string dir_;
  nlohmann::json run_;
  double every_s_;
  double last_ = -1;
  std::string scenario_;
  uint64_t config_hash_;
  eprosima::fastdds::dds::DataWriter* announcements_;
  uint64_t instance_;
  HpnTrainee* hpn_ = nullptr;
  int64_t saved_updates_ = -1;  ///< what the newest checkpoint holds (resumed or saved)
  uint64_t saved_transitions_ = 0;
  void copy_to_curve(const RunProgress& p);
  std::string curve_dir_;
  uint64_t curve_every_ = 0, curve_next_ = 0;
  std::string last_saved_;  ///< the .json of the newest save
  void announce(const std::string& json_path, const RunProgress& p);
  learner::DqnTrainer& dqn();  ///< the trainer as the DQN (the HPN is checkpointed with it)
};

}  // namespace foresight::learner_app
