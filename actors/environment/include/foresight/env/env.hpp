// The multi-agent environment the agents train in: a Simulation plus, per AV, a history of
// VelocityMaps and kinematic matrices, the per-agent social reward, done flags, the step's events
// and the episode's metrics. Buffers are sized at construction; step() does not allocate on the
// highway, merge, exit and roundabout scenarios (the intersection spawns vehicles).
#pragma once

#include "foresight/env/observation.hpp"
#include "foresight/env/reward.hpp"
#include "foresight/sim/scenario.hpp"

#include <functional>
#include <string>
#include <vector>

namespace foresight::env {

struct EnvConfig {
  sim::ScenarioConfig scenario;
  ObservationConfig observation;
  RewardConfig reward;
};

/// Defaults for a scenario: the fast observation preset, the reward speed range from the AV grid.
EnvConfig default_env_config(sim::ScenarioKind kind);
/// From a JSON root {"<scenario>": {...}, "observation": {...}, "reward": {...}} (all optional);
/// every scenario section is validated, unknown top-level keys are errors except
/// `other_sections`, which belong to other readers of the same file.
EnvConfig read_env_config(const nlohmann::json& root, const std::string& file, sim::ScenarioKind kind,
                          const std::vector<std::string>& other_sections = {});

struct AgentStep {
  int vehicle_id = -1;
  double reward = 0;      ///< R_i of the last step (0 once done)
  bool done = false;      ///< crashed, arrived (intersection, roundabout) or out of time
  /// done only because the episode's time limit was reached (not crashed, not arrived): a
  /// truncation, not a terminal state; the learner bootstraps it (Pardo et al. 2018)
  bool truncated = false;
  bool crashed = false;
  double distance = 0;    ///< [m] travelled in the last step
};

struct KinematicSample {
  double t, x, y, v, psi;  ///< [s], [m], [m], [m/s], [rad] in world coordinates
};

struct EpisodeMetrics {
  std::string scenario, behaviour;
  uint64_t seed = 0;
  int steps = 0;
  bool crashed = false;       ///< at least one vehicle crashed (the paper's C counts these)
  bool av_crash = false;      ///< a crash involved an AV (with an HV, another AV or an obstacle)
  bool hv_only_crash = false; ///< a crash between two HVs (or an HV and an obstacle), no AV in it
  int av_crashes = 0;
  double dt_av = 0;           ///< mean distance travelled by the AVs [m] (the paper's DT)
  double dt_all = 0;          ///< mean over every vehicle present at the end [m]
  int mission = -1;           ///< -1 no mission vehicle, 0 failed, 1 succeeded
  std::vector<double> returns;  ///< per agent
  // Filled by the policy's safety prioritizer (0 from the environment): actions it masked as
  // unsafe, and steps where no action was safe (the highest safe_score was taken), over the AVs.
  int masked = 0;
  int fallbacks = 0;
};

class MultiAgentEnv {
 public:
  explicit MultiAgentEnv(EnvConfig config);

  void reset(uint64_t seed);
  /// One policy step; actions[k] for agent k (ignored once the agent is done).
  void step(const sim::MetaAction* actions);

  int agent_count() const { return static_cast<int>(agents_.size()); }
  bool episode_done() const { return episode_done_; }
  const AgentStep& agent(int k) const { return agents_[k]; }
  const EnvConfig& config() const { return config_; }
  const sim::Simulation& simulation() const { return sim_; }
  const sim::PolicyStepEvents& events() const { return *events_; }
  /// Called after every simulation frame (videos); see Simulation::set_frame_callback.
  void set_frame_callback(std::function<void(const sim::Road&)> callback) { sim_.set_frame_callback(std::move(callback)); }

