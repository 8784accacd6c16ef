// foresight-monitor's page (--http-port, issue 26; docs/distributed.md "The fleet in a browser"):
// the parts that hold what the page shows, each bounded, and the JSON it reads. The HTTP server
// itself is in monitor.cpp (cpp-httplib); the page is page.html, embedded at build time.
//   GET /                 the page
//   GET /chart.js         Chart.js from Debian's libjs-chart.js (the page's charts)
//   GET /api/fleet        the processes, as one line of --json
//   GET /api/history      the run's series: throughput, updates/s, loss, recent C and DT
//   GET /api/av?actor=A&slot=S   the newest view of that AV (and a watch request to its actor)
//   GET /api/watch        the views received so far (what watching costs the fleet)
//   GET /api/checkpoints  the learner's announced checkpoints and the evaluations in --eval-dir
//   GET /metrics          the Prometheus exposition (prometheus.hpp)
#pragma once

#include "prometheus.hpp"

#include "foresightPubSubTypes.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace foresight::monitor {

/// Stores `value` under `key` at `time` in a map of (value, time) that holds at most `max`
/// entries: a new key in a full map first pushes out the entry heard longest ago (forged
/// processes or actors cannot grow the monitor).
template <typename Map, typename Key, typename Value>
void put_bounded(Map* map, const Key& key, const Value& value, double time, size_t max) {
  if (map->size() >= max && map->find(key) == map->end()) {
    auto oldest = map->begin();
    for (auto it = map->begin(); it != map->end(); ++it)
      if (it->second.second < oldest->second.second) oldest = it;
    map->erase(oldest);
  }
  (*map)[key] = {value, time};
}

/// One process as --json prints it (and /api/fleet serves it).
nlohmann::json process_json(const ProcessRow& row);
/// {"time": seconds since the monitor started, "processes": [...]}: one line of --json.
nlohmann::json fleet_json(const std::vector<ProcessRow>& rows, double time);

/// The run's series, one point per refresh: at most kMaxPoints; when full, every other point
/// goes (the resolution halves), so that a page open for days reads a bounded, whole-run history.
class FleetHistory {
 public:
  static constexpr size_t kMaxPoints = 2048;
  void add(double time, const std::vector<ProcessRow>& rows);
  nlohmann::json to_json() const;
  size_t size() const;

 private:
  struct Point {
    double t, env_steps_per_s, updates_per_s, loss, crash_percent, dt, hpn_loss, hpn_validation_loss, replay;
  };
  mutable std::mutex mu_;
  std::vector<Point> points_;
};

/// The newest AvView of each (actor, slot): at most kMaxViews (the oldest goes), each checked
/// against its own sizes; a malformed one is counted and dropped.
class ViewStore {
 public:
  static constexpr size_t kMaxViews = 64;
  static constexpr size_t kMaxFrameBytes = 4u << 20;
  /// Keeps `v` as the newest of its AV at `now`; false (and counted) when its sizes do not add up.
  bool add(const msg::AvView& v, double now);
  /// The view as the page reads it; nullopt-like {"waiting": true} when none has arrived.
  nlohmann::json view_json(uint32_t actor, uint32_t slot, double now) const;
  uint64_t rejected() const;
  /// {"views_received", "views_rejected", "views": [{actor, slot, age_s}]} (GET /api/watch).
  nlohmann::json stats_json(double now) const;

 private:
  mutable std::mutex mu_;
  std::map<std::pair<uint32_t, uint32_t>, std::pair<msg::AvView, double>> views_;
  uint64_t received_ = 0, rejected_ = 0;
};

/// Why `v` is malformed ("" when it is not): frame sizes against channels x height x width,
/// predicted and arrived against M frames, per-action fields against 5 actions.
std::string view_problem(const msg::AvView& v);

/// The checkpoints the learner announced (the newest kMaxCheckpoints versions) and the
/// foresight-eval --json outputs in a folder, matched by the checkpoint's version.
class CheckpointBoard {
 public:
  static constexpr size_t kMaxCheckpoints = 256;
  static constexpr size_t kMaxEvalFiles = 256;
  static constexpr uintmax_t kMaxEvalFileBytes = 8u << 20;
  explicit CheckpointBoard(std::string eval_dir) : eval_dir_(std::move(eval_dir)) {}
  void add(const msg::CheckpointAnnouncement& a);
  /// {"eval_dir", "checkpoints": [{version, updates, crash_percent, dt, size_bytes, evaluations}],
  ///  "evaluations_without_checkpoint": [...], "eval_errors": [{file, error}]}. The folder is read
  /// at each call; JSON files that are not evaluations (no "rows": a run folder's stats) are
  /// skipped, files that are not JSON named in eval_errors.
  nlohmann::json to_json() const;

 private:
  std::string eval_dir_;
  mutable std::mutex mu_;
  std::map<int64_t, msg::CheckpointAnnouncement> announced_;
};

/// The page (page.html, embedded by CMake).
const char* page_html();

}  // namespace foresight::monitor
