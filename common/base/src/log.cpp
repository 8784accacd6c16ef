#include "foresight/common/log.hpp"
#include "foresight/common/printable.hpp"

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

std::string printable(const std::string& text, size_t max_bytes) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  const size_t n = text.size() < max_bytes ? text.size() : max_bytes;
  out.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  if (n < text.size()) out += "...";
  return out;
}

}  // namespace foresight::log
