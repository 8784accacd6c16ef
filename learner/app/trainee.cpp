#include "trainee.hpp"

#include "foresight/common/log.hpp"
#include "foresight/nets/q_policy.hpp"

#include <cmath>

namespace foresight::learner_app {
namespace {

std::string device_of(const fleet::FleetConfig& c) {
  return c.learner.device == "auto" ? nets::default_device() : c.learner.device;
}

learner::ReplayConfig replay_of(const fleet::FleetConfig& c) {
  learner::ReplayConfig r;
  r.capacity = c.learner.algorithm == "a2c" ? 1 : c.learner.replay_capacity;  // A2C does not replay
  r.frame_value_max = c.env.observation.frame_value_max();
  r.crash_share = c.learner.rebalance.crash_share;
  r.crash_steps_before = c.learner.rebalance.crash_steps_before;
  if (c.prediction.enabled) {
    r.predicted_frames = c.prediction.horizon_steps;
    r.k_floats = c.env.observation.k_rows() * env::ObservationConfig::kColumns;
  }
  return r;
}

}  // namespace

Trainee::Trainee(const fleet::FleetConfig& c)
    : shape(fleet::network_shape(c)),
      dqn_(c.learner.algorithm == "a2c" ? nullptr
                                        : std::make_unique<learner::DqnTrainer>(shape, c.learner.dqn, device_of(c), 12345)),
      a2c_(c.learner.algorithm == "a2c" ? std::make_unique<OnPolicyTrainee>(c, shape, device_of(c)) : nullptr),
      trainer(dqn_ ? static_cast<learner::Trainer&>(*dqn_) : a2c_->trainer),
      replay(shape, replay_of(c)),
      prefill_(c.learner.prefill),
      batch_size_(c.learner.dqn.batch_size),
      slots_(c.env.scenario.n_avs),
      max_replay_ratio_(c.learner.max_replay_ratio),
      device_(device_of(c)) {
  if (c.prediction.enabled) hpn = std::make_unique<HpnTrainee>(c);
}

void Trainee::push(const msg::AgentStep& s) {
  if (a2c_) {
    a2c_->push(s);
    ++received;
    return;
  }
  if (hpn) {
    const learner::FrameExtras extras{s.k().data(), s.k().size(), s.predicted().data(), s.predicted().size()};
    replay.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), extras, s.action(),
                        s.reward(), s.done(), s.unsafe(), s.crashed());
  } else {
    replay.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), s.action(), s.reward(),
                        s.done(), s.unsafe(), s.crashed());
  }
  ++received;
}

bool Trainee::train_once(int64_t policy_version) {
  if (a2c_) return a2c_->train_once(policy_version, &loss);
  const bool ready = replay.sampleable() >= static_cast<size_t>(prefill_) &&
                     static_cast<double>(sampled) < max_replay_ratio_ * static_cast<double>(received);
  if (!ready || !replay.sample(batch_size_, rng_, &batch_)) return false;
  try {
    loss = dqn_->update(batch_);
  } catch (const learner::NonFiniteLossError& e) {
    log::warn("learner: skipped an update: ", e.what());
  }
  sampled += static_cast<uint64_t>(batch_size_);
  if (hpn) hpn->after_vfn_update(replay);
  return true;
}

FrameSpec Trainee::frame_spec() const {
  FrameSpec f{shape.channels, shape.height, shape.width, replay.codec().value_max(), shape.actions, slots_};
  if (hpn) {
    f.k_floats = hpn->network().shape().k_rows * env::ObservationConfig::kColumns;
    f.predicted_frames = shape.frames - hpn->network().shape().window;
  }
  return f;
}

nlohmann::json Trainee::algorithm_stats() const { return a2c_ ? a2c_->stats() : nlohmann::json::object(); }
std::string Trainee::algorithm_summary() const { return a2c_ ? a2c_->summary() : std::string(); }

size_t Trainee::held() const {
  if (!a2c_) return replay.size();
  const learner::OnPolicyStats s = a2c_->buffer.stats();
  return s.ready + s.waiting;
}
size_t Trainee::held_capacity() const {
  return a2c_ ? static_cast<size_t>(a2c_->buffer_capacity()) : static_cast<size_t>(replay.capacity());
}
uint64_t Trainee::rejected_steps() const { return a2c_ ? a2c_->rejected() : replay.rejected(); }

void Trainee::log_start(const fleet::FleetConfig& c) const {
  log::info("learner: ", nets::network_name(shape), " network (", c.learner.algorithm, "), ",
            nets::describe(nets::plan_vfn(shape)));
  if (a2c_)
    log::info("learner: A2C, n-step ", c.learner.a2c.n_steps, ", batch ", c.learner.a2c.batch_size,
              " fresh samples per update, data at most ", c.learner.a2c.max_policy_lag, " policy version(s) old");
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
