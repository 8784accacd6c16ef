// foresight-eval: loads the latest (or a named) checkpoint and runs E greedy episodes per scenario,
// printing C (%) and DT per scenario as a table (and JSON with --json). --policy compares against
// an untrained network, always-IDLE or uniformly random actions on the same seeds.
#include "foresight/common/cli.hpp"
#include "foresight/common/log.hpp"
#include "foresight/env/env.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/q_policy.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

using namespace foresight;

namespace {

struct Args {
  std::string config, checkpoint_dir, scenarios, policy = "checkpoint", json;
  long updates = -1;
  int episodes = 20;
  long long seed = 1000000;
  CLI::Option* episodes_opt = nullptr;
};

/// The online weights of the newest valid checkpoint in `dir`, or of vfn-<updates>.json when
/// `updates` >= 0 (copied alone into a scratch directory and loaded from there).
bool read_checkpoint_weights(const learner::NetworkShape& shape, const std::string& dir, long updates,
                             std::vector<uint8_t>* weights, nlohmann::json* meta) {
  namespace fs = std::filesystem;
  learner::DqnTrainer trainer(shape, learner::DqnConfig{}, learner::default_device(), 1);
  std::string from = dir;
  fs::path scratch;
  if (updates >= 0) {
    char name[64];
    std::snprintf(name, sizeof name, "vfn-%012ld", updates);  // the trainer's file names
    const fs::path json = fs::path(dir) / (std::string(name) + ".json");
    const fs::path ckpt = fs::path(dir) / (std::string(name) + ".ckpt");
    if (!fs::exists(json) || !fs::exists(ckpt)) return false;
    scratch = fs::temp_directory_path() / ("foresight-eval-" + std::to_string(getpid()));
    fs::create_directories(scratch);
    fs::copy_file(json, scratch / json.filename(), fs::copy_options::overwrite_existing);
    fs::copy_file(ckpt, scratch / ckpt.filename(), fs::copy_options::overwrite_existing);
    from = scratch.string();
  }
  const bool ok = trainer.load_latest_checkpoint(from, meta);
  if (!scratch.empty()) fs::remove_all(scratch);
  if (ok) *weights = trainer.online_weights();
  return ok;
}

int run(const Args& a) {
  const std::string& path = a.config;
  const nlohmann::json root = cli::load_config(path);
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
  if (a.episodes_opt->count()) episodes = a.episodes;
  if (!a.scenarios.empty()) {
    scenarios = cli::split_list(a.scenarios);
    for (const std::string& s : scenarios) {
      try {
        sim::scenario_kind(s);
      } catch (const std::invalid_argument& e) {
        throw cli::UsageError(std::string("--scenarios: ") + e.what());
      }
    }
  }
  const std::string& policy = a.policy;
  const uint64_t seed = static_cast<uint64_t>(a.seed);
  const std::string dir = !a.checkpoint_dir.empty() ? a.checkpoint_dir
                          : root.contains("learner") && root["learner"].contains("checkpoint_dir")
                              ? root["learner"]["checkpoint_dir"].get<std::string>()
                              : "runs/local/checkpoints";
  const long updates = a.updates;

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
    const learner::NetworkShape shape{oc.channels(), en.history_length(), oc.height, oc.width, sim::kActionCount};
    learner::QPolicy q(shape, learner::default_device());
    if (policy == "checkpoint" && !loaded) {
      if (!read_checkpoint_weights(shape, dir, updates, &weights, &meta)) {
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
  if (!a.json.empty()) {
    std::ofstream f(a.json);
    f << nlohmann::json{{"policy", policy}, {"checkpoint", meta}, {"seed", seed}, {"rows", agg.to_json()}}.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Runs greedy episodes of a checkpoint (or a baseline policy) per scenario and prints C (%), DT,\n"
               "mission success and mean return per scenario.",
               "foresight-eval"};
  Args a;
  cli::add_config(app, a.config, true, "experiment config (JSON) of the training run");
  app.add_option("--checkpoint-dir", a.checkpoint_dir, "checkpoints, default: the config's learner.checkpoint_dir")
      ->type_name("DIR");
  cli::add_integer(app, "--updates", a.updates, -1, 1000000000,
                   "the checkpoint written after N updates (vfn-N.json), -1: the newest valid one");
  a.episodes_opt = cli::add_integer_opt(app, "--episodes", a.episodes, 1, 1000000,
                                        "episodes per scenario, default: the config's eval.episodes, else 20");
  app.add_option("--scenarios", a.scenarios, "scenarios, default: the config's eval.scenarios, else the training one")
      ->type_name("a,b,...");
  cli::add_choice(app, "--policy", a.policy, {"checkpoint", "untrained", "idle", "random"},
                  "the checkpoint's greedy policy, an untrained network, always IDLE or uniform random actions");
  cli::add_integer(app, "--seed", a.seed, 0, cli::kMaxSeed, "seed of episode 0 (episode e uses seed + e)");
  app.add_option("--json", a.json, "also write the table as JSON")->type_name("OUT.json");
  return cli::run_cli("foresight-eval", app, argc, argv, [&] { return run(a); });
}
