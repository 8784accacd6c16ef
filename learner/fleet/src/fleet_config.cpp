#include "foresight/fleet/fleet_config.hpp"

#include "foresight/common/checksum.hpp"
#include "foresight/common/log.hpp"
#include "foresight/learner/algorithm_family.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/predictor/look_ahead.hpp"
#include "foresight/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace foresight::fleet {
namespace {

/// The sections read here; read_env_config reads the scenario, observation and reward ones.
const std::vector<std::string> kProcessSections{"approach", "scenario", "safety", "prediction", "actor", "learner", "fleet", "eval"};


ActorConfig read_actor(ConfigSection s) {
  ActorConfig c;
  c.envs = s.integer("envs", c.envs, 1, 64);
  c.batch_bytes = s.integer("batch_bytes", c.batch_bytes, 1, 64 << 20);
  c.buffer_batches = s.integer("buffer_batches", c.buffer_batches, 1, 1 << 20);
  c.status_period_s = s.number("status_period_s", "status_period", c.status_period_s, 0.05, 60);
  c.epsilon = s.number("epsilon", c.epsilon, 0, 1);
  c.max_steps_per_s = s.number("max_steps_per_s", c.max_steps_per_s, 0, 1e6);
  c.device = s.choice("device", c.device, {"cpu", "cuda", "auto"});
  s.finish();
  return c;
}

RebalanceConfig read_rebalance(ConfigSection s) {
  RebalanceConfig c;
  c.crash_share = s.number("crash_share", c.crash_share, 0, 0.95);
  c.crash_steps_before = s.integer("crash_steps_before", c.crash_steps_before, 0, 100);
  s.finish();
  return c;
}

LearnerConfig read_learner(ConfigSection s) {
  LearnerConfig c;
  c.network = s.choice("network", c.network, {"conv3d", "conv2d"});
  c.algorithm = s.choice("algorithm", c.algorithm, learner::algorithm_names());
  c.kinematic_input = s.boolean("kinematic_input", c.kinematic_input);
  if (c.kinematic_input && (c.network != "conv3d" || c.algorithm != "dqn"))
    s.fail("kinematic_input", "the kinematic input is built for the conv3d DQN (network conv3d, algorithm dqn), not for " +
                                  c.network + " " + c.algorithm);
  c.replay_capacity = s.integer("replay_capacity", c.replay_capacity, 64, 10000000);
  // at most the capacity: the replay never holds more, so a larger prefill would never train
  c.prefill = s.integer("prefill", std::min(c.prefill, c.replay_capacity), 1, c.replay_capacity);
  c.max_replay_ratio = s.number("max_replay_ratio", c.max_replay_ratio, 0.01, 1000);
  c.samples_per_insert = s.number("samples_per_insert", c.samples_per_insert, 0, 1000);
  c.samples_per_insert_tolerance = s.number("samples_per_insert_tolerance", c.samples_per_insert_tolerance, 0, 1e9);
  c.threads = s.integer("threads", c.threads, 0, 256);
  c.publish_every = s.integer("publish_every", c.publish_every, 1, 1000000);
  c.phase_updates = s.integer("phase_updates", c.phase_updates, 1, 100000000);
  c.epsilon_start = s.number("epsilon_start", c.epsilon_start, 0, 1);
  c.epsilon_end = s.number("epsilon_end", c.epsilon_end, 0, 1);
  double old_decay_updates = 0;  // the old key, counted in learner updates (converted below)
  if (s.has("epsilon_decay_updates")) {
    if (s.has("epsilon_decay_steps"))
      s.fail("epsilon_decay_updates", "given together with 'epsilon_decay_steps': keep only 'epsilon_decay_steps'");
    old_decay_updates = s.number("epsilon_decay_updates", 2000, 1, 1e12);
  } else {
    c.epsilon_decay_steps = s.number("epsilon_decay_steps", c.epsilon_decay_steps, 1, 1e12);
  }
  c.checkpoint_every_s = s.number("checkpoint_every_s", "checkpoint_every", c.checkpoint_every_s, 0.1, 1e9);
  c.checkpoint_dir = s.text("checkpoint_dir", c.checkpoint_dir);
  c.curve_every_env_steps = s.integer("curve_every_env_steps", c.curve_every_env_steps, 0, 2000000000);
  c.chunk_bytes = s.integer("chunk_bytes", c.chunk_bytes, 1024, 64 << 20);
  c.claim_wait_s = s.number("claim_wait_s", c.claim_wait_s, 0, 60);
  c.checkpoint_serve_bytes_per_s = s.number("checkpoint_serve_bytes_per_s", c.checkpoint_serve_bytes_per_s, 0, 1e12);
  c.device = s.choice("device", c.device, {"cpu", "cuda", "auto"});
  c.rebalance = read_rebalance(s.section("rebalance"));
  c.dqn = learner::read_dqn_config(s.section("dqn"));
  c.a2c = learner::read_a2c_config(s.section("a2c"));
  if (old_decay_updates > 0) {
    // Exploration used to fall per learner update, which made it depend on what an update costs:
    // the old key is read as the environment steps that many updates take at the configured ratio.
    const double ratio = c.samples_per_insert > 0 ? c.samples_per_insert : c.max_replay_ratio;
    c.epsilon_decay_steps = std::max(1.0, old_decay_updates * c.dqn.batch_size / ratio);
    log::warn(s.file(), ": key '", s.key_path("epsilon_decay_updates"), "' is now '", s.key_path("epsilon_decay_steps"),
              "' (environment steps): reading ", old_decay_updates, " updates as ", c.epsilon_decay_steps, " steps");
  }
  if (c.samples_per_insert > 0 && c.samples_per_insert_tolerance > 0 && c.samples_per_insert_tolerance < c.dqn.batch_size)
    s.fail("samples_per_insert_tolerance", "must be at least one batch (dqn.batch_size " + std::to_string(c.dqn.batch_size) +
                                               ") or the learner could never sample");
  s.finish();
  return c;
}

FleetSection read_fleet(ConfigSection s) {
  FleetSection c;
  c.actors = s.integer("actors", c.actors, 1, 256);
  c.duration_s = s.number("duration_s", c.duration_s, 1, 1e9);
  c.max_episodes = s.integer("max_episodes", c.max_episodes, 0, 1000000000LL);
  c.max_env_steps = s.integer("max_env_steps", static_cast<int>(c.max_env_steps), 0, 2000000000);
  c.seed = s.integer("seed", static_cast<int>(c.seed), 0, 1000000);
  s.finish();
  return c;
}

EvalConfig read_eval(ConfigSection s) {
  EvalConfig c;
  c.episodes = s.integer("episodes", c.episodes, 1, 1000000);
  c.scenarios = s.strings("scenarios", c.scenarios, sim::scenario_names());
  s.finish();
  return c;
}

}  // namespace

