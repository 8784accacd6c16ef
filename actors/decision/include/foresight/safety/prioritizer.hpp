// The safety prioritizer (paper Section "Safety Prioritizer", Algorithms 2 and 3; DESIGN.md
// "Decision"). Algorithm 2 checks one action of one agent: the ego is rolled out alone under the
// action with the simulator's own controller (sim::EgoRollout), the vehicles it perceives (its K
// rows: HVs and other AVs) are predicted by a kinematic look-ahead (predictor::LookAhead), and at
// each predicted policy step t+i, i = 1..M, ttc_i is the minimum TTC (ttc.hpp) between the ego's
// predicted box and theirs, over the step's `samples_per_step` evenly spaced instants in
// (t+i-1, t+i] (1: only at t+i, the paper's literal reading, which cannot see a contact before
// t+1: the ego can pass through a stopped car between t and t+1).
// safe_score = sum_i w_i min(ttc_i, cap) / sum_i w_i with w_i = decay^(i-1); the action is unsafe
// if safe_score < safe_th or any ttc_i < critical_th. Algorithm 3 tries actions in the policy's
// order and takes the first safe one; if none is safe it takes the one with the highest
// safe_score. The look-ahead runs once per agent and policy step (observe); a check is one ego
// rollout plus (M x samples) x vehicles box tests, and allocates nothing once warm. One object per
// thread (it keeps workspaces). Library foresight_safety (torch-free, DDS-free).
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/look_ahead.hpp"
#include "foresight/sim/rollout.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace foresight::safety {

struct SafetyConfig {
  bool enabled = false;         ///< the prioritizer masks actions (the approach presets turn it on)
  double safe_th_s = 3;         ///< safe_th: unsafe if safe_score < this [s]
  double critical_th_s = 1;     ///< critical_th: unsafe if any predicted ttc_i < this [s]
  double decay = 0.8;           ///< w_i = decay^(i-1) per predicted policy step [-]
  double horizon_s = 4;         ///< M = round(horizon_s * policy_frequency) predicted steps [s]
  double ttc_cap_s = 10;        ///< TTCs above it (infinite ones included) count as it in safe_score [s]
  double lateral_margin_m = 0;  ///< widens every box by this in total for the TTC (ttc.hpp) [m]
  /// TTC instants per predicted policy step; ttc_i is their minimum. Must divide the frames per
  /// policy step (15 at 15/1 Hz: 1, 3, 5, 15). 5: every 0.2 s, the kinematic history's rate [-]
  int samples_per_step = 5;
  std::string look_ahead = "cs";                                             ///< cs (Safe DQN) | gp-indirect (VFN) | hpn-gp (VFN+P)
  predictor::PredictorOptions gp = predictor::default_look_ahead_options();  ///< GP-indirect's options
};

/// Reads keys enabled, safe_th_s, critical_th_s, decay, horizon_s, ttc_cap_s, lateral_margin_m,
/// samples_per_step, look_ahead and gp (predictor::read_predictor_options; a gp section without `fixed` keeps the
/// default fixed hyperparameters, `"fixed": {}` fits every vehicle's series per call). Ranges:
/// thresholds [0, 1000] s, decay (0, 1], horizon [0.01, 60] s, cap [0.1, 1000] s and >= safe_th_s,
/// margin [0, 10] m, samples_per_step [1, 60]. Calls finish(); errors are ConfigErrors naming the file and key.
SafetyConfig read_safety_config(ConfigSection section);
/// Every key, as read_safety_config reads it back.
nlohmann::json to_json(const SafetyConfig& config);

struct ActionCheck {
  double safe_score = 0;  ///< weighted mean of the capped per-step minimum TTCs [s]
  double min_ttc = 0;     ///< smallest ttc_i over the horizon, uncapped (infinity: nothing ever closes) [s]
  bool safe = false;
};

struct SafeChoice {
  sim::MetaAction action = sim::MetaAction::kIdle;
  std::vector<sim::MetaAction> masked;                  ///< tried, unsafe, not taken, in the order tried
  bool fallback = false;                                ///< no action was safe: the highest safe_score was taken
  std::array<ActionCheck, sim::kActionCount> checks{};  ///< by action index; valid where `checked`
  std::array<bool, sim::kActionCount> checked{};
};

