// Fuzz target: configuration files as text. The JSON text goes through load_json_file (every
// --config of the programs), then through the readers that consume it: the fleet config
// (read_fleet_config: learner, actors, evaluator, the launcher's --check-config; with every
// section's reader and the environment readers of each scenario), the network and HPN shapes it
// implies, and foresight-predict's predictor options (read_predictor_options). An environment
// built from an accepted config is reset and stepped once (the values are used, not only read).
#include "fuzz_util.hpp"

#include "foresight/common/config.hpp"
#include "foresight/env/env.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/sim/scenario.hpp"

#include <string>
#include <vector>

namespace {
std::string config_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  foresight::fuzz::quiet_log();
  config_path = foresight::fuzz::scratch_path("config.json");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace foresight;
  fuzz::write_file(config_path, data, size);
  nlohmann::json root;
  try {
    root = load_json_file(config_path);
  } catch (const ConfigError&) {  // a number beyond double too (it escaped as out_of_range.406)
    return 0;
  }
  fuzz::expect_clean([&] {
    const fleet::FleetConfig c = fleet::read_fleet_config(root, config_path);
    const nets::NetworkShape shape = fleet::network_shape(c);
    if (shape.frames < 1 || shape.channels < 1 || shape.height < 1 || shape.width < 1) std::abort();
    if (c.prediction.enabled) (void)fleet::hpn_shape(c);
    (void)c.hash();
    (void)c.run_dir();
    for (const std::string& s : sim::scenario_names()) (void)c.env_for(s);
    env::MultiAgentEnv e(c.env);
    e.reset(1);
    std::vector<sim::MetaAction> idle(static_cast<size_t>(e.agent_count()), sim::MetaAction::kIdle);
    e.step(idle.data());
  });
  fuzz::expect_clean([&] {
    (void)predictor::read_predictor_options(ConfigSection(&root, config_path));
  });
  return 0;
}
