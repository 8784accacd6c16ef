// Validated configuration sections. Every reader states the type, default and allowed range of a
// key; a wrong type, an out-of-range value or a key nobody asked for is a ConfigError that names
// the file, the dotted key path and what was allowed. Defaults live next to the reader call, so
// the code that consumes a value is also its documentation.
#pragma once

#include <nlohmann/json.hpp>

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads a JSON file; a missing file or a syntax error is a ConfigError naming the file.
nlohmann::json load_json_file(const std::string& path);

/// The deepest nesting of arrays and objects any Foresight JSON input may have: a config or a
/// checkpoint record is a few levels deep; a deeper document is refused before it is parsed (a
/// 100,000-deep value would overflow the stack while building or hashing it).
inline constexpr int kMaxJsonDepth = 64;

/// Parses `text` (from `source`, named in errors) as JSON: ConfigError for malformed JSON or for
/// nesting deeper than kMaxJsonDepth.
nlohmann::json parse_json_bounded(const std::string& text, const std::string& source);

class ConfigSection {
 public:
  /// `file` names the source in error messages; `path` is the dotted prefix of this section.
  ConfigSection(const nlohmann::json* node, std::string file, std::string path = "");

  double number(const std::string& key, double def, double lo, double hi);
  int integer(const std::string& key, int def, int lo, int hi);
  bool boolean(const std::string& key, bool def);
  /// Any non-empty string (paths, names).
  std::string text(const std::string& key, const std::string& def);
  std::string choice(const std::string& key, const std::string& def, const std::vector<std::string>& allowed);
  std::vector<double> numbers(const std::string& key, const std::vector<double>& def, double lo, double hi);
  /// A non-empty array of strings, each one of `allowed`.
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& def,
                                   const std::vector<std::string>& allowed);
  /// A key named with its unit (`key`, e.g. "duration_s", "speed_limit_m_per_s"): `old_key`, its
  /// name before the unit convention, is still read, with a warning naming the new one; both
  /// given is an error.
  double number(const std::string& key, const std::string& old_key, double def, double lo, double hi);
  int integer(const std::string& key, const std::string& old_key, int def, int lo, int hi);
  std::vector<double> numbers(const std::string& key, const std::string& old_key, const std::vector<double>& def, double lo,
                              double hi);
  /// The name a renamed key is given under in this section: `old_key` when only it is given
  /// (warned once here), else `key` (throws when both are).
  std::string given_name(const std::string& key, const std::string& old_key);
  /// A nested section; an absent key gives an empty section (all defaults).
  ConfigSection section(const std::string& key);
  bool has(const std::string& key) const;
  /// Accepts `key` without reading it (it belongs to another reader of the same file).
  void mark_used(const std::string& key) { used_.insert(key); }

  /// Throws if the section holds keys that no reader consumed (typos).
  void finish() const;

  const std::string& file() const { return file_; }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  /// Throws ConfigError "FILE: key 'PATH.KEY': what".
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  const nlohmann::json* get(const std::string& key);

  const nlohmann::json* node_;
  std::string file_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace foresight