class SafetyPrioritizer {
 public:
  /// The look-ahead config.look_ahead names, made by predictor::make_look_ahead (for "hpn-gp" from
  /// `chain`, the predictions of the HPN chain that runs before every decision). Throws
  /// std::invalid_argument for an unknown look-ahead, and for "hpn-gp" without a chain.
  explicit SafetyPrioritizer(const SafetyConfig& config, const std::vector<predictor::ChainPrediction>* chain = nullptr);
  /// With a look-ahead made by the caller (config.look_ahead only names it in messages).
  SafetyPrioritizer(const SafetyConfig& config, std::unique_ptr<predictor::LookAhead> look_ahead);

  /// Predicts agent k's perceived vehicles once (the look-ahead) for this policy step; then
  /// check()/choose() reuse them. check()/choose() observe by themselves when the agent was not
  /// observed at this simulation time and ego state (so after a reset or a step they never use
  /// stale predictions). An agent whose vehicle has left the road predicts nothing.
  void observe(const env::MultiAgentEnv& env, int agent);
  /// Algorithm 2 for action `a` of agent `agent`. An agent whose vehicle has left the road gets
  /// {ttc_cap_s, infinity, safe}. The result is kept until the next observation, so checking the
  /// same action again (e.g. the proposed action, then choose()) costs nothing. A scene changed by
  /// hand without a simulation step (tests) needs an explicit observe().
  ActionCheck check(const env::MultiAgentEnv& env, int agent, sim::MetaAction a);
  /// Algorithm 3: tries actions in `order` (first = preferred, a permutation of the 5 actions),
  /// takes the first safe one; if none is safe, the one with the highest safe_score (all 5 are then
  /// checked; ties go to the earlier in `order`). Throws std::invalid_argument if `order` is not a
  /// permutation.
  SafeChoice choose(const env::MultiAgentEnv& env, int agent,
                    const std::array<sim::MetaAction, sim::kActionCount>& order);
  /// The same into `out`, reusing its buffers (no allocation once warm).
  void choose(const env::MultiAgentEnv& env, int agent, const std::array<sim::MetaAction, sim::kActionCount>& order,
              SafeChoice* out);

  const SafetyConfig& config() const { return config_; }
  const char* look_ahead_name() const { return look_ahead_->name(); }
  /// M, the predicted policy steps (0 before the first observe()).
  int steps() const { return static_cast<int>(weights_.size()); }
  /// w_i, i = 1..M.
  const std::vector<double>& weights() const { return weights_; }
  /// ttc_i of the last check() [s], one per predicted step, uncapped (infinity: no vehicle ever
  /// touches the ego).
  const std::vector<double>& last_ttcs() const { return ttcs_; }
  /// The perceived vehicles' predictions of agent k's last observe().
  const std::vector<predictor::PerceivedFuture>& futures(int agent) const;

 private:
  struct AgentState {
    bool observed = false;
    double time = 0;
    double x = 0, y = 0, v = 0, psi = 0;  // the ego when observed
    int index = -1;                       // the ego's list index when observed, -1: not on the road
    std::vector<predictor::PerceivedFuture> futures;
    // check() results of this observation, by action (a check is a function of the observed
    // scene and the action only): choose() after check() re-uses them
    std::array<ActionCheck, sim::kActionCount> checks{};
    std::array<bool, sim::kActionCount> checked{};
    std::vector<double> ttcs;  // kActionCount x M
  };
  void prepare(const env::MultiAgentEnv& env);
  AgentState& current(const env::MultiAgentEnv& env, int agent);
  ActionCheck evaluate(const env::MultiAgentEnv& env, const AgentState& st, sim::MetaAction a);

  SafetyConfig config_;
  std::unique_ptr<predictor::LookAhead> look_ahead_;
  std::unique_ptr<sim::EgoRollout> rollout_;
  int policy_frequency_ = 0, simulation_frequency_ = 0;
  std::vector<double> weights_, ttcs_, times_;
  double weight_sum_ = 0;
  std::vector<AgentState> agents_;
};

/// Algorithm 3's order in training: each position is, with probability epsilon, a uniformly random
/// action among those not yet listed, else the highest-Q one among them (the lowest index on ties).
/// epsilon 0: the Q order (no draws).
std::array<sim::MetaAction, sim::kActionCount> exploration_order(const float* q, double epsilon, RandomStream& rng);

/// A stochastic policy's order (A2C's actor, on-policy): each position is drawn from softmax(logits)
/// over the actions not yet listed (sampling without replacement), so the first is a sample of
/// pi(.|s) and a prioritizer, if one is on, gets the policy's further proposals in order.
std::array<sim::MetaAction, sim::kActionCount> sampled_order(const float* logits, RandomStream& rng);

}  // namespace foresight::safety