  /// Frames in a stack: history_seconds * policy_frequency past frames plus the current one.
  int history_length() const { return history_; }
  /// VM of agent k `age` policy steps ago (0 = now), [C][H][W]. At reset every slot holds the
  /// initial frame.
  const float* vm_frame(int k, int age) const;
  const float* k_frame(int k, int age) const;
  /// Vehicle ids of the rows of agent k's current K (k_frame(k, 0)): k_rows() ids, row 0 the ego,
  /// -1 for a padding row.
  const int* k_row_ids(int k) const { return k_ids_.data() + static_cast<size_t>(config_.observation.k_rows()) * k; }
  /// The whole VM stack oldest first: history_length() * frame_floats() floats.
  void copy_vm_stack(int k, float* out) const;
  /// The newest `frames` frames of it, oldest first (what a network that reads fewer frames than
  /// the history takes, e.g. the conv2d network's current frame). std::invalid_argument unless
  /// 1 <= frames <= history_length().
  void copy_vm_stack(int k, float* out, int frames) const;
  /// Kinematic history of a vehicle (oldest first, at kinematic_rate over history_seconds);
  /// returns the number of samples written (at most max).
  int kinematic_track(int vehicle_id, KinematicSample* out, int max) const;

  EpisodeMetrics metrics() const;

 private:
  void observe_all();
  void record_kinematics(const sim::Road& road);
  void sample_kinematics(const sim::Road& road, double t);

  EnvConfig config_;
  sim::Simulation sim_;
  const sim::PolicyStepEvents* events_ = nullptr;
  std::vector<AgentStep> agents_;
  std::vector<double> returns_;
  bool episode_done_ = false;
  bool any_crash_ = false, av_crash_ = false, hv_only_crash_ = false;
  uint64_t seed_ = 0;

  int history_ = 1;
  int head_ = 0;                          // ring position of the current frame
  std::vector<std::vector<float>> vm_;    // per agent: history_ frames
  std::vector<std::vector<float>> k_;
  std::vector<int> k_ids_;                // per agent: the current K's row vehicle ids
  std::vector<int> av_indices_;
  std::vector<unsigned char> visible_;

  // per vehicle id
  std::vector<double> prev_distance_;
  std::vector<unsigned char> prev_crashed_;
  StepMetrics step_metrics_;

  int kin_stride_ = 3, kin_capacity_ = 11, frame_counter_ = 0;
  std::vector<std::vector<KinematicSample>> kin_;  // per vehicle id: ring of kin_capacity_
  std::vector<int> kin_count_;
};

/// C (%), DT and mission success over many episodes, per scenario and behaviour mix; the JSON
/// gives C's and DT's 95 % confidence intervals (foresight/common/stats.hpp).
class MetricsAggregator {
 public:
  struct Row {
    std::string scenario, behaviour;
    int episodes = 0, crashed = 0, av_crashed = 0, hv_only_crashed = 0, missions = 0, mission_successes = 0;
    double dt_sum = 0, dt_sq_sum = 0, dt_all_sum = 0, return_sum = 0;
    long masked = 0, fallbacks = 0;
    static double percent(int n, int of) { return of ? 100.0 * n / of : 0.0; }
    double crash_percent() const { return percent(crashed, episodes); }
    double av_crash_percent() const { return percent(av_crashed, episodes); }
    double hv_only_crash_percent() const { return percent(hv_only_crashed, episodes); }
    double dt_mean() const { return episodes ? dt_sum / episodes : 0.0; }
    double dt_all_mean() const { return episodes ? dt_all_sum / episodes : 0.0; }
    double masked_per_episode() const { return episodes ? static_cast<double>(masked) / episodes : 0.0; }
    double fallbacks_per_episode() const { return episodes ? static_cast<double>(fallbacks) / episodes : 0.0; }
    double mean_return() const { return episodes ? return_sum / episodes : 0.0; }
  };
  void add(const EpisodeMetrics& m);
  const std::vector<Row>& rows() const { return rows_; }
  nlohmann::json to_json() const;
  std::string table() const;

 private:
  std::vector<Row> rows_;
};

}  // namespace foresight::env
