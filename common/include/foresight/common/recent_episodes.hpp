// A window over the last N episodes: crash rate and mean distance travelled, for status lines,
// checkpoint records and the monitor.
#pragma once

#include <cstddef>
#include <deque>
#include <utility>

namespace foresight {

class RecentEpisodes {
 public:
  explicit RecentEpisodes(size_t window) : window_(window) {}
  void add(bool crashed, double dt) {
    items_.emplace_back(crashed, dt);
    if (items_.size() > window_) items_.pop_front();
  }
  /// [%] of the window's episodes with a crash; 0 when empty.
  double crash_percent() const {
    double n = 0;
    for (const auto& [c, d] : items_) n += c;
    return items_.empty() ? 0 : 100.0 * n / static_cast<double>(items_.size());
  }
  /// [m] mean distance travelled; 0 when empty.
  double mean_dt() const {
    double s = 0;
    for (const auto& [c, d] : items_) s += d;
    return items_.empty() ? 0 : s / static_cast<double>(items_.size());
  }

 private:
  size_t window_;
  std::deque<std::pair<bool, double>> items_;
};

}  // namespace foresight
