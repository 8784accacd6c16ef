// The fleet as Prometheus metrics: what foresight-monitor serves on GET /metrics
// (--prometheus-port), in the text exposition format 0.0.4. Only the rendering is here, so that
// it is testable without HTTP; monitor.cpp serves it (cpp-httplib). Every family has one HELP and
// one TYPE line; names start with foresight_ and carry their unit; each process's series are
// labelled role, host, pid (and actor for actors). docs/distributed.md "Metrics for Prometheus"
// lists the families.
#pragma once

#include "foresightPubSubTypes.h"

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace foresight::monitor {

/// A process unheard for longer than this is silent: foresight_up 0, "(silent)" in the table.
constexpr double kSilentAfterS = 5.0;

/// One process as the monitor last heard it.
struct ProcessRow {
  foresight::msg::ProcessStatus status;
  double age_s = 0;  ///< seconds since its last status
};

/// A label value escaped for the exposition format: backslash, double quote and newline.
std::string escape_label_value(const std::string& value);

/// A sample value as the exposition format writes it: the shortest decimal that reads back the
/// same double, NaN, +Inf or -Inf.
std::string format_value(double v);

/// Rejections::text() read back: "reason=count reason=count" as reason -> count; malformed parts
/// are skipped, a reason given twice keeps the larger count.
std::map<std::string, uint64_t> parse_rejections(const std::string& text);

class PrometheusExporter {
 public:
  /// The exposition of `rows`. A silent process keeps foresight_up 0, its age and its counters;
  /// its gauges (rates, loss, ...) are left out, so that a dead actor's last rate does not count
  /// in a sum. Counters never go backwards within one series (role, host, pid, ...): a status
  /// sample that arrives out of order (status is BEST_EFFORT) repeats the highest value seen.
  /// Thread-safe.
  std::string render(const std::vector<ProcessRow>& rows);

 private:
  std::mutex mu_;
  std::map<std::string, double> highest_;  ///< counter series (name + labels) -> highest value served
};

}  // namespace foresight::monitor