FleetConfig read_fleet_config(const std::string& path) { return read_fleet_config(load_json_file(path), path); }

FleetConfig read_fleet_config(const nlohmann::json& root, const std::string& path) {
  FleetConfig c;
  c.path = path;
  c.root = root;
  {
    ConfigSection first(&root, path);
    c.approach = first.choice("approach", c.approach, approach_names());
    const ApproachPreset& preset = approach_preset(c.approach);
    if (!preset.implemented)
      first.fail("approach", "'" + c.approach + "' (" + preset.paper_name + ") is not implemented yet: " + preset.missing);
    const auto overrides = apply_approach_preset(preset, &c.root);
    for (const auto& key : overrides)
      log::info(path, ": '", key, "' overrides the value of approach '", c.approach, "'");
  }
  ConfigSection top(&c.root, path);
  top.mark_used("approach");
  c.scenario = top.choice("scenario", c.scenario, sim::scenario_names());
  c.safety = safety::read_safety_config(top.section("safety"));
  c.prediction = predictor::read_prediction_config(top.section("prediction"));
  if (c.safety.enabled && predictor::look_ahead_reads_chain(c.safety.look_ahead) && !c.prediction.enabled)
    top.section("safety").fail("look_ahead", "'hpn-gp' reads the HPN chain's K': it needs \"prediction\": {\"enabled\": true}");
  c.actor = read_actor(top.section("actor"));
  c.learner = read_learner(top.section("learner"));
  if (c.prediction.enabled && (c.learner.network != "conv3d" || c.learner.algorithm != "dqn"))
    top.section("prediction").fail("enabled", "the HPN's predicted frames are built for the conv3d DQN (learner.network "
                                              "conv3d, learner.algorithm dqn), not for " + c.learner.network + " " +
                                              c.learner.algorithm);
  c.fleet = read_fleet(top.section("fleet"));
  c.eval = read_eval(top.section("eval"));
  // every other top-level key belongs to the environment reader, which rejects unknown ones
  c.env = env::read_env_config(c.root, path, sim::scenario_kind(c.scenario), kProcessSections);
  {
    // The rate limiter's band must hold a round of every actor (each steps all its envs' AVs at
    // once) beside a batch, or the actors could wait for credit the learner never grants.
    auto& l = c.learner;
    const double round = l.samples_per_insert * c.fleet.actors * c.actor.envs * std::max(1, c.env.scenario.n_avs);
    const double needed = (l.dqn.batch_size + round) / 2.0 + 1.0;
    if (l.samples_per_insert_tolerance == 0) l.samples_per_insert_tolerance = std::max(2.0 * l.dqn.batch_size, 2.0 * needed);
    if (l.samples_per_insert > 0 && l.samples_per_insert_tolerance < needed)
      top.section("learner").fail("samples_per_insert_tolerance",
                                  std::to_string(l.samples_per_insert_tolerance) + " is below (batch + samples_per_insert x " +
                                      "fleet.actors x actor.envs x n_avs) / 2 = " + std::to_string(needed) +
                                      ": the actors could wait for credit the learner never grants");
  }
  return c;
}

