// foresight-eval: loads the latest (or a named) checkpoint and runs E greedy episodes per scenario,
// printing C (%) and DT per scenario as a table (and JSON with --json). --policy compares against
// an untrained network, always-IDLE or uniformly random actions on the same seeds. The config is
// the fleet's (learner/fleet), read and validated by the same reader as the learner's.
// --safety on wraps any policy with the safety prioritizer (paper Algorithm 3, test mode: the
// policy's preferred action first, then Q order; the same code as the actors'); without the flag
// a checkpoint runs with the prioritizer it was trained with, the baselines without one. The
// decision itself is the actor's: decision::Policy, greedy (actors/decision).
// --from-fleet pulls the checkpoint from the learner over DDS first (checkpoint_pull.hpp) into a
// directory of its own and then evaluates it as a local one.
#include "checkpoint_pull.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/common/log.hpp"
#include "foresight/decision/policy.hpp"
#include "foresight/env/env.hpp"
#include "foresight/fleet/decision_config.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/fleet/seeds.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/hpn_weights.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/look_ahead.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/safety/episode_safety.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <array>
#include <memory>

#include <cstdio>
#include <string>
#include <vector>

using namespace foresight;

namespace {

struct Args {
  std::string config, checkpoint_dir, scenarios, policy = "checkpoint", json, safety, export_hpn;
  long updates = -1;
  int episodes = 20;
  long long seed = static_cast<long long>(fleet::kHeldOutSeed);
  CLI::Option* episodes_opt = nullptr;
  bool from_fleet = false;
  bool hpn_from_checkpoint = false;  ///< idle/untrained: the look-ahead's HPN from the checkpoint
  long long version = -1;
  double pull_timeout_s = 60;
};

/// --from-fleet: the checkpoint pulled over DDS into --checkpoint-dir (default: the config's
/// learner.checkpoint_dir + "-pulled"); the evaluation then reads it from there.
Args pull_from_fleet(const fleet::FleetConfig& fc, Args a) {
  if (a.policy != "checkpoint") throw cli::UsageError("--from-fleet pulls a checkpoint: it needs --policy checkpoint");
  if (a.checkpoint_dir.empty()) {
    std::string dir = fc.learner.checkpoint_dir;
    while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
    a.checkpoint_dir = dir + "-pulled";
  }
  eval::PullOptions o;
  o.version = a.version;
  o.timeout_s = a.pull_timeout_s;
  o.dir = a.checkpoint_dir;
  // the pulled files are checked against this evaluator's network before they are written, and
  // their size is bounded by it (whatever the learner announces): online, target and optimizer
  // state of the VFN (and the HPN's weights and state) are under 16 bytes a parameter
  const nets::NetworkShape shape = fleet::network_shape(fc);
  int64_t parameters = nets::QPolicy(shape, "cpu").parameter_count();
  if (fc.prediction.enabled) parameters += predictor::HybridPredictiveNetwork(fleet::hpn_shape(fc)).parameter_count();
  o.max_bytes = 2 * 16 * static_cast<uint64_t>(parameters) + (64ULL << 20);
  o.verify = [shape, need_hpn = fc.prediction.enabled](const nets::CheckpointFiles& f) {
    nets::verify_checkpoint_files(f, shape, need_hpn);
  };
  const eval::PulledCheckpoint pulled = eval::pull_checkpoint(o);
  a.updates = static_cast<long>(pulled.updates);
  return a;
}

/// --export-hpn: the checkpoint's HPN as a model file of foresight-predict (eval, chain-strip).
int export_hpn(const fleet::FleetConfig& fc, const Args& a) {
  if (!fc.prediction.enabled) throw std::runtime_error("--export-hpn: the config's prediction section is not enabled");
  const std::string dir = !a.checkpoint_dir.empty() ? a.checkpoint_dir : fc.learner.checkpoint_dir;
  std::vector<uint8_t> weights, hpn_weights;
  nlohmann::json meta;
  if (!nets::load_checkpoint_weights(dir, a.updates, fleet::network_shape(fc), &weights, &meta, &hpn_weights))
    throw std::runtime_error("no valid checkpoint with an HPN in '" + dir + "'");
  predictor::HybridPredictiveNetwork hpn(fleet::hpn_shape(fc));
  nets::load_hpn_weights(hpn, hpn_weights);
  hpn.save(a.export_hpn);
  const nlohmann::json& m = nets::checkpoint_metrics(meta);
  std::printf("HPN of checkpoint %s (%ld VFN updates, %ld HPN updates) -> %s\n", dir.c_str(), meta.value("updates", 0L),
              m.value("hpn_updates", 0L), a.export_hpn.c_str());
  return 0;
}

/// What the evaluation acts with: the checkpoint's weights (and HPN) or none, the approach named,
/// and the prioritizer (the checkpoint's own unless --safety says).
struct Source {
  std::vector<uint8_t> weights, hpn_weights;
  nlohmann::json meta;
  std::string approach;
  safety::SafetyConfig safety;
  bool use_safety = false;
};

Source load_source(const fleet::FleetConfig& fc, const Args& a) {
  Source src;
  src.approach = a.policy == "checkpoint" ? "" : a.policy == "untrained" ? fc.approach : a.policy;
  src.safety = fc.safety;
  src.use_safety = a.safety == "on";
  const std::string dir = !a.checkpoint_dir.empty() ? a.checkpoint_dir : fc.learner.checkpoint_dir;
  if (a.policy != "checkpoint") {
    // a reference under a trained VFN+P's prioritizer: its HPN (the hpn-gp look-ahead, and the
    // chain's frames of an untrained network), not the VFN
    if (a.hpn_from_checkpoint) {
      std::vector<uint8_t> unused;
      if (!fc.prediction.enabled || !nets::load_checkpoint_weights(dir, a.updates, fleet::network_shape(fc), &unused, &src.meta,
                                                                   &src.hpn_weights) ||
          src.hpn_weights.empty())
        throw std::runtime_error("--hpn-from-checkpoint: no valid checkpoint with an HPN in '" + dir + "'");
      log::info("eval: the HPN of the checkpoint after ", src.meta.value("updates", 0L), " updates from ", dir);
    }
    return src;
  }
  if (!nets::load_checkpoint_weights(dir, a.updates, fleet::network_shape(fc), &src.weights, &src.meta,
                                     fc.prediction.enabled ? &src.hpn_weights : nullptr)) {
    throw std::runtime_error("no valid checkpoint" + (a.updates >= 0 ? " after " + std::to_string(a.updates) + " updates" : std::string()) +
                             " in '" + dir + "'");
  }
  log::info("eval: checkpoint after ", src.meta.value("updates", 0L), " updates from ", dir);
  const nlohmann::json& m = nets::checkpoint_metrics(src.meta);
  src.approach = m.value("approach", std::string("unknown"));
  if (a.safety.empty() && m.contains("safety")) {
    // the prioritizer the checkpoint was trained with (its recorded "safety" section)
    src.safety = safety::read_safety_config(ConfigSection(&m["safety"], dir + " (checkpoint's safety section)"));
    src.use_safety = src.safety.enabled;
  }
  return src;
}

std::vector<std::string> scenarios_of(const fleet::FleetConfig& fc, const Args& a) {
  if (a.scenarios.empty()) return fc.eval.scenarios.empty() ? std::vector<std::string>{fc.scenario} : fc.eval.scenarios;
  std::vector<std::string> scenarios = cli::split_list(a.scenarios);
  for (const std::string& s : scenarios) {
    try {
      sim::scenario_kind(s);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(std::string("--scenarios: ") + e.what());
    }
  }
  return scenarios;
}

/// The actor's decision policy, greedy: one network for every AV (no frozen copy). VFN+P: the HPN
/// chain runs for every driving AV before the decisions (its frames extend the VFN's input, its K'
/// is the "hpn-gp" look-ahead); the HPN comes from the checkpoint (without one the chain predicts
/// by persistence, as the actor's before the learner's first HPN).
std::unique_ptr<decision::Policy> make_decision(const fleet::FleetConfig& fc, const env::MultiAgentEnv& en, const Args& a,
                                                const Source& src, uint64_t seed) {
  const decision::Kind kind = a.policy == "idle" ? decision::Kind::kIdle : a.policy == "random" ? decision::Kind::kRandom
                                                                                                 : decision::Kind::kNetwork;
  nets::seed_initial_weights(seed);  // the untrained network is the same in every run
  auto decide = std::make_unique<decision::Policy>(fleet::network_shape(fc), nets::default_device(), kind);
  decide->set_greedy(true);
  if (fc.prediction.enabled || (src.use_safety && predictor::look_ahead_reads_chain(src.safety.look_ahead))) {
    if (!fc.prediction.enabled) throw std::runtime_error("the 'hpn-gp' look-ahead needs the config's prediction section enabled");
    // the checkpoint's safety section (as it was trained), this scenario's policy step
    fleet::enable_prediction(*decide, fc, src.safety.gp, 1.0 / en.config().scenario.policy_frequency, seed);
    if (!src.hpn_weights.empty()) decide->load_hpn_weights(src.hpn_weights, 0);
  }
  if (a.policy == "checkpoint") {
    decide->load_weights(false, src.weights, 0);
  } else {
    decide->use_initial_weights(0);
  }
  return decide;
}

/// `episodes` greedy episodes from `seed` on; each one's result in `per_episode` (what
/// foresight-report's intervals are computed from).
void run_episodes(env::MultiAgentEnv& en, decision::Policy& decide, safety::SafetyPrioritizer* prioritizer, int episodes,
                  uint64_t seed, RandomStream& rng, env::MetricsAggregator* agg, nlohmann::json* per_episode) {
  safety::EpisodeSafety counts;
  std::vector<sim::MetaAction> actions;
  std::vector<int> online;
  std::vector<safety::SafeChoice> choices;
  for (int e = 0; e < episodes; ++e) {
    en.reset(seed + static_cast<uint64_t>(e));
    while (!en.episode_done()) {
      decide.choose(en, 0, 0.0, rng, &actions, &online, prioritizer, &choices);
      counts.add(choices);
      en.step(actions.data());
    }
    env::EpisodeMetrics m = en.metrics();
    counts.finish(&m);
    agg->add(m);
    per_episode->push_back({{"scenario", m.scenario}, {"seed", m.seed}, {"crashed", m.crashed}, {"av_crash", m.av_crash},
                            {"hv_only_crash", m.hv_only_crash}, {"dt_av", m.dt_av}, {"masked", m.masked}});
  }
}

/// A checkpoint's evaluation seeds against its fleet's training seeds (fleet::training_seed_overlap,
/// bounded by the checkpoint's episode count): a warning and {"trained_on": N} in the JSON when any
/// evaluation seed could have been trained on. Training seeds are the fleet config's (actors,
/// actor.envs, fleet.seed): a fleet launched with other values is not checked.
nlohmann::json held_out(const fleet::FleetConfig& fc, const Source& src, uint64_t seed, int episodes) {
  const nlohmann::json& m = nets::checkpoint_metrics(src.meta);
  const uint64_t ran = m.value("episodes", uint64_t{0}) > 0 ? m.value("episodes", uint64_t{0}) : m.value("env_steps", uint64_t{0});
  const uint64_t n = fleet::training_seed_overlap(seed, static_cast<uint64_t>(episodes), fc.fleet.actors, fc.actor.envs,
                                                  fc.fleet.seed, ran);
  if (n > 0)
    log::warn("eval: ", n, " of the ", episodes, " evaluation seeds from ", seed, " may be training seeds of this fleet (",
              fc.fleet.actors, " actors x ", fc.actor.envs, " envs, fleet.seed ", fc.fleet.seed, ", up to ", ran,
              " episodes each): they are not held out; the default --seed ", fleet::kHeldOutSeed, " is");
  return {{"first_seed", seed}, {"episodes", episodes}, {"trained_on", n}};
}

int run(const Args& given) {
  const fleet::FleetConfig fc = fleet::read_fleet_config(given.config);
  const Args a = given.from_fleet ? pull_from_fleet(fc, given) : given;
  if (!a.export_hpn.empty()) return export_hpn(fc, a);
  const std::vector<std::string> scenarios = scenarios_of(fc, a);
  const int episodes = a.episodes_opt->count() ? a.episodes : fc.eval.episodes;
  const uint64_t seed = static_cast<uint64_t>(a.seed);
  Source src = load_source(fc, a);
  const nlohmann::json seeds = a.policy == "checkpoint" ? held_out(fc, src, seed, episodes) : nlohmann::json();
  env::MetricsAggregator agg;
  nlohmann::json per_episode = nlohmann::json::array();
  RandomStream rng(seed, 5);
  if (src.use_safety) src.safety.enabled = true;
  for (const auto& name : scenarios) {
    env::MultiAgentEnv en(fc.env_for(name));
    const auto decide = make_decision(fc, en, a, src, seed);
    const auto prioritizer = src.use_safety ? decide->make_prioritizer(src.safety) : nullptr;
    run_episodes(en, *decide, prioritizer.get(), episodes, seed, rng, &agg, &per_episode);
  }
  const bool prioritized = src.use_safety;
  const std::string what = a.policy == "checkpoint" ? " (" + std::to_string(src.meta.value("updates", 0L)) + " updates)" : "";
  const std::string guard = prioritized ? "on (" + src.safety.look_ahead + " look-ahead)" : std::string("off");
  std::printf("policy: %s%s, approach %s, safety prioritizer %s, %d episode(s) per scenario from seed %lu\n%s", a.policy.c_str(),
              what.c_str(), src.approach.c_str(), guard.c_str(), episodes, (unsigned long)seed, agg.table().c_str());
  if (a.json.empty()) return 0;
  // atomic and checked: a full disk or an unwritable path is an error, not a lost result
  nlohmann::json rows = agg.to_json();
  for (auto& r : rows) {
    r["approach"] = src.approach;
    r["safety"] = prioritized;
  }
  nlohmann::json out{{"policy", a.policy}, {"checkpoint", src.meta}, {"seed", seed}, {"approach", src.approach},
                     {"safety", prioritized}, {"rows", rows}, {"episodes", per_episode}};
  if (prioritized) out["safety_config"] = safety::to_json(src.safety);
  if (!seeds.is_null()) out["held_out"] = seeds;
  if (a.hpn_from_checkpoint) out["hpn_from_checkpoint"] = true;
  const std::string text = out.dump(2) + "\n";
  write_file_atomic(a.json, text.data(), text.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Runs greedy episodes of a checkpoint (or a baseline policy) per scenario and prints C (%), DT,\n"
               "mission success and mean return per scenario.",
               "foresight-eval"};
  Args a;
  cli::add_config(app, a.config, true, "fleet config (JSON) of the training run");
  app.add_option("--checkpoint-dir", a.checkpoint_dir, "checkpoints, default: the config's learner.checkpoint_dir")
      ->type_name("DIR");
  CLI::Option* updates = cli::add_integer(app, "--updates", a.updates, -1, 1000000000,
                                          "the checkpoint written after N updates (vfn-N.json), -1: the newest valid one");
  a.episodes_opt = cli::add_integer_opt(app, "--episodes", a.episodes, 1, 1000000,
                                        "episodes per scenario, default: the config's eval.episodes, else 20");
  app.add_option("--scenarios", a.scenarios, "scenarios, default: the config's eval.scenarios, else the training one")
      ->type_name("a,b,...");
  cli::add_choice(app, "--policy", a.policy, {"checkpoint", "untrained", "idle", "random"},
                  "the checkpoint's greedy policy, an untrained network, always IDLE or uniform random actions");
  cli::add_choice(app, "--safety", a.safety, {"on", "off"},
                  "wrap the policy with the safety prioritizer of the config's \"safety\" section (on) or not (off);\n"
                  "default: a checkpoint as it was trained, the other policies off");
  cli::add_integer(app, "--seed", a.seed, 0, cli::kMaxSeed, "seed of episode 0 (episode e uses seed + e)");
  app.add_option("--json", a.json, "also write the table as JSON")->type_name("OUT.json");
  app.add_option("--export-hpn", a.export_hpn,
                 "VFN+P: write the checkpoint's HPN (newest, or --updates N) as a foresight-predict model file and exit")
      ->type_name("OUT.pt");
  CLI::Option* hpn = app.add_flag("--hpn-from-checkpoint", a.hpn_from_checkpoint,
                                  "--policy idle|untrained: take the HPN (the hpn-gp look-ahead, the chain's frames) from the\n"
                                  "checkpoint (--checkpoint-dir, --updates), e.g. always-IDLE under a trained VFN+P's prioritizer");
  CLI::Option* from_fleet =
      app.add_flag("--from-fleet", a.from_fleet,
                   "pull the checkpoint from the learner on DDS domain $FORESIGHT_DOMAIN (no shared file system needed)\n"
                   "into --checkpoint-dir (default: the config's learner.checkpoint_dir + \"-pulled\"), then evaluate it")
          ->excludes(updates);
  cli::add_integer(app, "--version", a.version, -1, 1000000000000LL,
                   "--from-fleet: the checkpoint of this weights version, -1: the newest")
      ->needs(from_fleet);
  cli::add_number(app, "--pull-timeout", a.pull_timeout_s, 1, 86400,
                  "--from-fleet: seconds for the whole pull, waiting for the learner included")
      ->type_name("S")
      ->needs(from_fleet);
  return cli::run_cli("foresight-eval", app, argc, argv, [&] {
    if (hpn->count() && (a.policy == "checkpoint" || a.policy == "random"))
      throw cli::UsageError("--hpn-from-checkpoint: for --policy idle or untrained (a checkpoint brings its own HPN)");
    return run(a);
  });
}
