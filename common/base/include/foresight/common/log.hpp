// Minimal leveled logging to stderr with a monotonic timestamp. Progress output of long jobs goes
// through here so that tests and scripts can silence it with FORESIGHT_LOG=warn.
#pragma once

#include <sstream>
#include <string>

namespace foresight::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

/// Level from the FORESIGHT_LOG environment variable (debug|info|warn|error), default info.
Level threshold();
void write(Level level, const std::string& message);

template <typename... Args>
void info(const Args&... args) {
  if (threshold() > Level::kInfo) return;
  std::ostringstream s;
  (s << ... << args);
  write(Level::kInfo, s.str());
}
template <typename... Args>
void warn(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  write(Level::kWarn, s.str());
}
template <typename... Args>
void error(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  write(Level::kError, s.str());
}

}  // namespace foresight::log
