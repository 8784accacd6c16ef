#include "learner_status.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/publisher/DataWriter.hpp>

#include <cstdio>

namespace foresight::learner_app {

learner::ScheduleConfig schedule_config(const fleet::FleetConfig& c) {
  learner::ScheduleConfig s;
  s.slots = c.env.scenario.n_avs;
  s.phase_updates = c.learner.phase_updates;
  s.publish_every = c.learner.publish_every;
  s.epsilon_start = c.learner.epsilon_start;
  s.epsilon_end = c.learner.epsilon_end;
  s.epsilon_decay_steps = c.learner.epsilon_decay_steps;
  return s;
}

StatusReporter::StatusReporter(eprosima::fastdds::dds::DataWriter* schedule, eprosima::fastdds::dds::DataWriter* status,
                               uint64_t instance)
    : schedule_(schedule), status_(status), instance_(instance) {}

void StatusReporter::publish_schedule(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version,
                                      double now) {
  msg::Schedule m;
  m.phase(s.phase());
  m.training_slot(s.training_slot());
  m.epsilon(static_cast<float>(s.epsilon(t.env_steps)));
  m.learner_version(version);
  m.learner_instance(instance_);
  m.env_steps(t.env_steps);
  if (t.limiter.enabled()) {
    const learner::Grants g = t.grants(now);
    m.rate_limited(true);
    m.grant_instances(g.instances);
    m.grant_steps(g.ceilings);
    m.grant_newcomer(g.newcomer);
  }
  if (schedule_ != nullptr) schedule_->write(&m);
  ++schedules_;
  last_grants_ = now;
  granted_ceiling_ = t.limiter.ceiling();
}

void StatusReporter::maybe_publish_grants(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version,
                                          double now) {
  if (!t.limiter.enabled() || now - last_grants_ < 0.02) return;
  if (t.limiter.ceiling() == granted_ceiling_ && now - last_grants_ < 0.5) return;
  publish_schedule(s, t, version, now);
}

void StatusReporter::phase_changed(const learner::SemiSequentialSchedule& s, const Trainee& t, int64_t version,
                                   double now) {
  publish_schedule(s, t, version, now);
  log::info("learner: phase ", s.phase(), ": slot ", s.training_slot(), " trains, w- = w+ (v", version, ")");
}

bool StatusReporter::maybe_publish(double now, double uptime, const learner::SemiSequentialSchedule& s,
                                   const Trainee& t, const RunProgress& p, const Rejections& rejected,
                                   double rate_wait_s, uint64_t gaps) {
  if (last_ < 0) {
    last_ = now;
    last_updates_ = t.trainer.updates();
    return false;
  }
  if (now - last_ < 1.0) return false;
  const double dt = now - last_;
  msg::ProcessStatus st;
  st.role("learner");
  st.host(host_name());
  st.pid(static_cast<uint32_t>(getpid()));
  st.time(uptime);
  st.updates_per_s(static_cast<double>(t.trainer.updates() - last_updates_) / dt);
  st.transitions_per_s(static_cast<double>(t.received - last_received_) / dt);
  st.transitions_total(t.received);
  st.replay_size(t.held());
  st.replay_capacity(static_cast<uint64_t>(t.held_capacity()));
  st.loss(t.loss);
  st.epsilon(s.epsilon(t.env_steps));
  st.env_steps(t.env_steps);
  st.rate_wait_s(rate_wait_s);
  st.samples_per_insert(t.limiter.ratio());
  st.version(p.version);
  st.rejected(rejected.total() + t.rejected_steps());
  st.rejections(rejected.text());
  st.gaps(gaps);
  st.recent_crash_percent(p.recent_crash_percent);
  st.recent_dt(p.recent_dt);
  st.recent_masked_per_episode(p.recent_masked);
  st.hpn_version(t.hpn ? t.hpn->updates() : -1);
  st.hpn_updates(t.hpn ? static_cast<uint64_t>(t.hpn->updates()) : 0);
  st.hpn_loss(t.hpn ? t.hpn->loss() : 0.0);
  st.hpn_validation_loss(t.hpn ? t.hpn->validation_loss() : -1.0);
  if (status_ != nullptr) status_->write(&st);
  publish_schedule(s, t, p.version, now);
  last_ = now;
  last_updates_ = t.trainer.updates();
  last_received_ = t.received;
  return true;
}

int print_launch_values(const fleet::FleetConfig& c) {
  const nlohmann::json j{{"actors", c.fleet.actors}, {"duration_s", c.fleet.duration_s},
                         {"max_episodes", c.fleet.max_episodes}, {"max_env_steps", c.fleet.max_env_steps},
                         {"threads", c.learner.threads}, {"run_dir", c.run_dir()},
                         {"scenario", c.scenario}, {"approach", c.approach},
                         {"safety", c.safety.enabled ? c.safety.look_ahead : std::string("off")},
                         {"prediction", c.prediction.enabled ? c.prediction.horizon_steps : 0},
                         {"rebalance", {{"crash_share", c.learner.rebalance.crash_share},
                                        {"crash_steps_before", c.learner.rebalance.crash_steps_before}}}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

int write_learner_stats(const std::string& path, nlohmann::json stats, const Trainee& t, const RunProgress& p) {
  stats["updates"] = t.trainer.updates();
  stats["version"] = p.version;
  stats["episodes"] = p.episodes;  // over every run of the checkpoint directory, as train_s
  stats["train_s"] = p.train_s;
  stats["env_steps"] = t.env_steps;  // over every run, as episodes
  stats["samples"] = t.limiter.samples();
  stats["samples_per_insert"] = t.limiter.ratio();
  stats["updates_per_env_step"] =
      t.env_steps > 0 ? static_cast<double>(t.trainer.updates()) / static_cast<double>(t.env_steps) : 0.0;
  const learner::ReplayStats rs = t.replay.stats();
  stats["replay_size"] = t.replay.size();
  stats["replay_bytes"] = rs.bytes;
  stats["replay_rejected"] = t.replay.rejected();
  stats["replay_clipped_values"] = rs.clipped_values;
  stats["replay_crash_transitions"] = rs.crash_transitions;
  stats["replay_sampled"] = rs.sampled;
  stats["replay_crash_sampled"] = rs.crash_sampled;
  stats.update(t.algorithm_stats());
  if (t.hpn) {
    stats["hpn_updates"] = t.hpn->updates();
    stats["hpn_skipped_updates"] = t.hpn->skipped();
    stats["hpn_loss"] = t.hpn->loss();
    stats["hpn_validation_loss"] = t.hpn->validation_loss();
    log::info("learner: HPN ", t.hpn->updates(), " updates (", t.hpn->skipped(), " skipped), loss ", t.hpn->loss(),
              ", validation loss ", t.hpn->validation_loss());
  }
  std::string reasons;
  for (const auto& [reason, n] : stats["rejections"].items()) reasons += (reasons.empty() ? "" : " ") + reason + "=" + n.dump();
  log::info("learner: ", t.trainer.updates(), " updates, version ", p.version, ", received ",
            stats["steps"].get<uint64_t>(), " steps, rejected ", stats["rejected"].get<uint64_t>(),
            reasons.empty() ? std::string() : " (" + reasons + ")", "; replay ",
            rs.transitions, " (", rs.crash_transitions, " crash-related), drawn ", rs.sampled, " (", rs.crash_sampled,
            " crash-related)");
  if (!t.algorithm_summary().empty()) log::info("learner: ", t.algorithm_summary());
  if (path.empty()) return 0;
  const std::string text = stats.dump(2) + "\n";
  write_file_atomic(path, text.data(), text.size());
  return 0;
}

}  // namespace foresight::learner_app
