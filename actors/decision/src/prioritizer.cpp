#include "foresight/safety/prioritizer.hpp"

#include "foresight/predictor/predictor_config.hpp"
#include "foresight/safety/ttc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace foresight::safety {

SafetyConfig read_safety_config(ConfigSection s) {
  SafetyConfig c;
  c.enabled = s.boolean("enabled", c.enabled);
  c.safe_th_s = s.number("safe_th_s", c.safe_th_s, 0.0, 1000.0);
  c.critical_th_s = s.number("critical_th_s", c.critical_th_s, 0.0, 1000.0);
  c.decay = s.number("decay", c.decay, 1e-9, 1.0);
  c.horizon_s = s.number("horizon_s", c.horizon_s, 0.01, 60.0);
  c.ttc_cap_s = s.number("ttc_cap_s", c.ttc_cap_s, 0.1, 1000.0);
  if (c.ttc_cap_s < c.safe_th_s) s.fail("ttc_cap_s", "must be at least safe_th_s (every action would be unsafe)");
  c.lateral_margin_m = s.number("lateral_margin_m", c.lateral_margin_m, 0.0, 10.0);
  c.samples_per_step = s.integer("samples_per_step", c.samples_per_step, 1, 60);
  c.look_ahead = s.choice("look_ahead", c.look_ahead, predictor::look_ahead_names());
  if (s.has("gp")) {
    ConfigSection gp = s.section("gp");
    const bool has_fixed = gp.has("fixed");
    c.gp = predictor::read_predictor_options(gp);
    if (!has_fixed) {
      const predictor::PredictorOptions d = predictor::default_look_ahead_options();
      c.gp.speed = d.speed;
      c.gp.heading = d.heading;
    }
  }
  s.finish();
  return c;
}

nlohmann::json to_json(const SafetyConfig& c) {
  nlohmann::json gp = predictor::to_json(c.gp);
  if (!gp.contains("fixed")) gp["fixed"] = nlohmann::json::object();  // per-vehicle fits, as read back
  return {{"enabled", c.enabled},
          {"safe_th_s", c.safe_th_s},
          {"critical_th_s", c.critical_th_s},
          {"decay", c.decay},
          {"horizon_s", c.horizon_s},
          {"ttc_cap_s", c.ttc_cap_s},
          {"lateral_margin_m", c.lateral_margin_m},
          {"samples_per_step", c.samples_per_step},
          {"look_ahead", c.look_ahead},
          {"gp", gp}};
}

SafetyPrioritizer::SafetyPrioritizer(const SafetyConfig& config, const std::vector<predictor::ChainPrediction>* chain)
    : config_(config), look_ahead_(predictor::make_look_ahead(config.look_ahead, config.gp, chain)) {}

SafetyPrioritizer::SafetyPrioritizer(const SafetyConfig& config, std::unique_ptr<predictor::LookAhead> look_ahead)
    : config_(config), look_ahead_(std::move(look_ahead)) {
  if (!look_ahead_) throw std::invalid_argument("safety prioritizer: no look-ahead given");
}

void SafetyPrioritizer::prepare(const env::MultiAgentEnv& env) {
  const auto& sc = env.config().scenario;
  if (rollout_ && sc.policy_frequency == policy_frequency_ && sc.simulation_frequency == simulation_frequency_) return;
  const int m = static_cast<int>(std::lround(config_.horizon_s * sc.policy_frequency));
  if (m < 1) {
    throw std::invalid_argument("safety prioritizer: horizon_s " + std::to_string(config_.horizon_s) +
                                " s is shorter than half a policy step at " + std::to_string(sc.policy_frequency) +
                                " Hz");
  }
  const int frames = sc.simulation_frequency / sc.policy_frequency;
  if (frames % config_.samples_per_step != 0) {
    throw std::invalid_argument("safety prioritizer: samples_per_step " + std::to_string(config_.samples_per_step) +
                                " does not divide the " + std::to_string(frames) +
                                " simulation frames of a policy step");
  }
  rollout_ = std::make_unique<sim::EgoRollout>(sim::EgoRollout::for_scenario(sc, m, config_.samples_per_step));
  policy_frequency_ = sc.policy_frequency;
  simulation_frequency_ = sc.simulation_frequency;
  weights_.resize(static_cast<size_t>(m));
  ttcs_.assign(static_cast<size_t>(m), kNoCollision);
  times_.resize(static_cast<size_t>(m) * config_.samples_per_step);
  weight_sum_ = 0;
  double w = 1;
  for (int i = 0; i < m; ++i) {
    weights_[static_cast<size_t>(i)] = w;
    weight_sum_ += w;
    w *= config_.decay;
  }
  for (auto& a : agents_) a.observed = false;
}

