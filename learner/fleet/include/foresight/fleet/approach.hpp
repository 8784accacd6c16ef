// The paper's approaches as presets of the fleet config (key "approach"). A preset is a set of
// config values — the network, the learning algorithm, the inputs, the safety prioritizer and its
// look-ahead, the replay's re-balancing — written into the config where the file does not give
// them; a value the file gives wins (and is logged as an override). Nothing in the processes
// branches on the approach's name: they read the resulting config values. docs/approaches.md has
// the table.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace foresight::fleet {

struct ApproachPreset {
  std::string name;         ///< the config value, e.g. "vfn"
  std::string paper_name;   ///< as in the paper's Table III, e.g. "VFN"
  std::string network;      ///< conv3d | conv2d
  std::string algorithm;    ///< dqn | ddqn | a2c
  std::string inputs;       ///< current frame | history | history+predicted
  std::string look_ahead;   ///< the safety prioritizer's look-ahead, "" = no prioritizer
  bool implemented = false; ///< false: reading a config with it is a ConfigError naming the issue
  std::string missing;      ///< what is not built yet (when not implemented)
  nlohmann::json values;    ///< the config values the preset sets (same layout as the file)
};

/// Every approach of the paper's comparison, in the paper's order.
const std::vector<ApproachPreset>& approach_presets();
std::vector<std::string> approach_names();
/// Throws std::invalid_argument for an unknown name.
const ApproachPreset& approach_preset(const std::string& name);
/// The one approach table for the tools outside C++ (`foresight-learner --list-approaches`: the
/// experiment and, through its plan, the report): {"approaches": [{name, paper_name, network,
/// algorithm, inputs, look_ahead ("off": none)}, ...] in the paper's order, "scenarios": [...],
/// "behaviours": [...]} (the names a fleet config accepts).
nlohmann::json approach_table();
/// The approach a config without the key trains: the paper's method as far as it is built.
constexpr const char* kDefaultApproach = "vfn";

/// Writes the preset's values into `root` where it has none; returns the dotted keys the file
/// set to another value than the preset's (overrides), for a log line.
std::vector<std::string> apply_approach_preset(const ApproachPreset& preset, nlohmann::json* root);

}  // namespace foresight::fleet
