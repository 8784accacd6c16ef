// The subcommands of foresight-predict. Each add_*() adds its subcommand to the program's parser,
// binding the options to state that the returned function keeps; main() calls that function when
// the subcommand was chosen. Bad input files throw (exit 1); bad options are usage errors (exit 2,
// foresight/common/cli.hpp).
#pragma once

#include "foresight/common/cli.hpp"

#include <functional>
#include <string>

namespace foresight::predictor {

using CommandRun = std::function<int()>;

CommandRun add_train_kinematic(CLI::App& app);  ///< cmd_train_kinematic.cpp
CommandRun add_chain_strip(CLI::App& app);      ///< cmd_chain_strip.cpp
CommandRun add_eval(CLI::App& app);             ///< cmd_eval.cpp
CommandRun add_fit_gp(CLI::App& app);           ///< cmd_fit_gp.cpp

/// The required --data option: one dataset folder written by `record`, or (`several`) a
/// comma-separated list of them.
inline CLI::Option* add_data_option(CLI::App& app, std::string& data, bool several) {
  return app.add_option("--data", data, several ? "dataset folders (record)" : "dataset folder (record)")
      ->required()
      ->type_name(several ? "DIR[,DIR...]" : "DIR");
}

/// --vehicles hv|av|all (default hv): which recorded vehicles a command uses (human drivers, AVs,
/// both).
inline CLI::Option* add_vehicles_option(CLI::App& app, std::string& vehicles) {
  vehicles = "hv";
  return cli::add_choice(app, "--vehicles", vehicles, {"hv", "av", "all"}, "which recorded vehicles: human drivers, AVs or all");
}

/// Whether a vehicle (an AV or not) belongs to the --vehicles selection.
inline bool vehicle_selected(const std::string& vehicles, bool is_av) {
  return vehicles == "all" || (vehicles == "av") == is_av;
}

}  // namespace foresight::predictor
