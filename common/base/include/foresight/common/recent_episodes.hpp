// A window over the last N episodes: crash rate, mean distance travelled and actions masked by the
// safety prioritizer, for status lines,
// checkpoint records and the monitor.
#pragma once

#include <cstddef>
#include <deque>

namespace foresight {

class RecentEpisodes {
 public:
  explicit RecentEpisodes(size_t window) : window_(window) {}
  void add(bool crashed, double dt, double masked = 0) {
    items_.push_back({crashed, dt, masked});
    if (items_.size() > window_) items_.pop_front();
  }
  /// [%] of the window's episodes with a crash; 0 when empty.
  double crash_percent() const {
    double n = 0;
    for (const Item& i : items_) n += i.crashed;
    return items_.empty() ? 0 : 100.0 * n / static_cast<double>(items_.size());
  }
  /// [m] mean distance travelled; 0 when empty.
  double mean_dt() const {
    double s = 0;
    for (const Item& i : items_) s += i.dt;
    return items_.empty() ? 0 : s / static_cast<double>(items_.size());
  }
  /// Mean masked actions per episode; 0 when empty.
  double mean_masked() const {
    double s = 0;
    for (const Item& i : items_) s += i.masked;
    return items_.empty() ? 0 : s / static_cast<double>(items_.size());
  }

 private:
  size_t window_;
  struct Item {
    bool crashed;
    double dt, masked;
  };
  std::deque<Item> items_;
};

}  // namespace foresight
