// What the learner tells others: the schedule (phase, training slot, epsilon, learner instance)
// and its 1 Hz status on DDS, the JSON stats file at exit, and the launcher's values of a checked
// config (--check-config).
#pragma once

#include "checkpointer.hpp"
#include "trainee.hpp"

#include "foresight/common/rejections.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/schedule.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace eprosima::fastdds::dds {
class DataWriter;
}

namespace foresight::learner_app {

learner::ScheduleConfig schedule_config(const fleet::FleetConfig& config);

class StatusReporter {
 public:
  /// A writer nullptr: that message is not written (the training loop's unit tests).
  StatusReporter(eprosima::fastdds::dds::DataWriter* schedule, eprosima::fastdds::dds::DataWriter* status, uint64_t instance);
  /// Schedules published so far (written or not).
  uint64_t schedules() const { return schedules_; }
  /// The schedule: phase, training slot, epsilon at the environment steps received, and with the
  /// rate limiter on the actors' grants.
  void publish_schedule(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version, double now);
  /// Publishes the schedule and logs the phase change.
  void phase_changed(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version, double now);
  /// Rate limiter on: the schedule again when the grants have moved and 20 ms have passed, so the
  /// actors' credit follows the learner's samples.
  void maybe_publish_grants(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version, double now);
  /// Once a second: rates, replay, loss, epsilon, version, rejections, recent episodes, the rate
  /// limiter's waiting; and the schedule again (late joiners also get it from TRANSIENT_LOCAL).
  /// `gaps`: batches lost on the way (Ingest::gaps). Returns whether it published.
  bool maybe_publish(double now, double uptime, const learner::SemiSequentialSchedule& s, const Trainee& t,
                     const RunProgress& p, const Rejections& rejected, double rate_wait_s, uint64_t gaps = 0);

 private:
  eprosima::fastdds::dds::DataWriter* schedule_;
  eprosima::fastdds::dds::DataWriter* status_;
  uint64_t instance_;  ///< new for every learner process
  double last_ = -1;
  int64_t last_updates_ = 0;
  uint64_t last_received_ = 0;
  double last_grants_ = -1;
  int64_t granted_ceiling_ = -1;
  uint64_t schedules_ = 0;
};

/// --check-config: {"actors", "duration_s", "max_episodes", "run_dir", "scenario", "approach", "safety",
/// "prediction", "rebalance"} on stdout; returns 0.
int print_launch_values(const fleet::FleetConfig& config);
/// --stats (empty path: nothing written): the ingest counters and the trainer's; returns 0.
int write_learner_stats(const std::string& path, nlohmann::json stats, const Trainee& t, const RunProgress& p);

}  // namespace foresight::learner_app
