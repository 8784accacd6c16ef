// The command-line conventions every Foresight program follows, on top of CLI11: one parser per
// program (subcommands where it has several modes), --help on the program and on each subcommand,
// boolean options as flags, numeric options whose allowed range is stated in plain numbers in the
// help and in the error, and one exit-code convention:
//
//   0  success, also a clean stop on SIGINT/SIGTERM (and --help)
//   1  error at run time or in an input file/config   -> "PROG: error: what" on stderr
//   2  usage error: unknown option, bad or missing option value, out-of-range number
//                                                     -> "PROG: error: what" and
//                                                        "Run with --help for more information."
//
// A program builds its CLI::App, binds options with the add_* helpers below, and hands the rest
// of main() to run_cli(), which parses and maps every failure to its code.
#pragma once

#include "foresight/common/config.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <iostream>
#include <limits>
#include <optional>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace foresight::cli {

constexpr int kExitOk = 0;
constexpr int kExitError = 1;
constexpr int kExitUsage = 2;
/// The fleet does not fit together: an actor whose observation, network or AV slots differ from
/// the learner's, a second learner on the domain, a checkpoint directory another learner holds.
constexpr int kExitConflict = 3;

/// The largest --seed any program takes: a readable limit far above any sweep's seed count.
constexpr long long kMaxSeed = 1000000000;

/// A usage problem found after parsing (options that contradict each other, a value that is only
/// wrong given another one): run_cli() reports it like a parse error, with exit code 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A conflict within the fleet (kExitConflict): run_cli() prints it and returns 3.
class ConflictError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A number as a person writes it: "60", "0.05", "-3.5", "1000000" (never "1.000000e+06").
inline std::string plain_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  if (x == std::floor(x) && std::fabs(x) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", x);
    return buf;
  }
  std::snprintf(buf, sizeof buf, "%.9f", x);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "0" || s == "-0") {  // below the 9 decimals: give the significant digits instead
    std::snprintf(buf, sizeof buf, "%.3g", x);
    return buf;
  }
  return s;
}

/// "an integer in [1, 64]"
inline std::string integer_range(long long lo, long long hi) {
  return "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

/// "a number in [0.05, 60]"
inline std::string number_range(double lo, double hi) {
  return "a number in [" + plain_number(lo) + ", " + plain_number(hi) + "]";
}

/// Parses all of `s` as a base-10 integer; false on anything else (empty, trailing text, overflow).
inline bool parse_integer(const std::string& s, long long* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return false;
  *out = v;
  return true;
}

/// Parses all of `s` as a finite number; false on anything else.
inline bool parse_number(const std::string& s, double* out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

/// A validator with no type suffix in the help (the range is in the option's own help text); its
/// message becomes "--opt: must be ..., got 'x'".
inline CLI::Validator integer_in(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        long long v = 0;
        if (parse_integer(s, &v) && v >= lo && v <= hi) return "";
        return "must be " + integer_range(lo, hi) + ", got '" + s + "'";
      },
      "");
}

inline CLI::Validator number_in(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        double v = 0;
        if (parse_number(s, &v) && v >= lo && v <= hi) return "";
        return "must be " + number_range(lo, hi) + ", got '" + s + "'";
      },
      "");
}

inline CLI::Validator one_of(const std::vector<std::string>& choices) {
  std::string list;
  for (size_t i = 0; i < choices.size(); ++i) list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
  return CLI::Validator(
      [choices, list](std::string& s) -> std::string {
        for (const auto& c : choices) {
          if (s == c) return "";
        }
        return "must be " + list + ", got '" + s + "'";
      },
      "");
}

/// An integer option in [lo, hi]; `value` holds the default, shown in the help.
template <typename T>
CLI::Option* add_integer(CLI::App& app, const std::string& name, T& value, long long lo, long long hi,
                         const std::string& help) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>, "add_integer binds an integer");
  return app.add_option(name, value, help + " (" + integer_range(lo, hi) + "; default " + std::to_string(value) + ")")
      ->type_name("INT")
      ->check(integer_in(lo, hi));
}

/// An integer option in [lo, hi] with no default (the caller tests Option::count()).
template <typename T>
CLI::Option* add_integer_opt(CLI::App& app, const std::string& name, T& value, long long lo, long long hi,
                             const std::string& help) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>, "add_integer_opt binds an integer");
  return app.add_option(name, value, help + " (" + integer_range(lo, hi) + ")")->type_name("INT")->check(integer_in(lo, hi));
}

