#include "foresight/common/config.hpp"

#include "foresight/common/log.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace foresight {

nlohmann::json parse_json_bounded(const std::string& text, const std::string& source) {
  // one pass over the text, outside strings, before the recursive parts of nlohmann see it
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw ConfigError(source + ": JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels (at byte " +
                          std::to_string(i) + ")");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // syntax, and numbers beyond a double (out_of_range)
    throw ConfigError(source + ": malformed JSON: " + e.what());
  }
}

nlohmann::json load_json_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": is a directory, not a JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read file");
  return parse_json_bounded(text.str(), path);
}

ConfigSection::ConfigSection(const nlohmann::json* node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {
  if (node_ && !node_->is_object()) {
    throw ConfigError(file_ + ": '" + (path_.empty() ? std::string("<root>") : path_) + "' must be an object");
  }
}

void ConfigSection::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(file_ + ": key '" + key_path(key) + "': " + what);
}

const nlohmann::json* ConfigSection::get(const std::string& key) {
  used_.insert(key);
  if (!node_) return nullptr;
  auto it = node_->find(key);
  return it == node_->end() ? nullptr : &*it;
}

bool ConfigSection::has(const std::string& key) const { return node_ && node_->contains(key); }

static std::string range_text(double lo, double hi) {
  std::ostringstream s;
  s << "[" << lo << ", " << hi << "]";
  return s.str();
}

std::string ConfigSection::given_name(const std::string& key, const std::string& old_key) {
  if (!has(old_key)) return key;
  if (has(key)) fail(old_key, "given together with its new name '" + key + "': keep only '" + key + "'");
  log::warn(file_, ": key '", key_path(old_key), "' is now '", key_path(key), "'; reading it");
  return old_key;
}

double ConfigSection::number(const std::string& key, const std::string& old_key, double def, double lo, double hi) {
  return number(given_name(key, old_key), def, lo, hi);
}

int ConfigSection::integer(const std::string& key, const std::string& old_key, int def, int lo, int hi) {
  return integer(given_name(key, old_key), def, lo, hi);
}

std::vector<double> ConfigSection::numbers(const std::string& key, const std::string& old_key, const std::vector<double>& def,
                                           double lo, double hi) {
  return numbers(given_name(key, old_key), def, lo, hi);
}

double ConfigSection::number(const std::string& key, double def, double lo, double hi) {
  const auto* v = get(key);
  if (!v) return def;
  if (!v->is_number()) fail(key, "expected a number in " + range_text(lo, hi) + ", got " + v->dump());
  const double x = v->get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    fail(key, "value " + v->dump() + " is outside the allowed range " + range_text(lo, hi));
  }
  return x;
}

int ConfigSection::integer(const std::string& key, int def, int lo, int hi) {
  const auto* v = get(key);
  if (!v) return def;
  if (!v->is_number_integer()) fail(key, "expected an integer in " + range_text(lo, hi) + ", got " + v->dump());
  // an unsigned value above LLONG_MAX would wrap in get<long long>() (found by tests/fuzz/fuzz_config)
  if (v->is_number_unsigned() && v->get<unsigned long long>() > static_cast<unsigned long long>(hi))
    fail(key, "value " + v->dump() + " is outside the allowed range " + range_text(lo, hi));
  const long long x = v->get<long long>();
  if (x < lo || x > hi) fail(key, "value " + v->dump() + " is outside the allowed range " + range_text(lo, hi));
  return static_cast<int>(x);
}

bool ConfigSection::boolean(const std::string& key, bool def) {
  const auto* v = get(key);
  if (!v) return def;
  if (!v->is_boolean()) fail(key, "expected true or false, got " + v->dump());
  return v->get<bool>();
}

std::string ConfigSection::text(const std::string& key, const std::string& def) {
  const auto* v = get(key);
  if (!v) return def;
  if (!v->is_string() || v->get<std::string>().empty()) fail(key, "expected a non-empty string, got " + v->dump());
  return v->get<std::string>();
}

std::string ConfigSection::choice(const std::string& key, const std::string& def,
                                  const std::vector<std::string>& allowed) {
  const auto* v = get(key);
  std::string options;
  for (const auto& a : allowed) options += (options.empty() ? "" : ", ") + a;
  if (!v) return def;
  if (!v->is_string()) fail(key, "expected one of {" + options + "}, got " + v->dump());
  const auto s = v->get<std::string>();
  for (const auto& a : allowed) {
    if (a == s) return s;
  }
  fail(key, "'" + s + "' is not one of {" + options + "}");
}

std::vector<std::string> ConfigSection::strings(const std::string& key, const std::vector<std::string>& def,
                                               const std::vector<std::string>& allowed) {
  const auto* v = get(key);
  std::string options;
  for (const auto& a : allowed) options += (options.empty() ? "" : ", ") + a;
  if (!v) return def;
  if (!v->is_array() || v->empty()) fail(key, "expected a non-empty array of names from {" + options + "}");
  std::vector<std::string> out;
  for (const auto& e : *v) {
    if (!e.is_string() || std::find(allowed.begin(), allowed.end(), e.get<std::string>()) == allowed.end())
      fail(key, e.dump() + " is not one of {" + options + "}");
    out.push_back(e.get<std::string>());
  }
  return out;
}

std::vector<double> ConfigSection::numbers(const std::string& key, const std::vector<double>& def, double lo,
                                           double hi) {
  const auto* v = get(key);
  if (!v) return def;
  if (!v->is_array() || v->empty()) fail(key, "expected a non-empty array of numbers in " + range_text(lo, hi));
  std::vector<double> out;
  for (const auto& e : *v) {
    if (!e.is_number()) fail(key, "expected numbers, got " + e.dump());
    const double x = e.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi) {
      fail(key, "element " + e.dump() + " is outside the allowed range " + range_text(lo, hi));
    }
    out.push_back(x);
  }
  return out;
}

ConfigSection ConfigSection::section(const std::string& key) {
  const auto* v = get(key);
  if (v && !v->is_object()) fail(key, "expected an object, got " + v->dump());
  return ConfigSection(v, file_, key_path(key));
}

void ConfigSection::finish() const {
  if (!node_) return;
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    if (!used_.count(it.key())) {
      std::string known;
      for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
      throw ConfigError(file_ + ": unknown key '" + key_path(it.key()) + "' (known keys here: " + known + ")");
    }
  }
}

}  // namespace foresight