nets::NetworkShape network_shape(const FleetConfig& c) {
  const auto& oc = c.env.observation;
  const bool conv2d = c.learner.network == "conv2d";
  const int frames = conv2d ? 1
                            : 1 + static_cast<int>(std::lround(oc.history_seconds * c.env.scenario.policy_frequency)) +
                                  (c.prediction.enabled ? c.prediction.horizon_steps : 0);
  const int k_floats = c.learner.kinematic_input ? frames * oc.k_rows() * env::ObservationConfig::kColumns : 0;
  return nets::NetworkShape{oc.channels(),
                            frames,
                            oc.height,
                            oc.width,
                            sim::kActionCount,
                            conv2d ? nets::Trunk::kConv2d : nets::Trunk::kConv3d,
                            learner::algorithm_family(c.learner.algorithm).head,
                            k_floats};
}

predictor::HpnShape hpn_shape(const FleetConfig& c) {
  const int history = network_shape(c).frames - (c.prediction.enabled ? c.prediction.horizon_steps : 0);
  return predictor::hpn_shape_for(c.env.observation, history, c.prediction.latent, c.prediction.maps);
}

FleetContract fleet_contract(const FleetConfig& c) {
  FleetContract k;
  k.approach = c.approach;
  k.network = network_shape(c);
  k.frame_value_max = c.env.observation.frame_value_max();
  k.slots = c.env.scenario.n_avs;
  if (c.prediction.enabled) {
    const predictor::HpnShape h = hpn_shape(c);
    k.k_floats = static_cast<int>(h.k_floats());
    k.predicted_frames = c.prediction.horizon_steps;
    k.hpn_latent = h.latent;
    k.hpn_maps = h.maps;
  }
  k.config_hash = c.hash();
  return k;
}

std::vector<std::string> contract_mismatches(const FleetContract& l, const FleetContract& a) {
  std::vector<std::string> out;
  auto differ = [&](const char* what, const auto& actor, const auto& learner) {
    if (actor == learner) return;
    std::ostringstream line;
    line << what << ": actor " << actor << ", learner " << learner;
    out.push_back(line.str());
  };
  differ("approach", a.approach, l.approach);
  differ("observation channels", a.network.channels, l.network.channels);
  differ("observation height", a.network.height, l.network.height);
  differ("observation width", a.network.width, l.network.width);
  differ("frames per network input (history + predicted)", a.network.frames, l.network.frames);
  differ("actions", a.network.actions, l.network.actions);
  differ("network trunk (learner.network)", static_cast<int>(a.network.trunk), static_cast<int>(l.network.trunk));
  differ("network head (learner.algorithm)", static_cast<int>(a.network.head), static_cast<int>(l.network.head));
  differ("K floats in the network input (learner.kinematic_input)", a.network.k_floats, l.network.k_floats);
  differ("frame code value_max", a.frame_value_max, l.frame_value_max);
  differ("AV slots (n_avs)", a.slots, l.slots);
  differ("K floats per step (prediction)", a.k_floats, l.k_floats);
  differ("predicted frames (prediction.horizon_steps)", a.predicted_frames, l.predicted_frames);
  differ("HPN latent (prediction.latent)", a.hpn_latent, l.hpn_latent);
  differ("HPN maps (prediction.maps)", a.hpn_maps, l.hpn_maps);
  return out;
}

env::EnvConfig FleetConfig::env_for(const std::string& scenario_name) const {
  return env::read_env_config(root, path, sim::scenario_kind(scenario_name), kProcessSections);
}

std::string FleetConfig::run_dir() const {
  std::string dir = learner.checkpoint_dir;
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  const std::string parent = std::filesystem::path(dir).parent_path().string();
  return parent.empty() ? "." : parent;
}

uint64_t FleetConfig::hash() const {
  const std::string text = root.dump();
  return fnv1a64(text.data(), text.size());
}

}  // namespace foresight::fleet