/// A number option in [lo, hi]; `value` holds the default, shown in the help.
inline CLI::Option* add_number(CLI::App& app, const std::string& name, double& value, double lo, double hi,
                               const std::string& help) {
  return app.add_option(name, value, help + " (" + number_range(lo, hi) + "; default " + plain_number(value) + ")")
      ->type_name("NUM")
      ->check(number_in(lo, hi));
}

/// A number option in [lo, hi] with no default (the caller tests Option::count()).
inline CLI::Option* add_number_opt(CLI::App& app, const std::string& name, double& value, double lo, double hi,
                                   const std::string& help) {
  return app.add_option(name, value, help + " (" + number_range(lo, hi) + ")")->type_name("NUM")->check(number_in(lo, hi));
}

/// A word from a fixed list; `value` holds the default, shown in the help.
inline CLI::Option* add_choice(CLI::App& app, const std::string& name, std::string& value,
                               const std::vector<std::string>& choices, const std::string& help) {
  std::string list;
  for (size_t i = 0; i < choices.size(); ++i) list += (i == 0 ? "" : "|") + choices[i];
  return app.add_option(name, value, help + " (" + list + (value.empty() ? "" : "; default " + value) + ")")
      ->type_name("WORD")
      ->check(one_of(choices));
}

/// The "--config FILE.json" option (required unless `required` is false); read it in the body with
/// load_config(), so a missing or malformed file is a run-time error (exit 1), not a usage error.
inline CLI::Option* add_config(CLI::App& app, std::string& path, bool required = true,
                               const std::string& help = "experiment config (JSON)") {
  auto* opt = app.add_option("--config", path, help)->type_name("FILE.json");
  if (required) opt->required();
  return opt;
}

/// The JSON of a --config file (a ConfigError names a missing or malformed file).
inline nlohmann::json load_config(const std::string& path) { return load_json_file(path); }

/// A comma-separated list ("a,b,c") as its non-empty items.
inline std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    std::string item = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!item.empty()) out.push_back(std::move(item));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

/// Prints a usage error the project's way and returns 2.
inline int usage_error(const char* name, const std::string& what) {
  std::fprintf(stderr, "%s: error: %s\nRun with --help for more information.\n", name, what.c_str());
  return kExitUsage;
}

/// Help text on stdout, ending with a newline (CLI11 leaves none after a footer).
inline void print_help(const std::string& text) {
  std::cout << text;
  if (!text.empty() && text.back() != '\n') std::cout << '\n';
}

/// Parses argv into `app`. Returns no value when the program should go on, otherwise its exit code:
/// 0 after --help (the help of the program or of the chosen subcommand on stdout), 2 after a usage
/// error (reported on stderr). For a main() that cannot hand its body to run_cli().
inline std::optional<int> parse_args(const char* name, CLI::App& app, int argc, char** argv) {
  // A program of subcommands: name an unknown first word (CLI11 would only say one is required).
  const auto subcommands = app.get_subcommands([](const CLI::App*) { return true; });
  if (!subcommands.empty() && argc > 1 && argv[1][0] != '-') {
    std::string list;
    bool known = false;
    for (const CLI::App* c : subcommands) {
      known |= c->get_name() == argv[1];
      list += (list.empty() ? "" : ", ") + c->get_name();
    }
    if (!known) return usage_error(name, std::string("unknown command '") + argv[1] + "' (commands: " + list + ")");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    print_help(app.help());
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    print_help(app.help("", CLI::AppFormatMode::All));
    return kExitOk;
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << "\n";
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    return usage_error(name, e.what());
  }
  return std::nullopt;
}

/// A library's message as a person reads it: libtorch appends its C++ stack ("Exception raised
/// from ..."), which is cut.
inline std::string error_text(const std::string& what) {
  const size_t stack = what.find("Exception raised from");
  std::string text = stack == std::string::npos ? what : what.substr(0, stack);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

/// main() of a program: parse_args(), then `body`. A cli::UsageError from the body returns 2, a
/// cli::ConflictError 3, any other exception "NAME: error: what" and 1; otherwise body's own code.
inline int run_cli(const char* name, CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  if (const std::optional<int> code = parse_args(name, app, argc, argv)) return *code;
  try {
    return body();
  } catch (const UsageError& e) {
    return usage_error(name, e.what());
  } catch (const ConflictError& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return kExitConflict;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "%s: error: out of memory (is a size in the config or the input beyond this machine's memory?)\n", name);
    return kExitError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, error_text(e.what()).c_str());
    return kExitError;
  }
}

}  // namespace foresight::cli
