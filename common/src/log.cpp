#include "foresight/common/log.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace foresight::log {

Level threshold() {
  static const Level level = [] {
    const char* env = std::getenv("FORESIGHT_LOG");
    if (!env) return Level::kInfo;
    if (!std::strcmp(env, "debug")) return Level::kDebug;
    if (!std::strcmp(env, "warn")) return Level::kWarn;
    if (!std::strcmp(env, "error")) return Level::kError;
    return Level::kInfo;
  }();
  return level;
}

void write(Level level, const std::string& message) {
  if (level < threshold()) return;
  static const auto start = std::chrono::steady_clock::now();
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  static const char* names[] = {"debug", "info", "warn", "error"};
  std::fprintf(stderr, "[%8.3f %s] %s\n", t, names[static_cast<int>(level)], message.c_str());
}

}  // namespace foresight::log
