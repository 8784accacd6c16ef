#include "trainee.hpp"

#include "foresight/common/config.hpp"
#include "foresight/common/log.hpp"
#include "foresight/nets/q_policy.hpp"

#include <algorithm>
#include <cmath>

#include <unistd.h>

namespace foresight::learner_app {
namespace {

std::string device_of(const fleet::FleetConfig& c) {
  return c.learner.device == "auto" ? nets::default_device() : c.learner.device;
}

learner::ReplayConfig replay_of(const fleet::FleetConfig& c) {
  learner::ReplayConfig r;
  r.capacity = algorithm_replays(c) ? c.learner.replay_capacity : 1;  // A2C does not replay
  r.frame_value_max = c.env.observation.frame_value_max();
  r.crash_share = c.learner.rebalance.crash_share;
  r.crash_steps_before = c.learner.rebalance.crash_steps_before;
  if (c.prediction.enabled) r.predicted_frames = c.prediction.horizon_steps;
  if (c.prediction.enabled || c.learner.kinematic_input)  // the HPN's pairs, the network's K block
    r.k_floats = c.env.observation.k_rows() * env::ObservationConfig::kColumns;
  return r;
}

learner::RateLimiterConfig limiter_of(const fleet::FleetConfig& c) {
  learner::RateLimiterConfig r;
  r.samples_per_insert = algorithm_replays(c) ? c.learner.samples_per_insert : 0;  // A2C is on-policy
  r.min_size_to_sample = c.learner.prefill;
  r.tolerance = c.learner.samples_per_insert_tolerance;
  r.max_inserts = c.fleet.max_env_steps;
  r.budget_slack = std::max(0, c.fleet.actors * c.actor.envs * c.env.scenario.n_avs - 1);
  return r;
}

}  // namespace

void check_memory(const fleet::FleetConfig& c, const std::string& path) {
  const learner::ReplayConfig r = replay_of(c);
  const size_t need = learner::ReplayBuffer::bytes_for(fleet::network_shape(c), r.capacity, r.predicted_frames, r.k_floats);
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return;  // unknown: nothing to compare with
  const double have = static_cast<double>(pages) * static_cast<double>(page);
  if (static_cast<double>(need) > 0.9 * have)
    throw ConfigError(path + ": key 'learner.replay_capacity': " + std::to_string(r.capacity) + " transitions need " +
                      std::to_string(need) + " bytes of replay memory, beyond 90 % of this machine's " +
                      std::to_string(static_cast<uint64_t>(have)) + " bytes");
}

Trainee::Trainee(const fleet::FleetConfig& c)
    : shape(fleet::network_shape(c)),
      replay(shape, replay_of(c)),
      algorithm_(make_algorithm(c, shape, device_of(c), replay, c.prediction.enabled || shape.k_floats > 0)),
      trainer(algorithm_->trainer()),
      limiter(limiter_of(c)),
      prefill_(c.learner.prefill),
      batch_size_(c.learner.dqn.batch_size),
      slots_(c.env.scenario.n_avs),
      warmup_updates_(c.prediction.enabled ? c.prediction.warmup_updates : 0),
      max_replay_ratio_(c.learner.max_replay_ratio),
      device_(device_of(c)) {
  if (c.prediction.enabled) hpn = std::make_unique<HpnTrainee>(c);
}

void Trainee::push(const msg::AgentStep& s, uint64_t actor_instance, double now) {
  const bool real = !s.unsafe() && !s.final_observation();
  if (!limiter.enabled() && limiter.config().max_inserts > 0 &&
      limiter.inserts() >= limiter.config().max_inserts) {  // the budget is spent: nothing more is trained on
    ++over_budget;
    return;
  }
  if (real) {
    ++env_steps;
    limiter.inserted(1);
    grant_book_.received(actor_instance, 1, now);
  }
  ++received;
  algorithm_->store(s);
}

learner::Grants Trainee::grants(double now) const {
  int64_t credit = limiter.credit();
  const size_t sampleable = replay.sampleable();
  if (sampleable < static_cast<size_t>(prefill_))  // the slack: each stream's last step waits for its next frame
    credit = std::max<int64_t>(credit, static_cast<int64_t>(static_cast<size_t>(prefill_) - sampleable) + 64);
  const int64_t budget = limiter.config().max_inserts;
  if (budget > 0) credit = std::min(credit, std::max<int64_t>(0, budget - limiter.inserts()));
  learner::Grants g = grant_book_.grants(credit, now);
  if (limiter.budget_spent()) {  // nothing more for anyone, whatever an actor counts as sent
    std::fill(g.ceilings.begin(), g.ceilings.end(), 0);
    g.newcomer = 0;
  }
  return g;
}

bool Trainee::warmed_up() const { return !hpn || hpn->updates() >= warmup_updates_; }

Trainee::Step Trainee::train_once(int64_t policy_version) {
  waiting_ = false;
  if (!algorithm_->replays()) return algorithm_->update(policy_version, &loss) ? Step::kUpdated : Step::kNone;
  const bool filled = !below_prefill();
  if (!warmed_up()) {
    // VFN+P's warm-up: the HPN alone, its draws counted by the rate limiter so the actors get credit
    const int hpn_batch = hpn->batch_size();
    if (!filled || !limiter.can_sample(hpn_batch)) {
      waiting_ = filled;
      return Step::kNone;
    }
    if (!hpn->train_once(replay)) return Step::kNone;
    limiter.sampled(hpn_batch);
    if (hpn->updates() >= warmup_updates_) {
      const auto [h, p] = hpn->vm_loss_against_persistence(replay);
      log::info("learner: HPN warm-up done after ", hpn->updates(), " updates on ", env_steps,
                " AV steps: VM loss ", h, " against persistence ", p, h >= 0 && h < p ? " (below: the VFN starts with it)"
                                                                                  : " (NOT below persistence)");
    }
    return Step::kHpnOnly;
  }
  bool ready = filled;
  if (ready && limiter.enabled()) {
    ready = limiter.can_sample(batch_size_);
    waiting_ = !ready;
  } else if (ready) {
    ready = static_cast<double>(sampled) < max_replay_ratio_ * static_cast<double>(received);
    waiting_ = !ready;
  }
  if (!ready || !algorithm_->update(policy_version, &loss)) return Step::kNone;
  sampled += static_cast<uint64_t>(batch_size_);
  limiter.sampled(batch_size_);
  if (hpn) hpn->after_vfn_update(replay);
  return Step::kUpdated;
}

FrameSpec Trainee::frame_spec() const {
  FrameSpec f{shape.channels, shape.height, shape.width, replay.codec().value_max(), shape.actions, slots_};
  if (hpn) {
    f.k_floats = hpn->network().shape().k_rows * env::ObservationConfig::kColumns;
    f.predicted_frames = shape.frames - hpn->network().shape().window;
  }
  if (shape.k_floats > 0) {  // the kinematic input: K of every frame, K' of every predicted one
    f.k_floats = shape.k_floats / shape.frames;
    f.predicted_k_floats = f.predicted_frames * f.k_floats;
  }
  return f;
}

nlohmann::json Trainee::algorithm_stats() const { return algorithm_->stats(); }
std::string Trainee::algorithm_summary() const { return algorithm_->summary(); }
size_t Trainee::held() const { return algorithm_->held(); }
size_t Trainee::held_capacity() const { return algorithm_->held_capacity(); }
uint64_t Trainee::rejected_steps() const { return algorithm_->rejected(); }

void Trainee::log_start(const fleet::FleetConfig& c) const {
  log::info("learner: ", nets::network_name(shape), " network (", c.learner.algorithm, "), ",
            nets::describe(nets::plan_vfn(shape)));
  if (const std::string d = algorithm_->describe(c); !d.empty()) log::info("learner: ", d);
  log::info("learner: shape ", shape.channels, "x", shape.frames, "x", shape.height, "x", shape.width, ", replay ",
            c.learner.replay_capacity, ", device ", device_, ", ", c.env.scenario.n_avs, " AV slot(s), crash share ",
            c.learner.rebalance.crash_share, " (", c.learner.rebalance.crash_steps_before, " steps before a crash)");
  if (hpn)
    log::info("learner: VFN+P: ", shape.frames - c.prediction.horizon_steps, " history + ", c.prediction.horizon_steps,
              " predicted frames; HPN ", hpn->network().parameter_count(), " parameters, ",
              c.prediction.updates_per_vfn_update, " HPN updates per VFN update, ", c.prediction.validation_share * 100,
              " % of streams held out");
}

}  // namespace foresight::learner_app
