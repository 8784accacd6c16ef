#include "foresight/common/rejections.hpp"

#include "foresight/common/log.hpp"

namespace foresight {

void Rejections::count(const std::string& reason, uint64_t n, const std::string& what) {
  if (n == 0) return;
  uint64_t& c = by_reason_[reason];
  if (c == 0) log::warn(who_, ": refused ", what, " [", reason, "; the first of its kind is logged, all are counted]");
  c += n;
  total_ += n;
}

uint64_t Rejections::of(const std::string& reason) const {
  const auto it = by_reason_.find(reason);
  return it == by_reason_.end() ? 0 : it->second;
}

std::string Rejections::text() const {
  std::string s;
  for (const auto& [reason, n] : by_reason_) s += (s.empty() ? "" : " ") + reason + "=" + std::to_string(n);
  return s;
}

}  // namespace foresight
