#include "foresight/fleet/approach.hpp"

#include "foresight/sim/scenario.hpp"

#include <stdexcept>

namespace foresight::fleet {
namespace {

using json = nlohmann::json;

/// The network and algorithm of an approach, with the values every DQN preset shares.
json dqn_values(const char* network, bool double_dqn, double crash_share) {
  return json{{"network", network},
              {"algorithm", "dqn"},
              {"dqn", {{"double_dqn", double_dqn}}},
              {"rebalance", {{"crash_share", crash_share}}}};
}

std::vector<ApproachPreset> make_presets() {
  std::vector<ApproachPreset> p;
  p.push_back({"conv2d-dqn", "Conv2D+DQN", "conv2d", "dqn", "current frame", "", true, "",
               json{{"learner", dqn_values("conv2d", false, 0.0)}, {"safety", {{"enabled", false}}}}});
  // On-policy: every AV acts with the newest w+ (a phase per update, so w- = w+ is published each
  // time) and the actors get it after every update; otherwise most data would be older than
  // a2c.max_policy_lag and dropped (docs/approaches.md).
  p.push_back({"conv3d-a2c", "Conv3D+A2C", "conv3d", "a2c", "history", "", true, "",
               json{{"learner",
                     {{"network", "conv3d"}, {"algorithm", "a2c"}, {"publish_every", 1}, {"phase_updates", 1},
                      {"rebalance", {{"crash_share", 0.0}}}}},
                    {"safety", {{"enabled", false}}}}});
  p.push_back({"conv3d-dqn", "Conv3D+DQN", "conv3d", "dqn", "history", "", true, "",
               json{{"learner", dqn_values("conv3d", false, 0.0)}, {"safety", {{"enabled", false}}}}});
  p.push_back({"safe-dqn", "Safe DQN", "conv3d", "ddqn", "history", "cs", true, "",
               json{{"learner", dqn_values("conv3d", true, 0.0)},
                    {"safety", {{"enabled", true}, {"look_ahead", "cs"}}}}});
  p.push_back({"vfn", "VFN", "conv3d", "ddqn", "history", "gp-indirect", true, "",
               json{{"learner", dqn_values("conv3d", true, 0.25)},
                    {"safety", {{"enabled", true}, {"look_ahead", "gp-indirect"}}}}});
  p.push_back({"vfn-p", "VFN+P", "conv3d", "ddqn", "history+predicted", "hpn-gp", true, "",
               json{{"learner", dqn_values("conv3d", true, 0.25)},
                    {"safety", {{"enabled", true}, {"look_ahead", "hpn-gp"}}},
                    {"prediction", {{"enabled", true}}}}});
  return p;
}

void fill(const json& preset, json* node, const std::string& prefix, std::vector<std::string>* overrides) {
  for (auto it = preset.begin(); it != preset.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (!node->contains(it.key())) {
      (*node)[it.key()] = it.value();
    } else if (it.value().is_object() && (*node)[it.key()].is_object()) {
      fill(it.value(), &(*node)[it.key()], key, overrides);
    } else if ((*node)[it.key()] != it.value()) {
      overrides->push_back(key);  // the file's value wins (a wrong type is the section reader's error)
    }
  }
}

}  // namespace

const std::vector<ApproachPreset>& approach_presets() {
  static const std::vector<ApproachPreset> presets = make_presets();
  return presets;
}

std::vector<std::string> approach_names() {
  std::vector<std::string> names;
  for (const auto& p : approach_presets()) names.push_back(p.name);
  return names;
}

const ApproachPreset& approach_preset(const std::string& name) {
  for (const auto& p : approach_presets())
    if (p.name == name) return p;
  throw std::invalid_argument("unknown approach '" + name + "'");
}

nlohmann::json approach_table() {
  json approaches = json::array();
  for (const auto& p : approach_presets()) {
    if (!p.implemented) continue;
    approaches.push_back({{"name", p.name}, {"paper_name", p.paper_name}, {"network", p.network}, {"algorithm", p.algorithm},
                          {"inputs", p.inputs}, {"look_ahead", p.look_ahead.empty() ? "off" : p.look_ahead}});
  }
  json behaviours = json::array();
  for (const auto& b : sim::behaviour_names())
    if (b != "default") behaviours.push_back(b);
  return json{{"approaches", approaches}, {"scenarios", sim::scenario_names()}, {"behaviours", behaviours}};
}

std::vector<std::string> apply_approach_preset(const ApproachPreset& preset, json* root) {
  std::vector<std::string> overrides;
  if (!root->is_object()) return overrides;
  fill(preset.values, root, "", &overrides);
  return overrides;
}

}  // namespace foresight::fleet