void SafetyPrioritizer::observe(const env::MultiAgentEnv& env, int agent) {
  if (agent < 0 || agent >= env.agent_count()) {
    throw std::invalid_argument("safety prioritizer: agent " + std::to_string(agent) +
                                " out of range (the environment has " + std::to_string(env.agent_count()) + " agents)");
  }
  prepare(env);
  if (agents_.size() < static_cast<size_t>(env.agent_count())) agents_.resize(static_cast<size_t>(env.agent_count()));
  AgentState& st = agents_[static_cast<size_t>(agent)];
  const double now = env.simulation().time();
  st.observed = true;
  st.checked.fill(false);
  st.time = now;
  st.index = env.simulation().av_index(agent);
  if (st.index < 0) {
    st.futures.clear();
    return;
  }
  const sim::Vehicle& ego = env.simulation().road().vehicles()[static_cast<size_t>(st.index)];
  st.x = ego.position.x;
  st.y = ego.position.y;
  st.v = ego.speed;
  st.psi = ego.heading;
  const double sample = 1.0 / (static_cast<double>(policy_frequency_) * config_.samples_per_step);  // [s]
  for (size_t j = 0; j < times_.size(); ++j) times_[j] = now + static_cast<double>(j + 1) * sample;
  look_ahead_->predict(env, agent, times_, &st.futures);
}

SafetyPrioritizer::AgentState& SafetyPrioritizer::current(const env::MultiAgentEnv& env, int agent) {
  if (agent < 0 || agent >= env.agent_count()) {
    throw std::invalid_argument("safety prioritizer: agent " + std::to_string(agent) +
                                " out of range (the environment has " + std::to_string(env.agent_count()) + " agents)");
  }
  bool fresh = static_cast<size_t>(agent) < agents_.size() && rollout_ &&
               env.config().scenario.policy_frequency == policy_frequency_ &&
               env.config().scenario.simulation_frequency == simulation_frequency_;
  if (fresh) {
    const AgentState& st = agents_[static_cast<size_t>(agent)];
    const int index = env.simulation().av_index(agent);
    fresh = st.observed && st.time == env.simulation().time() && st.index == index;
    if (fresh && index >= 0) {
      const sim::Vehicle& ego = env.simulation().road().vehicles()[static_cast<size_t>(index)];
      fresh = st.x == ego.position.x && st.y == ego.position.y && st.v == ego.speed && st.psi == ego.heading;
    }
  }
  if (!fresh) observe(env, agent);
  return agents_[static_cast<size_t>(agent)];
}

const std::vector<predictor::PerceivedFuture>& SafetyPrioritizer::futures(int agent) const {
  return agents_.at(static_cast<size_t>(agent)).futures;
}

ActionCheck SafetyPrioritizer::check(const env::MultiAgentEnv& env, int agent, sim::MetaAction a) {
  AgentState& st = current(env, agent);
  const size_t m = weights_.size();
  const size_t ak = static_cast<size_t>(a);
  if (ak >= static_cast<size_t>(sim::kActionCount)) throw std::invalid_argument("safety prioritizer: not an action");
  if (st.ttcs.size() != m * sim::kActionCount) st.ttcs.resize(m * sim::kActionCount);
  if (st.checked[ak]) {
    std::copy_n(st.ttcs.begin() + static_cast<std::ptrdiff_t>(ak * m), m, ttcs_.begin());
    return st.checks[ak];
  }
  st.checked[ak] = true;
  st.checks[ak] = evaluate(env, st, a);
  std::copy_n(ttcs_.begin(), m, st.ttcs.begin() + static_cast<std::ptrdiff_t>(ak * m));
  return st.checks[ak];
}

ActionCheck SafetyPrioritizer::evaluate(const env::MultiAgentEnv& env, const AgentState& st, sim::MetaAction a) {
  const size_t m = weights_.size();
  if (st.index < 0) {
    std::fill(ttcs_.begin(), ttcs_.end(), kNoCollision);
    return {config_.ttc_cap_s, kNoCollision, true};
  }
  const std::vector<sim::RolloutPose>& poses = rollout_->run(env.simulation().road(), st.index, a);
  const size_t per_step = static_cast<size_t>(config_.samples_per_step);
  double weighted = 0, min_ttc = kNoCollision;
  bool critical = false;
  for (size_t i = 0; i < m; ++i) {
    double ttc = kNoCollision;
    for (size_t j = i * per_step; j < (i + 1) * per_step; ++j) {
      const sim::RolloutPose& p = poses[j];
      const BoxState ego{p.x, p.y, p.psi, p.v, p.length, p.width};
      for (const predictor::PerceivedFuture& f : st.futures) {
        const predictor::KinematicState& s = f.states[j];
        ttc = std::min(
            ttc, time_to_collision(ego, BoxState{s.x, s.y, s.psi, s.v, f.length, f.width}, config_.lateral_margin_m));
      }
    }
    ttcs_[i] = ttc;
    min_ttc = std::min(min_ttc, ttc);
    critical |= ttc < config_.critical_th_s;
    weighted += weights_[i] * std::min(ttc, config_.ttc_cap_s);
  }
  const double score = weighted / weight_sum_;
  return {score, min_ttc, !critical && !(score < config_.safe_th_s)};
}

