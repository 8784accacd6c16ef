// Small helpers shared by Foresight's long-running processes: a stop flag set by SIGINT/SIGTERM,
// a monotonic clock, the host name, and a command-line reader for "--key value" options.
#pragma once

#include "foresight/common/config.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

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

/// main() of a process: runs `body`, turning an exception into "NAME: error: what" and exit 1.
inline int run_main(const char* name, int (*body)(int, char**), int argc, char** argv) {
  try {
    return body(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return 1;
  }
}

/// "--key value" options; every key must be in `known`, each takes one value; "--help" is a flag.
class Options {
 public:
  /// Reads argv[first..]; arguments that do not start with "--" are collected as positional.
  Options(int argc, char** argv, const std::vector<std::string>& known, int first = 1) {
    for (int i = first; i < argc; ++i) {
      const std::string s = argv[i];
      if (s == "--help" || s == "-h") {
        help_ = true;
        continue;
      }
      if (s.rfind("--", 0) != 0) {
        positional_.push_back(s);
        continue;
      }
      bool ok = false;
      for (const auto& k : known) ok |= (k == s);
      if (!ok) throw std::invalid_argument("unknown option '" + s + "'");
      if (i + 1 >= argc) throw std::invalid_argument("option " + s + " needs a value");
      values_[s] = argv[++i];
    }
  }
  bool help() const { return help_; }
  const std::vector<std::string>& positional() const { return positional_; }
  /// Throws unless there are exactly `n` positional arguments.
  void expect_positional(size_t n, const std::string& what) const {
    if (positional_.size() > n) throw std::invalid_argument("unexpected argument '" + positional_[n] + "'");
    if (positional_.size() < n) throw std::invalid_argument("needs " + what);
  }
  bool has(const std::string& k) const { return values_.count(k) > 0; }
  std::string get(const std::string& k, const std::string& def = "") const {
    auto it = values_.find(k);
    return it == values_.end() ? def : it->second;
  }
  long integer(const std::string& k, long def, long lo, long hi) const {
    if (!has(k)) return def;
    const std::string v = get(k);
    size_t used = 0;
    long x = 0;
    try {
      x = std::stol(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v.size() || x < lo || x > hi) {
      throw std::invalid_argument(k + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                  "], got '" + v + "'");
    }
    return x;
  }
  double number(const std::string& k, double def, double lo, double hi) const {
    if (!has(k)) return def;
    const std::string v = get(k);
    size_t used = 0;
    double x = 0;
    try {
      x = std::stod(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v.size() || !(x >= lo && x <= hi)) {
      throw std::invalid_argument(k + " must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                  "], got '" + v + "'");
    }
    return x;
  }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  bool help_ = false;
};

/// The JSON of the required "--config FILE" option (a ConfigError names a missing or malformed
/// file); its path goes to `path`.
inline nlohmann::json required_config(const Options& opt, std::string* path) {
  if (!opt.has("--config")) throw std::invalid_argument("--config FILE.json is required");
  *path = opt.get("--config");
  return load_json_file(*path);
}

}  // namespace foresight
