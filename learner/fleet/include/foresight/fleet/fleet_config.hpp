// The fleet config file: one reader owns the whole file. Every process of a fleet (learner,
// actors, evaluator) and the launcher read the same file through read_fleet_config(), so a typo
// anywhere (`fleet.actorz`, `learner.prefil`) is one ConfigError naming the file, the key and what
// is allowed, before anything starts.
//
// Sections: "approach" (a preset of the values below, approach.hpp), "scenario" (training
// scenario name), "safety" (the safety prioritizer, foresight/safety/prioritizer.hpp), one section per scenario ("highway", "merge",
// "exit", "intersection", "roundabout"), "observation", "reward" (actors/README.md,
// docs/observations.md), "actor", "learner" (with "dqn"), "fleet", "eval" (below).
// Units: a key that holds a time ends in `_s` (seconds), a rate in `_per_s`, a size in `_bytes`,
// a count of updates in `_updates`; docs/distributed.md has the table of every key.
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/fleet/approach.hpp"
#include "foresight/learner/a2c_config.hpp"
#include "foresight/learner/dqn_config.hpp"
#include "foresight/nets/network_shape.hpp"
#include "foresight/predictor/prediction_config.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace foresight::fleet {

/// "actor": one actor process.
struct ActorConfig {
  int envs = 2;                   ///< environments stepped in turn
  int batch_bytes = 100000;       ///< publish a batch once its frames reach this size [bytes]
  int buffer_batches = 512;       ///< batches held while no learner is matched
  double status_period_s = 1.0;   ///< [s] between status samples
  double epsilon = 1.0;           ///< exploration until the learner's schedule arrives
  double max_steps_per_s = 0;     ///< policy steps per second per env; 0 = as fast as possible
  std::string device = "cpu";     ///< cpu | cuda | auto
};

/// "learner.rebalance": re-balanced replay of crash and non-crash transitions (learner::ReplayConfig).
struct RebalanceConfig {
  double crash_share = 0;      ///< share of each minibatch drawn from crash-related transitions; 0 = off
  int crash_steps_before = 3;  ///< real steps before a crash step that count as crash-related
};

/// "learner": the learner process (its "dqn" subsection is learner::DqnConfig, "a2c" is
/// learner::A2cConfig).
struct LearnerConfig {
  std::string network = "conv3d";        ///< conv3d (ConvNet3D over the history) | conv2d (2D CNN, current frame)
  std::string algorithm = "dqn";         ///< dqn (double or not: dqn.double_dqn) | a2c (on-policy actor-critic)
  /// The network also reads K (the paper's "VelocityMaps and kinematic state": K of every history
  /// frame and, for VFN+P, the chain's K' of every predicted one) through a fully connected branch
  /// joined to the convolutional features (nets::NetworkShape::k_floats); conv3d DQN only
  bool kinematic_input = false;
  int replay_capacity = 8000;            ///< transitions kept (paper: 8,000)
  int prefill = 500;                     ///< transitions before the first update (paper's E_ini; the rate limiter's min_size_to_sample)
  double max_replay_ratio = 4.0;         ///< sampled per received transition, at most (when samples_per_insert is 0)
  /// The rate limiter (learner::RateLimiter, Reverb's SampleToInsertRatio): transitions drawn per
  /// AV step received, held from both sides (the learner waits when ahead, the actors when their
  /// credit is spent); 0: off (max_replay_ratio gates the learner only, actors run free)
  double samples_per_insert = 0;
  double samples_per_insert_tolerance = 0;  ///< [samples] the band either side; 0: 2 x dqn.batch_size; at least one batch
  int threads = 0;                       ///< libtorch intra-op threads; 0: $OMP_NUM_THREADS if set, else every core
  int publish_every = 20;                ///< updates between weight broadcasts
  int phase_updates = 100;               ///< updates per semi-sequential phase (Algorithm 4's N_iterations)
  double epsilon_start = 1.0, epsilon_end = 0.05;
  double epsilon_decay_steps = 20000;    ///< AV steps received over which epsilon falls linearly (the same clock for every approach)
  double checkpoint_every_s = 60;        ///< [s] between periodic checkpoints
  /// AV steps between the checkpoints kept for the greedy learning curve (RUN_DIR/curve,
  /// deploy/curve.sh evaluates them); 0: none
  int curve_every_env_steps = 0;
  std::string checkpoint_dir = "runs/local/checkpoints";
  int chunk_bytes = 1 << 20;             ///< weight chunk size on the wire [bytes]
  double claim_wait_s = 1.5;             ///< at start: listen this long for a learner already on the domain
  double checkpoint_serve_bytes_per_s = 0;  ///< pace of a checkpoint pulled over DDS [bytes/s]; 0: unpaced
  std::string device = "auto";
  RebalanceConfig rebalance;
  learner::DqnConfig dqn;
  learner::A2cConfig a2c;
};

