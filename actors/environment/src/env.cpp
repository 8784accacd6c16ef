#include "foresight/env/env.hpp"

#include "foresight/common/stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>

namespace foresight::env {
using sim::MetaAction;
using sim::ScenarioKind;
using sim::Vehicle;

EnvConfig default_env_config(ScenarioKind kind) {
  EnvConfig c;
  c.scenario = sim::default_scenario_config(kind);
  c.observation = observation_preset("fast");
  c.reward.speed_min = c.scenario.av_target_speeds.front();
  c.reward.speed_max = c.scenario.av_target_speeds.back();
  return c;
}

EnvConfig read_env_config(const nlohmann::json& root, const std::string& file, ScenarioKind kind,
                          const std::vector<std::string>& other_sections) {
  ConfigSection r(&root, file);
  for (const auto& name : other_sections) r.mark_used(name);
  EnvConfig c = default_env_config(kind);
  for (size_t k = 0; k < sim::scenario_names().size(); ++k) {
    const auto sc = sim::read_scenario_config(static_cast<ScenarioKind>(k), r.section(sim::scenario_names()[k]));
    if (sc.kind == kind) c.scenario = sc;
  }
  c.observation = read_observation_config(r.section("observation"));
  c.reward = read_reward_config(r.section("reward"), c.scenario.av_target_speeds.front(),
                                c.scenario.av_target_speeds.back());
  r.finish();
  return c;
}

MultiAgentEnv::MultiAgentEnv(EnvConfig config) : config_(std::move(config)), sim_(config_.scenario) {
  const auto& sc = config_.scenario;
  history_ = 1 + static_cast<int>(std::lround(config_.observation.history_seconds * sc.policy_frequency));
  kin_stride_ = std::max(1, static_cast<int>(std::lround(sc.simulation_frequency / config_.observation.kinematic_rate)));
  kin_capacity_ = 1 + static_cast<int>(std::lround(config_.observation.history_seconds * sc.simulation_frequency / kin_stride_));
  sim_.set_frame_callback([this](const sim::Road& road) { record_kinematics(road); });
  reset(0);
}

void MultiAgentEnv::record_kinematics(const sim::Road& road) {
  ++frame_counter_;
  if (frame_counter_ % kin_stride_ == 0) sample_kinematics(road, static_cast<double>(frame_counter_) / config_.scenario.simulation_frequency);
}

void MultiAgentEnv::sample_kinematics(const sim::Road& road, double t) {
  for (const auto& v : road.vehicles()) {
    if (v.id >= static_cast<int>(kin_.size())) {
      kin_.resize(v.id + 1);
      kin_count_.resize(v.id + 1, 0);
    }
    auto& ring = kin_[v.id];
    if (ring.size() != static_cast<size_t>(kin_capacity_)) ring.resize(kin_capacity_);
    ring[kin_count_[v.id] % kin_capacity_] = {t, v.position.x, v.position.y, v.speed, v.heading};
    ++kin_count_[v.id];
  }
}

int MultiAgentEnv::kinematic_track(int vehicle_id, KinematicSample* out, int max) const {
  if (vehicle_id < 0 || vehicle_id >= static_cast<int>(kin_.size())) return 0;
  const int count = kin_count_[vehicle_id];
  const int n = std::min({count, kin_capacity_, max});
  for (int k = 0; k < n; ++k) out[k] = kin_[vehicle_id][(count - n + k) % kin_capacity_];
  return n;
}

void MultiAgentEnv::reset(uint64_t seed) {
  seed_ = seed;
  frame_counter_ = 0;
  for (auto& c : kin_count_) c = 0;
  sim_.reset(seed);
  events_ = nullptr;
  const int n = sim_.av_count();
  agents_.assign(n, AgentStep{});
  returns_.assign(n, 0.0);
  for (int k = 0; k < n; ++k) agents_[k].vehicle_id = sim_.av_id(k);
  episode_done_ = false;
  any_crash_ = av_crash_ = hv_only_crash_ = false;
  const size_t frame = config_.observation.frame_floats();
  const size_t kf = static_cast<size_t>(config_.observation.k_rows()) * ObservationConfig::kColumns;
  vm_.resize(n);
  k_.resize(n);
  k_ids_.assign(static_cast<size_t>(n) * config_.observation.k_rows(), -1);
  for (int k = 0; k < n; ++k) {
    vm_[k].resize(frame * history_);
    k_[k].resize(kf * history_);
  }
  prev_distance_.assign(prev_distance_.size(), 0.0);
  prev_crashed_.assign(prev_crashed_.size(), 0);
  head_ = 0;
  sample_kinematics(sim_.road(), 0.0);  // the initial state is the first kinematic sample
  observe_all();
  // fill the history with the initial frame
  for (int k = 0; k < n; ++k) {
    for (int age = 1; age < history_; ++age) {
      std::memcpy(vm_[k].data() + frame * ((head_ + age) % history_), vm_[k].data() + frame * head_, frame * sizeof(float));
      std::memcpy(k_[k].data() + kf * ((head_ + age) % history_), k_[k].data() + kf * head_, kf * sizeof(float));
    }
  }
}

void MultiAgentEnv::observe_all() {
  const auto& road = sim_.road();
  const int n = agent_count();
  av_indices_.resize(n);
  for (int k = 0; k < n; ++k) av_indices_[k] = sim_.av_index(k);
  const size_t frame = config_.observation.frame_floats();
  const size_t kf = static_cast<size_t>(config_.observation.k_rows()) * ObservationConfig::kColumns;
  for (int k = 0; k < n; ++k) {
    const int i = av_indices_[k];
    if (i < 0) continue;
    perceived_vehicles(road, config_.observation, i, av_indices_, &visible_);
    render_velocity_map(road, config_.observation, i, visible_, vm_[k].data() + frame * head_);
    kinematic_matrix(road, config_.observation, i, visible_, k_[k].data() + kf * head_,
                     k_ids_.data() + static_cast<size_t>(config_.observation.k_rows()) * k);
  }
}

const float* MultiAgentEnv::vm_frame(int k, int age) const {
  const int slot = ((head_ - age) % history_ + history_) % history_;
  return vm_[k].data() + config_.observation.frame_floats() * slot;
}

const float* MultiAgentEnv::k_frame(int k, int age) const {
  const int slot = ((head_ - age) % history_ + history_) % history_;
  return k_[k].data() + static_cast<size_t>(config_.observation.k_rows()) * ObservationConfig::kColumns * slot;
}

void MultiAgentEnv::copy_vm_stack(int k, float* out) const { copy_vm_stack(k, out, history_); }

void MultiAgentEnv::copy_vm_stack(int k, float* out, int frames) const {
  if (frames < 1 || frames > history_)
    throw std::invalid_argument("copy_vm_stack: " + std::to_string(frames) + " frames of a history of " +
                                std::to_string(history_));
  const size_t frame = config_.observation.frame_floats();
  for (int age = frames - 1; age >= 0; --age) {
    std::memcpy(out, vm_frame(k, age), frame * sizeof(float));
    out += frame;
  }
}

void MultiAgentEnv::step(const MetaAction* actions) {
  if (episode_done_) throw std::logic_error("step() after the episode ended: call reset()");
  const int n = agent_count();
  thread_local std::vector<MetaAction> applied;
  applied.assign(actions, actions + n);
  for (int k = 0; k < n; ++k) {
    if (agents_[k].done) applied[k] = MetaAction::kIdle;
  }
  events_ = &sim_.step(applied.data());
  const auto& road = sim_.road();
  const auto& vs = road.vehicles();
  // per-vehicle metrics of this step
  int max_id = 0;
  for (const auto& v : vs) max_id = std::max(max_id, v.id);
  if (static_cast<int>(prev_distance_.size()) <= max_id) {
    prev_distance_.resize(max_id + 1, 0.0);
    prev_crashed_.resize(max_id + 1, 0);
  }
  step_metrics_.crashed_now.resize(vs.size());
  step_metrics_.distance.resize(vs.size());
  for (size_t i = 0; i < vs.size(); ++i) {
    const Vehicle& v = vs[i];
    step_metrics_.crashed_now[i] = v.crashed && !prev_crashed_[v.id];
    step_metrics_.distance[i] = v.distance_travelled - prev_distance_[v.id];
    prev_crashed_[v.id] = v.crashed;
    prev_distance_[v.id] = v.distance_travelled;
    any_crash_ |= v.crashed;
  }
  for (const sim::CrashEvent& c : events_->frames.crashes) {
    auto is_av = [this](int id) {
      for (const AgentStep& a : agents_)
        if (a.vehicle_id == id) return true;
      return false;
    };
    const bool av = is_av(c.a) || (c.b >= 0 && is_av(c.b));
    av_crash_ |= av;
    hv_only_crash_ |= !av;
  }
  const bool arrival_ends = config_.scenario.kind == ScenarioKind::kIntersection ||
                            config_.scenario.kind == ScenarioKind::kRoundabout;
  bool all_done = true;
  for (int k = 0; k < n; ++k) {
    AgentStep& a = agents_[k];
    const int i = sim_.av_index(k);
    if (a.done || i < 0) {
      a.reward = 0;
      a.distance = 0;
      continue;
    }
    a.reward = social_reward(config_.reward, road, i, step_metrics_, events_->mission_success);
    a.distance = step_metrics_.distance[i];
    a.crashed = vs[i].crashed;
    const bool terminal = a.crashed || (arrival_ends && sim_.reached_goal(vs[i]));
    a.done = terminal || sim_.done();
    a.truncated = !terminal && sim_.done();
    returns_[k] += a.reward;
    all_done &= a.done;
  }
  episode_done_ = all_done || sim_.done();
  head_ = (head_ + 1) % history_;
  observe_all();
}

EpisodeMetrics MultiAgentEnv::metrics() const {
  EpisodeMetrics m;
  m.scenario = config_.scenario.name;
  m.behaviour = config_.scenario.behaviour;
  m.seed = seed_;
  m.steps = sim_.steps();
  m.crashed = any_crash_ || sim_.any_crash();
  m.av_crash = av_crash_;
  m.hv_only_crash = hv_only_crash_;
  const auto& road = sim_.road();
  double dt = 0;
  int avs = 0;
  for (int k = 0; k < agent_count(); ++k) {
    const int i = sim_.av_index(k);
    if (i < 0) continue;
    dt += road.vehicles()[i].distance_travelled;
    m.av_crashes += road.vehicles()[i].crashed;
    ++avs;
  }
  m.dt_av = avs ? dt / avs : 0;
  double all = 0;
  for (const auto& v : road.vehicles()) all += v.distance_travelled;
  m.dt_all = road.vehicle_count() ? all / road.vehicle_count() : 0;
  m.mission = sim_.mission_id() < 0 ? -1 : sim_.mission_done() ? 1 : 0;
  m.returns = returns_;
  return m;
}

void MetricsAggregator::add(const EpisodeMetrics& m) {
  Row* row = nullptr;
  for (auto& r : rows_) {
    if (r.scenario == m.scenario && r.behaviour == m.behaviour) row = &r;
  }
  if (!row) {
    rows_.push_back(Row{m.scenario, m.behaviour});
    row = &rows_.back();
  }
  ++row->episodes;
  row->crashed += m.crashed;
  row->av_crashed += m.av_crash;
  row->hv_only_crashed += m.hv_only_crash;
  row->dt_sum += m.dt_av;
  row->dt_sq_sum += m.dt_av * m.dt_av;
  row->dt_all_sum += m.dt_all;
  row->masked += m.masked;
  row->fallbacks += m.fallbacks;
  if (m.mission >= 0) {
    ++row->missions;
    row->mission_successes += m.mission;
  }
  double ret = 0;
  for (double r : m.returns) ret += r;
  row->return_sum += m.returns.empty() ? 0 : ret / m.returns.size();
}

nlohmann::json MetricsAggregator::to_json() const {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : rows_) {
    nlohmann::json j{{"scenario", r.scenario}, {"behaviour", r.behaviour}, {"episodes", r.episodes},
                     {"crash_percent", r.crash_percent()}, {"dt_mean", r.dt_mean()}, {"mean_return", r.mean_return()},
                     {"av_crash_percent", r.av_crash_percent()}, {"hv_only_crash_percent", r.hv_only_crash_percent()},
                     {"dt_all", r.dt_all_mean()}, {"masked_per_episode", r.masked_per_episode()},
                     {"fallbacks_per_episode", r.fallbacks_per_episode()}};
    if (r.missions) j["mission_success_percent"] = 100.0 * r.mission_successes / r.missions;
    const stats::Interval c = stats::wilson(r.crashed, r.episodes);
    const stats::MeanSd dt = stats::mean_sd(r.episodes, r.dt_sum, r.dt_sq_sum);
    const stats::Interval dti = stats::mean_interval(dt);
    j["crashed"] = r.crashed;
    j["crash_ci95"] = {100.0 * c.lo, 100.0 * c.hi};
    j["dt_sd"] = dt.sd;
    j["dt_ci95"] = {dti.lo, dti.hi};
    out.push_back(j);
  }
  return out;
}

std::string MetricsAggregator::table() const {
  std::ostringstream s;
  char line[320];
  std::snprintf(line, sizeof line, "%-13s %-12s %8s %7s %8s %9s %9s %9s %9s %10s %9s\n", "scenario", "behaviour", "episodes",
                "C (%)", "AV C (%)", "HV-only %", "DT (m)", "DT all", "mission %", "return", "masked/ep");
  s << line;
  for (const auto& r : rows_) {
    char mission[32] = "-";
    if (r.missions) std::snprintf(mission, sizeof mission, "%.1f", 100.0 * r.mission_successes / r.missions);
    std::snprintf(line, sizeof line, "%-13s %-12s %8d %7.2f %8.2f %9.2f %9.1f %9.1f %9s %10.2f %9.2f\n", r.scenario.c_str(),
                  r.behaviour.c_str(), r.episodes, r.crash_percent(), r.av_crash_percent(), r.hv_only_crash_percent(),
                  r.dt_mean(), r.dt_all_mean(), mission, r.mean_return(), r.masked_per_episode());
    s << line;
  }
  return s.str();
}

}  // namespace foresight::env
