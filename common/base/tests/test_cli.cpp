// The command-line conventions of foresight/common/cli.hpp: exit codes, range messages, flags.
#include "foresight/common/cli.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace {

using foresight::cli::kExitError;
using foresight::cli::kExitOk;
using foresight::cli::kExitUsage;

/// Runs run_cli() on `args` (without the program name); keeps what it printed.
struct Outcome {
  int code = -1;
  std::string out;
  std::string err;
};

Outcome run(CLI::App& app, std::vector<std::string> args, const std::function<int()>& body) {
  args.insert(args.begin(), "prog");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  Outcome r;
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  r.code = foresight::cli::run_cli("prog", app, static_cast<int>(argv.size()), argv.data(), body);
  r.err = testing::internal::GetCapturedStderr();
  r.out = testing::internal::GetCapturedStdout();
  return r;
}

/// A program like foresight-sim: two subcommands with a flag, an integer and a number.
struct Prog {
  CLI::App app{"test program", "prog"};
  CLI::App* replay = nullptr;
  int steps = 600;
  double dt = 0.1;
  bool json = false;
  std::string fixture;

  Prog() {
    app.require_subcommand(1);
    replay = app.add_subcommand("replay", "replay a fixture");
    replay->add_option("fixture", fixture, "fixture file")->required();
    foresight::cli::add_integer(*replay, "--steps", steps, 1, 100000, "steps to run");
    foresight::cli::add_number(*replay, "--dt", dt, 0.05, 60, "step length [s]");
    replay->add_flag("--json", json, "print JSON");
  }
};

TEST(Cli, plainNumbersHaveNoExponent) {
  EXPECT_EQ(foresight::cli::plain_number(60), "60");
  EXPECT_EQ(foresight::cli::plain_number(0.05), "0.05");
  EXPECT_EQ(foresight::cli::plain_number(-3.5), "-3.5");
  EXPECT_EQ(foresight::cli::plain_number(1e6), "1000000");
  EXPECT_EQ(foresight::cli::number_range(0.05, 60), "a number in [0.05, 60]");
  EXPECT_EQ(foresight::cli::integer_range(1, 64), "an integer in [1, 64]");
}

TEST(Cli, parsesSubcommandOptionsAndFlags) {
  Prog p;
  const Outcome r = run(p.app, {"replay", "f.json", "--steps", "5", "--dt=0.5", "--json"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitOk) << r.err;
  EXPECT_EQ(p.fixture, "f.json");
  EXPECT_EQ(p.steps, 5);
  EXPECT_DOUBLE_EQ(p.dt, 0.5);
  EXPECT_TRUE(p.json);
}

TEST(Cli, defaultsStayWhenOptionsAreAbsent) {
  Prog p;
  EXPECT_EQ(run(p.app, {"replay", "f.json"}, [] { return 0; }).code, kExitOk);
  EXPECT_EQ(p.steps, 600);
  EXPECT_FALSE(p.json);
}

TEST(Cli, subcommandHelpExitsZeroAndNamesItsOptions) {
  Prog p;
  bool ran = false;
  const Outcome r = run(p.app, {"replay", "--help"}, [&] { return ran = true, 0; });
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_FALSE(ran);
  EXPECT_NE(r.out.find("--steps"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("an integer in [1, 100000]; default 600"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("a number in [0.05, 60]; default 0.1"), std::string::npos) << r.out;
}

TEST(Cli, unknownOptionIsUsageError) {
  Prog p;
  const Outcome r = run(p.app, {"replay", "f.json", "--bogus", "1"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_EQ(r.err.rfind("prog: error: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("--bogus"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Run with --help for more information."), std::string::npos) << r.err;
}

TEST(Cli, outOfRangeStatesTheRange) {
  Prog p;
  Outcome r = run(p.app, {"replay", "f.json", "--steps", "0"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--steps: must be an integer in [1, 100000], got '0'"), std::string::npos) << r.err;
  Prog q;
  r = run(q.app, {"replay", "f.json", "--dt", "abc"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--dt: must be a number in [0.05, 60], got 'abc'"), std::string::npos) << r.err;
}

TEST(Cli, flagTakesNoValue) {
  Prog p;
  // "--json 1": the 1 is an extra positional, not the flag's value.
  EXPECT_EQ(run(p.app, {"replay", "f.json", "--json", "1"}, [] { return 0; }).code, kExitUsage);
}

TEST(Cli, missingSubcommandOrPositionalIsUsageError) {
  Prog p;
  EXPECT_EQ(run(p.app, {}, [] { return 0; }).code, kExitUsage);
  Prog q;
  EXPECT_EQ(run(q.app, {"replay"}, [] { return 0; }).code, kExitUsage);
}

TEST(Cli, unknownCommandIsNamed) {
  Prog p;
  const Outcome r = run(p.app, {"fly"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("unknown command 'fly' (commands: replay)"), std::string::npos) << r.err;
}

TEST(Cli, bodyErrorsMapToTheirCodes) {
  Prog p;
  Outcome r = run(p.app, {"replay", "f.json"}, []() -> int { throw std::runtime_error("bad file"); });
  EXPECT_EQ(r.code, kExitError);
  EXPECT_EQ(r.err, "prog: error: bad file\n");
  Prog q;
  r = run(q.app, {"replay", "f.json"}, []() -> int { throw foresight::cli::UsageError("--a contradicts --b"); });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("Run with --help"), std::string::npos);
  Prog s;
  EXPECT_EQ(run(s.app, {"replay", "f.json"}, [] { return 7; }).code, 7);
}

TEST(Cli, choiceAndConfig) {
  CLI::App app{"t", "prog"};
  std::string vehicles = "hv";
  std::string config;
  foresight::cli::add_choice(app, "--vehicles", vehicles, {"hv", "av", "all"}, "which vehicles");
  foresight::cli::add_config(app, config);
  Outcome r = run(app, {"--vehicles", "xx", "--config", "c.json"}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--vehicles: must be hv, av or all, got 'xx'"), std::string::npos) << r.err;
  CLI::App app2{"t", "prog"};
  foresight::cli::add_config(app2, config);
  r = run(app2, {}, [] { return 0; });
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--config"), std::string::npos) << r.err;
  // A missing file is a run-time error, not a usage error.
  CLI::App app3{"t", "prog"};
  foresight::cli::add_config(app3, config);
  r = run(app3, {"--config", "/nonexistent/c.json"}, [&] {
    foresight::cli::load_config(config);
    return 0;
  });
  EXPECT_EQ(r.code, kExitError);
}

}  // namespace
