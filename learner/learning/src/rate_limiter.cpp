#include "foresight/learner/rate_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>

namespace foresight::learner {

RateLimiter::RateLimiter(const RateLimiterConfig& c) : config_(c) {
  if (!(c.samples_per_insert >= 0) || c.min_size_to_sample < 1 || !(c.tolerance >= 0) || c.max_inserts < 0 ||
      c.budget_slack < 0)
    throw std::invalid_argument("RateLimiter: samples_per_insert and tolerance must be >= 0, min_size_to_sample >= 1, "
                                "max_inserts >= 0");
}

bool RateLimiter::can_sample(int batch) const {
  if (inserts_ < config_.min_size_to_sample) return false;
  if (!enabled()) return true;
  const double diff =
      config_.samples_per_insert * static_cast<double>(inserts_ - config_.min_size_to_sample) - static_cast<double>(samples_);
  return diff - batch >= -config_.tolerance;
}

int64_t RateLimiter::ceiling() const {
  const int64_t cap = config_.max_inserts > 0 ? config_.max_inserts : std::numeric_limits<int64_t>::max();
  if (!enabled()) return cap;
  // the largest I with spi * (I - min) - samples <= tolerance
  const double extra = std::floor((static_cast<double>(samples_) + config_.tolerance) / config_.samples_per_insert);
  const double c = static_cast<double>(config_.min_size_to_sample) + std::max(0.0, extra);
  return c >= static_cast<double>(cap) ? cap : std::min(cap, static_cast<int64_t>(c));
}

int64_t RateLimiter::credit() const { return std::max<int64_t>(0, ceiling() - inserts_); }

double RateLimiter::ratio() const {
  const int64_t after = inserts_ - config_.min_size_to_sample;
  return after > 0 ? static_cast<double>(samples_) / static_cast<double>(after) : 0.0;
}

void GrantBook::received(uint64_t instance, uint64_t n, double now) {
  if (senders_.size() >= kMaxSenders && senders_.find(instance) == senders_.end()) {
    for (auto it = senders_.begin(); it != senders_.end();) it = now - it->second.last > active_s_ ? senders_.erase(it) : std::next(it);
    if (senders_.size() >= kMaxSenders) {  // all active: the one heard from longest ago goes
      auto oldest = senders_.begin();
      for (auto it = senders_.begin(); it != senders_.end(); ++it)
        if (it->second.last < oldest->second.last) oldest = it;
      senders_.erase(oldest);
    }
  }
  Sender& s = senders_[instance];
  s.received += n;
  s.last = now;
}

size_t GrantBook::active(double now) const {
  size_t n = 0;
  for (const auto& [id, s] : senders_) n += now - s.last <= active_s_ ? 1 : 0;
  return n;
}

Grants GrantBook::grants(int64_t credit, double now) const {
  Grants g;
  const size_t n = active(now);
  const uint64_t left = static_cast<uint64_t>(std::max<int64_t>(0, credit));
  const uint64_t share = left / std::max<size_t>(1, n);
  g.newcomer = left / (n + 1);
  for (const auto& [id, s] : senders_) {
    if (now - s.last > active_s_) continue;  // gone quiet: it counts as a newcomer again if it returns
    g.instances.push_back(id);
    g.ceilings.push_back(s.received + share);
  }
  return g;
}

}  // namespace foresight::learner