/// The "prediction" section (VFN+P) is the prediction module's (predictor/prediction_config.hpp).
using PredictionConfig = predictor::PredictionConfig;

/// "fleet": what deploy/run-fleet.sh starts.
struct FleetSection {
  int actors = 2;            ///< actor processes
  double duration_s = 600;   ///< [s] of training
  long long max_episodes = 0;  ///< the learner stops once this many episodes were received in all (resumed ones included); 0: no limit
  /// the learner stops once this many AV steps were received in all (resumed ones included) and the
  /// rate limiter allows no more updates; 0: no limit. The budget that does not depend on the machine.
  long long max_env_steps = 0;
  /// the run's seed: the learner's network initialisation and minibatch draws, and the actors'
  /// episode seeds (actor id x 1000003 + seed x 1000000007) — training seeds of one config
  long long seed = 0;
};

/// "eval": foresight-eval's defaults.
struct EvalConfig {
  int episodes = 20;                    ///< per scenario
  std::vector<std::string> scenarios;   ///< default: the training scenario
};

struct FleetConfig {
  std::string path;       ///< the file it was read from
  nlohmann::json root;    ///< its contents with the approach preset filled in (for hashes and the checkpoint record)
  std::string approach = kDefaultApproach;
  std::string scenario = "highway";
  safety::SafetyConfig safety;  ///< the prioritizer the actors and the evaluator wrap the policy with
  PredictionConfig prediction;  ///< VFN+P: the HPN chain in the actors, the HPN trained by the learner
  env::EnvConfig env;     ///< of the training scenario
  ActorConfig actor;
  LearnerConfig learner;
  FleetSection fleet;
  EvalConfig eval;

  /// The environment of another scenario with the same observation and reward sections.
  env::EnvConfig env_for(const std::string& scenario_name) const;
  /// The run directory: the parent of learner.checkpoint_dir ("." if it has none).
  std::string run_dir() const;
  /// FNV-1a 64 of the file's JSON (keys sorted): which config a checkpoint was trained with.
  uint64_t hash() const;
};

/// The network input every process of the fleet builds (learner, actors, evaluator): the
/// observation's channels, height and width, and as frames the history stack (history_seconds *
/// policy_frequency + 1) of the training scenario followed, with prediction enabled, by the
/// prediction.horizon_steps predicted frames (s_t = [o_{t-N..t}, o'_{t+1..t+M}]), or 1 (the current
/// frame) for learner.network conv2d; trunk from learner.network, head from learner.algorithm
/// (a2c: actor-critic). One function, so that the processes of a fleet cannot disagree on it.
nets::NetworkShape network_shape(const FleetConfig& config);
/// VFN+P: the HPN every process of the fleet builds (learner, actors, evaluator): the
/// observation's layers, raster and K rows, a window of the history frames of network_shape(),
/// prediction.latent and prediction.maps.
predictor::HpnShape hpn_shape(const FleetConfig& config);

/// What a learner trains, which every actor sending to it must match (the handshake of issue 12:
/// the learner announces it on DDS, foresight/learner, and an actor that does not fit stops
/// instead of sending data the learner would throw away or acting with weights of another shape).
struct FleetContract {
  std::string approach;
  nets::NetworkShape network{1, 1, 1, 1};
  double frame_value_max = 1.0;  ///< the frame code of transitions
  int slots = 0;                 ///< AV slots per environment (the schedule's training slot is below it)
  int k_floats = 0;              ///< VFN+P: K floats per step (0: prediction off)
  int predicted_frames = 0;      ///< VFN+P: predicted frames per step
  int hpn_latent = 0, hpn_maps = 0;
  uint64_t config_hash = 0;      ///< FleetConfig::hash(): a difference alone is only reported
};
FleetContract fleet_contract(const FleetConfig& config);
/// What makes `actor` unfit for `learner`, one entry each ("history frames: actor 4, learner 3");
/// empty when it fits. The config hash is not compared (hosts may differ in their actor section).
std::vector<std::string> contract_mismatches(const FleetContract& learner, const FleetContract& actor);

/// Reads and validates every section of `path`. Throws ConfigError (file, key, what is allowed).
FleetConfig read_fleet_config(const std::string& path);
/// Same for a document already parsed (`path` only names it in messages).
FleetConfig read_fleet_config(const nlohmann::json& root, const std::string& path);

}  // namespace foresight::fleet
