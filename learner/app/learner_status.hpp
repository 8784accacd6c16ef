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
  StatusReporter(eprosima::fastdds::dds::DataWriter* schedule, eprosima::fastdds::dds::DataWriter* status, uint64_t instance);
  void publish_schedule(const learner::SemiSequentialSchedule& s, int64_t updates, int64_t version);
  /// Publishes the schedule and logs the phase change.
  void phase_changed(const learner::SemiSequentialSchedule& s, int64_t updates, int64_t version);
  /// Once a second: rates, replay, loss, epsilon, version, rejections, recent episodes; and the
  /// schedule again (late joiners also get it from TRANSIENT_LOCAL).
  /// Returns whether it published.
  bool maybe_publish(double now, double uptime, const learner::SemiSequentialSchedule& s, const Trainee& t,
                     const RunProgress& p, const Rejections& rejected);

 private:
  eprosima::fastdds::dds::DataWriter* schedule_;
  eprosima::fastdds::dds::DataWriter* status_;
  uint64_t instance_;  ///< new for every learner process
  double last_ = -1;
  int64_t last_updates_ = 0;
  uint64_t last_received_ = 0;
};

/// --check-config: {"actors", "duration_s", "max_episodes", "run_dir", "scenario", "approach", "safety",
/// "prediction", "rebalance"} on stdout; returns 0.
int print_launch_values(const fleet::FleetConfig& config);
/// --stats (empty path: nothing written): the ingest counters and the trainer's; returns 0.
int write_learner_stats(const std::string& path, nlohmann::json stats, const Trainee& t, const RunProgress& p);

}  // namespace foresight::learner_app
