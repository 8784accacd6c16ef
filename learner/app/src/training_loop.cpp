#include "training_loop.hpp"

#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include <unistd.h>

namespace foresight::learner_app {

TrainingLoop::TrainingLoop(Parts parts, RunProgress& progress, LoopLimits limits)
    : p_(std::move(parts)), progress_(progress), limits_(limits) {}

void TrainingLoop::broadcast_first() {
  Trainee& t = p_.trainee;
  const std::vector<uint8_t> first = t.trainer.online_weights();
  if (p_.announce)
    p_.announce(progress_.version, t.hpn ? t.hpn->updates() : -1, std::max<uint64_t>(first.size(), t.hpn ? t.hpn->weights().size() : 0));
  p_.weights.publish(Model::kOnline, progress_.version, first);
  p_.weights.publish(Model::kFrozen, progress_.version, t.trainer.target_weights());
  if (t.hpn && t.hpn->publish_due()) p_.weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
  p_.status.publish_schedule(p_.schedule, t, progress_.version, monotonic_seconds());
}

void TrainingLoop::take_queued() {
  Trainee& t = p_.trainee;
  const double now = monotonic_seconds();
  p_.ingest.drain([&](const msg::AgentStep& s, uint64_t sender) { t.push(s, sender, now); }, &new_episodes_);
  progress_.transitions = t.transitions_at_start + t.received;
  progress_.env_steps = t.env_steps;
  progress_.samples = static_cast<uint64_t>(t.limiter.samples());
  if (new_episodes_.empty()) return;  // the window only changes with new episodes
  for (const auto& e : new_episodes_)
    p_.episodes.add(e, train_s_at_start_ + monotonic_seconds() - t0_, progress_.version, t.trainer.updates());
  progress_.episodes += new_episodes_.size();
  progress_.recent_crash_percent = p_.episodes.recent().crash_percent();
  progress_.recent_dt = p_.episodes.recent().mean_dt();
  progress_.recent_masked = p_.episodes.recent().mean_masked();
}

bool TrainingLoop::should_end(Ended* why) const {
  if (stop_ || stop_requested()) {
    *why = Ended::kStopped;
  } else if (monotonic_seconds() - t0_ >= limits_.duration_s) {
    *why = Ended::kDuration;
  } else if (limits_.max_updates >= 0 && p_.trainee.trainer.updates() >= limits_.max_updates) {
    *why = Ended::kUpdates;
  } else if (limits_.max_episodes >= 0 && progress_.episodes >= static_cast<uint64_t>(limits_.max_episodes)) {
    *why = Ended::kEpisodes;
  } else if (steps_spent_ || (!p_.trainee.limiter.enabled() && p_.trainee.limiter.budget_spent())) {
    // (without the rate limiter nothing paces the actors: the budget ends the run once received)
    *why = Ended::kStepBudget;
  } else {
    return false;
  }
  return true;
}

void TrainingLoop::train_step() {
  Trainee& t = p_.trainee;
  const Trainee::Step done = t.train_once(progress_.version);
  if (done == Trainee::Step::kHpnOnly) {
    if (t.hpn->publish_due()) p_.weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
  } else if (done == Trainee::Step::kUpdated) {
    const learner::ScheduleStep step = p_.schedule.after_update(t.trainer.updates());
    if (step.publish_online) {
      const std::vector<uint8_t> w = t.trainer.online_weights();
      p_.weights.publish(Model::kOnline, ++progress_.version, w);
      if (step.publish_frozen) p_.weights.publish(Model::kFrozen, progress_.version, w);  // w- = w+
    }
    if (t.hpn && t.hpn->publish_due()) p_.weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
    progress_.phase = p_.schedule.phase();
    if (step.phase_changed) p_.status.phase_changed(p_.schedule, t, progress_.version, monotonic_seconds());
  } else {
    // the step budget is spent once every AV step was received and no further update is allowed
    // (below the prefill with the budget spent: no more data comes, e.g. a learner resumed at its budget)
    if (t.limiter.budget_spent() && (t.waiting_for_data() || !t.limiter.enabled() || t.below_prefill())) steps_spent_ = true;
    const double w0 = monotonic_seconds();
    usleep(t.limiter.enabled() ? 500 : 2000);
    if (t.waiting_for_data()) rate_wait_s_ += monotonic_seconds() - w0;
  }
}

TrainingLoop::Ended TrainingLoop::run() {
  Trainee& t = p_.trainee;
  t0_ = monotonic_seconds();
  // Training time and episodes add up over the runs of one checkpoint directory (a resumed run
  // goes on from the checkpoint's): the episode log's time axis, the checkpoint's train_s.
  train_s_at_start_ = progress_.train_s;
  t.transitions_at_start = progress_.transitions;
  Ended ended = Ended::kStopped;
  while (!should_end(&ended)) {
    take_queued();
    train_step();
    const double now = monotonic_seconds();
    p_.status.maybe_publish_grants(p_.schedule, t, progress_.version, now);
    if (p_.status.maybe_publish(now, now - t0_, p_.schedule, t, progress_, p_.ingest.rejections(), rate_wait_s_, p_.ingest.gaps()) && p_.announce) {
      // (an announcement claiming an older learner, now, is ignored and counted: LearnerPresence)
      p_.announce(progress_.version, t.hpn ? t.hpn->updates() : -1, p_.weights.max_bytes());
    }
    progress_.train_s = train_s_at_start_ + (now - t0_);
    progress_.samples = static_cast<uint64_t>(t.limiter.samples());
    p_.checkpoints.maybe_save(now, progress_);
    p_.checkpoints.maybe_curve(progress_);
  }
  take_queued();  // what is still queued, then the final checkpoint
  progress_.train_s = train_s_at_start_ + (monotonic_seconds() - t0_);
  if (ended == Ended::kEpisodes)
    log::info("learner: ", progress_.episodes, " episodes received (--max-episodes ", limits_.max_episodes, "): stopping");
  if (ended == Ended::kStepBudget)
    log::info("learner: ", t.env_steps, " AV steps received (fleet.max_env_steps ", limits_.max_env_steps, "), ",
              t.trainer.updates(), " updates (", t.limiter.ratio(), " samples per AV step): stopping");
  log::info("learner: waited ", rate_wait_s_, " s on the rate limiter for data");
  if (t.over_budget > 0) log::info("learner: ", t.over_budget, " steps received past the step budget, not stored");
  p_.checkpoints.save("final", progress_);
  p_.checkpoints.final_curve(progress_);
  return ended;
}

}  // namespace foresight::learner_app
