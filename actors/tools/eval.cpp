// foresight-eval: loads the latest (or a named) checkpoint and runs E greedy episodes per scenario,
// printing C (%) and DT per scenario as a table (and JSON with --json). --policy compares against
// an untrained network, always-IDLE or uniformly random actions on the same seeds.
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/env/env.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/q_policy.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

using namespace foresight;

namespace {

const char* kUsage = R"(usage: foresight-eval --config FILE.json [--checkpoint-dir DIR] [--updates N]
                      [--episodes E] [--scenarios a,b,...] [--policy checkpoint|untrained|idle|random]
                      [--seed S] [--json OUT.json]
  Loads the newest valid checkpoint of DIR (default: the config's learner.checkpoint_dir), or the
  one written after N updates (vfn-N.json), and runs E greedy episodes (default: the config's eval.episodes, else 20) of each scenario (default:
  the training scenario) from seed S (default 1000000, episode e uses S+e) and prints C (%), DT,
  mission success and mean return per scenario.
)";

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int run(int argc, char** argv) {
  Options opt(argc, argv, {"--config", "--checkpoint-dir", "--updates", "--episodes", "--scenarios", "--policy",
                           "--seed", "--json"});
  if (opt.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::string path;
  const nlohmann::json root = required_config(opt, &path);
  ConfigSection top(&root, path);
  const std::string train_scenario = top.choice("scenario", "highway", sim::scenario_names());
  auto eval_sec = top.section("eval");
  int episodes = eval_sec.integer("episodes", 20, 1, 1000000);
  std::vector<std::string> scenarios{train_scenario};
  if (eval_sec.has("scenarios")) {
    scenarios.clear();
    const auto& arr = root.at("eval").at("scenarios");
    if (!arr.is_array()) throw ConfigError(path + ": key 'eval.scenarios': expected an array of scenario names");
    for (const auto& s : arr) scenarios.push_back(s.get<std::string>());
    eval_sec.mark_used("scenarios");
  }
  eval_sec.finish();
  episodes = static_cast<int>(opt.integer("--episodes", episodes, 1, 1000000));
  if (opt.has("--scenarios")) scenarios = split(opt.get("--scenarios"));
  const std::string policy = opt.get("--policy", "checkpoint");
  if (policy != "checkpoint" && policy != "untrained" && policy != "idle" && policy != "random") {
    throw std::invalid_argument("--policy must be checkpoint, untrained, idle or random");
  }
  const uint64_t seed = static_cast<uint64_t>(opt.integer("--seed", 1000000, 0, 1L << 40));
  const std::string dir = opt.get("--checkpoint-dir", root.contains("learner") && root["learner"].contains("checkpoint_dir")
                                                          ? root["learner"]["checkpoint_dir"].get<std::string>()
                                                          : "runs/local/checkpoints");
  const long updates = opt.integer("--updates", -1, -1, 1L << 40);

  std::vector<uint8_t> weights;
  nlohmann::json meta;
  bool loaded = false;
  env::MetricsAggregator agg;
  RandomStream rng(seed, 5);
  for (const auto& name : scenarios) {
    const env::EnvConfig ec = env::read_env_config(root, path, sim::scenario_kind(name),
                                                   {"scenario", "actor", "learner", "fleet", "eval"});
    env::MultiAgentEnv en(ec);
    const auto& oc = ec.observation;
    const nets::NetworkShape shape{oc.channels(), en.history_length(), oc.height, oc.width, sim::kActionCount};
    nets::QPolicy q(shape, nets::default_device());
    if (policy == "checkpoint" && !loaded) {
      if (!nets::load_checkpoint_weights(dir, updates, shape, &weights, &meta)) {
        throw std::runtime_error("no valid checkpoint" + (updates >= 0 ? " after " + std::to_string(updates) + " updates" : std::string()) +
                                 " in '" + dir + "'");
      }
      loaded = true;
      log::info("eval: checkpoint after ", meta.value("updates", 0L), " updates from ", dir);
    }
    if (policy == "checkpoint") q.load_weights(weights);
    std::vector<float> stack(oc.frame_floats() * shape.frames);
    for (int e = 0; e < episodes; ++e) {
      en.reset(seed + static_cast<uint64_t>(e));
      std::vector<sim::MetaAction> actions(en.agent_count(), sim::MetaAction::kIdle);
      while (!en.episode_done()) {
        for (int k = 0; k < en.agent_count(); ++k) {
          if (policy == "idle") continue;
          if (policy == "random") {
            actions[k] = static_cast<sim::MetaAction>(rng.integer(sim::kActionCount));
            continue;
          }
          en.copy_vm_stack(k, stack.data());
          actions[k] = static_cast<sim::MetaAction>(q.greedy(stack.data()));
        }
        en.step(actions.data());
      }
      agg.add(en.metrics());
    }
  }
  const std::string what = policy == "checkpoint" ? " (" + std::to_string(meta.value("updates", 0L)) + " updates)" : "";
  std::printf("policy: %s%s, %d episode(s) per scenario from seed %lu\n%s", policy.c_str(), what.c_str(), episodes,
              (unsigned long)seed, agg.table().c_str());
  if (opt.has("--json")) {
    std::ofstream f(opt.get("--json"));
    f << nlohmann::json{{"policy", policy}, {"checkpoint", meta}, {"seed", seed}, {"rows", agg.to_json()}}.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return foresight::run_main("foresight-eval", run, argc, argv); }
