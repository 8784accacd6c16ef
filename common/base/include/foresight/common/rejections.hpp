// Messages refused at a process's boundary, counted per reason (docs/reliability.md). The first
// refusal of each reason is always logged (a warning naming what was wrong); the counts go to the
// process's status ("reason=count ..."), the monitor and its final line. Not thread-safe: the
// owner holds its own lock.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace foresight {

class Rejections {
 public:
  /// `who` prefixes the log lines ("actor 3", "learner").
  explicit Rejections(std::string who) : who_(std::move(who)) {}
  /// Counts `n` refusals of `reason`; logs `what` if it is the first of that reason.
  void count(const std::string& reason, uint64_t n, const std::string& what);
  uint64_t of(const std::string& reason) const;
  uint64_t total() const { return total_; }
  const std::map<std::string, uint64_t>& by_reason() const { return by_reason_; }
  /// "reason=count reason=count", sorted by reason; empty when nothing was refused.
  std::string text() const;

 private:
  std::string who_;
  std::map<std::string, uint64_t> by_reason_;
  uint64_t total_ = 0;
};

}  // namespace foresight
