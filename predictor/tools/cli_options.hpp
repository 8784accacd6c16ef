// Option parsing shared by the foresight-predict subcommands: `--key value` pairs from argv[2]
// on, checked against the known keys; numbers parsed with their allowed range. Every problem is a
// std::invalid_argument whose message names the option (main() prints it and exits 1).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor::cli {

inline std::map<std::string, std::string> parse_options(int argc, char** argv, const std::vector<std::string>& known,
                                                 const std::vector<std::string>& required) {
  std::map<std::string, std::string> opt;
  for (int i = 2; i < argc; ++i) {
    const std::string s = argv[i];
    if (std::find(known.begin(), known.end(), s) == known.end()) {
      throw std::invalid_argument("unknown argument '" + s + "' (see --help)");
    }
    if (i + 1 >= argc) throw std::invalid_argument("option " + s + " needs a value");
    opt[s] = argv[++i];
  }
  for (const auto& r : required) {
    if (!opt.count(r)) throw std::invalid_argument("missing " + r + " (see --help)");
  }
  return opt;
}

inline long long parse_int(const std::map<std::string, std::string>& opt, const std::string& key, long long def,
                    long long lo, long long hi) {
  auto it = opt.find(key);
  if (it == opt.end()) return def;
  char* end = nullptr;
  const long long v = std::strtoll(it->second.c_str(), &end, 10);
  if (it->second.empty() || *end != '\0' || v < lo || v > hi) {
    throw std::invalid_argument(key + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "], got '" + it->second + "'");
  }
  return v;
}

inline double parse_double(const std::map<std::string, std::string>& opt, const std::string& key, double def) {
  auto it = opt.find(key);
  if (it == opt.end()) return def;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (it->second.empty() || *end != '\0' || !std::isfinite(v) || v <= 0) {
    throw std::invalid_argument(key + " must be a positive number, got '" + it->second + "'");
  }
  return v;
}

/// A comma-separated list ("a,b,c") as its non-empty items.
inline std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

/// --vehicles hv|av|all (default hv): which recorded vehicles a command uses (human drivers, AVs,
/// both).
inline std::string parse_vehicles(const std::map<std::string, std::string>& opt) {
  auto it = opt.find("--vehicles");
  const std::string v = it == opt.end() ? "hv" : it->second;
  if (v != "hv" && v != "av" && v != "all") {
    throw std::invalid_argument("--vehicles must be hv, av or all, got '" + v + "'");
  }
  return v;
}

/// Whether a vehicle (an AV or not) belongs to the parse_vehicles() selection.
inline bool vehicle_selected(const std::string& vehicles, bool is_av) {
  return vehicles == "all" || (vehicles == "av") == is_av;
}

}  // namespace foresight::predictor::cli
