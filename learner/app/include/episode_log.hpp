// Episode summaries on the learner side: the window behind the status line and the checkpoint
// record, and the CSV that the learning curve is drawn from (--episodes-log, appended, one line
// per episode, flushed as it goes; a write that fails is an error, not a silent gap).
#pragma once

#include "foresight/common/recent_episodes.hpp"

#include "foresightPubSubTypes.h"

#include <cstdint>
#include <cstdio>
#include <string>

namespace foresight::learner_app {

class EpisodeLog {
 public:
  /// `csv_path` empty: no file. Throws std::runtime_error if the file cannot be opened.
  explicit EpisodeLog(const std::string& csv_path, size_t window = 50);
  ~EpisodeLog();
  EpisodeLog(const EpisodeLog&) = delete;
  EpisodeLog& operator=(const EpisodeLog&) = delete;

  /// A CSV line that cannot be written (a full disk) is logged as an error, stops the file and
  /// is kept in failure(): training goes on to its final checkpoint, and the learner then exits
  /// non-zero naming the file. A summary with a non-finite DT or return is counted (non_finite())
  /// and ignored.
  void add(const foresight::msg::EpisodeSummary& e, double time_s, int64_t version, int64_t updates);
  /// Empty, or why the CSV is incomplete (the file and the system's error).
  const std::string& failure() const { return failure_; }
  const RecentEpisodes& recent() const { return recent_; }
  uint64_t non_finite() const { return non_finite_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  RecentEpisodes recent_;
  uint64_t non_finite_ = 0;
  std::string failure_;
  void fail(const char* what);
};

}  // namespace foresight::learner_app