SafeChoice SafetyPrioritizer::choose(const env::MultiAgentEnv& env, int agent,
                                     const std::array<sim::MetaAction, sim::kActionCount>& order) {
  SafeChoice c;
  choose(env, agent, order, &c);
  return c;
}

void SafetyPrioritizer::choose(const env::MultiAgentEnv& env, int agent,
                               const std::array<sim::MetaAction, sim::kActionCount>& order, SafeChoice* out) {
  std::array<bool, sim::kActionCount> seen{};
  for (sim::MetaAction a : order) {
    const int k = static_cast<int>(a);
    if (k < 0 || k >= sim::kActionCount || seen[static_cast<size_t>(k)]) {
      throw std::invalid_argument("safety prioritizer: the action order must list each of the 5 actions once");
    }
    seen[static_cast<size_t>(k)] = true;
  }
  out->masked.clear();
  out->fallback = false;
  out->checked.fill(false);
  for (sim::MetaAction a : order) {
    const size_t k = static_cast<size_t>(a);
    out->checks[k] = check(env, agent, a);
    out->checked[k] = true;
    if (out->checks[k].safe) {
      out->action = a;
      return;
    }
    out->masked.push_back(a);
  }
  // Nothing is safe: the highest safe_score, the earlier in `order` on ties.
  size_t best = 0;
  for (size_t j = 1; j < order.size(); ++j) {
    if (out->checks[static_cast<size_t>(order[j])].safe_score >
        out->checks[static_cast<size_t>(order[best])].safe_score)
      best = j;
  }
  out->action = order[best];
  out->fallback = true;
  out->masked.erase(out->masked.begin() + static_cast<std::ptrdiff_t>(best));
}

std::array<sim::MetaAction, sim::kActionCount> exploration_order(const float* q, double epsilon, RandomStream& rng) {
  std::array<int, sim::kActionCount> left{};
  for (int k = 0; k < sim::kActionCount; ++k) left[static_cast<size_t>(k)] = k;
  int n = sim::kActionCount;
  std::array<sim::MetaAction, sim::kActionCount> order{};
  for (int pos = 0; pos < sim::kActionCount; ++pos) {
    int pick = 0;  // position in left[0, n)
    if (n > 1 && epsilon > 0 && rng.uniform() < epsilon) {
      pick = rng.integer(n);
    } else {
      for (int j = 1; j < n; ++j) {
        if (q[left[static_cast<size_t>(j)]] > q[left[static_cast<size_t>(pick)]]) pick = j;
      }
    }
    order[static_cast<size_t>(pos)] = static_cast<sim::MetaAction>(left[static_cast<size_t>(pick)]);
    for (int j = pick; j + 1 < n; ++j) left[static_cast<size_t>(j)] = left[static_cast<size_t>(j + 1)];
    --n;
  }
  return order;
}

std::array<sim::MetaAction, sim::kActionCount> sampled_order(const float* logits, RandomStream& rng) {
  double top = logits[0];
  for (int a = 1; a < sim::kActionCount; ++a) top = std::max(top, static_cast<double>(logits[a]));
  std::array<double, sim::kActionCount> w{};
  for (int a = 0; a < sim::kActionCount; ++a) w[static_cast<size_t>(a)] = std::exp(logits[a] - top);  // stable softmax
  std::array<sim::MetaAction, sim::kActionCount> order{};
  for (int pos = 0; pos < sim::kActionCount; ++pos) {
    double total = 0;
    for (double x : w) total += x > 0 ? x : 0.0;
    double u = rng.uniform() * total;
    int pick = -1, last = -1;
    for (int a = 0; a < sim::kActionCount; ++a) {
      if (w[static_cast<size_t>(a)] <= 0) continue;
      last = a;
      if (u < w[static_cast<size_t>(a)]) {
        pick = a;
        break;
      }
      u -= w[static_cast<size_t>(a)];
    }
    if (pick < 0) pick = last;  // rounding at the right edge
    if (pick < 0) {  // every remaining weight underflowed to 0: the lowest index not yet listed
      for (int a = 0; a < sim::kActionCount && pick < 0; ++a) {
        bool listed = false;
        for (int j = 0; j < pos; ++j) listed |= static_cast<int>(order[static_cast<size_t>(j)]) == a;
        if (!listed) pick = a;
      }
    }
    order[static_cast<size_t>(pos)] = static_cast<sim::MetaAction>(pick);
    w[static_cast<size_t>(pick)] = -1;  // listed
  }
  return order;
}

}  // namespace foresight::safety
