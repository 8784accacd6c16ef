// Small helpers shared by Foresight's long-running processes: a stop flag set by SIGINT/SIGTERM,
// a monotonic clock, pacing, and the host name. Command lines: common/cli.hpp.
#pragma once

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <functional>
#include <string>

#include <unistd.h>

namespace foresight {

inline std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

inline void install_stop_handlers() {
  auto handler = [](int) { stop_requested().store(true); };
  std::signal(SIGINT, handler);
  std::signal(SIGTERM, handler);
}

inline double monotonic_seconds() {
  static const auto start = std::chrono::steady_clock::now();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Sleeps so that `done` steps started at `t0` take at least done / per_s seconds (per_s <= 0:
/// no pacing); at most 1 s at a time.
inline void pace(double per_s, double t0, long long done) {
  if (per_s <= 0) return;
  const double wait = t0 + static_cast<double>(done) / per_s - monotonic_seconds();
  if (wait > 0) usleep(static_cast<useconds_t>((wait < 1.0 ? wait : 1.0) * 1e6));
}

inline std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

/// A number for this process that another one (a restarted process, another host) does not draw,
/// never 0 (0 means "none" in the messages): the wall clock in nanoseconds, the pid and the host
/// name, mixed (splitmix64). The learner's instance, an actor's instance, a pull's requester.
inline uint64_t new_process_instance() {
  uint64_t x = static_cast<uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()) ^
               (static_cast<uint64_t>(getpid()) << 40) ^ std::hash<std::string>{}(host_name());
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x == 0 ? 1 : x;
}

}  // namespace foresight
