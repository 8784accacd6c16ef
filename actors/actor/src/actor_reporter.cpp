#include "actor_reporter.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <nlohmann/json.hpp>

namespace foresight::actor {

ActorReporter::ActorReporter(uint32_t actor_id, double status_period_s, eprosima::fastdds::dds::DataWriter* episodes,
                             eprosima::fastdds::dds::DataWriter* status)
    : actor_(actor_id), period_s_(status_period_s), episodes_writer_(episodes), status_writer_(status) {}

void ActorReporter::wait_for_acknowledgments(double timeout_s) {
  episodes_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(static_cast<long double>(timeout_s)));
}

void ActorReporter::episode_done(const env::EpisodeMetrics& m, uint64_t episode, int64_t policy_version) {
  msg::EpisodeSummary es;
  es.actor(actor_);
  es.episode(episode);
  es.scenario(m.scenario);
  es.behaviour(m.behaviour);
  es.crashed(m.crashed);
  es.dt_av(static_cast<float>(m.dt_av));
  double ret = 0;
  for (double r : m.returns) ret += r;
  es.mean_return(static_cast<float>(m.returns.empty() ? 0 : ret / m.returns.size()));
  es.length(static_cast<uint32_t>(m.steps));
  es.mission(m.mission);
  es.policy_version(policy_version);
  es.masked(static_cast<uint32_t>(m.masked));
  es.fallbacks(static_cast<uint32_t>(m.fallbacks));
  es.av_crash(m.av_crash);
  es.hv_only_crash(m.hv_only_crash);
  es.dt_all(static_cast<float>(m.dt_all));
  episodes_writer_->write(&es);
  ++episodes_;
  masked_ += static_cast<uint64_t>(m.masked);
  fallbacks_ += static_cast<uint64_t>(m.fallbacks);
  recent_.add(m.crashed, m.dt_av, m.masked);
}

void ActorReporter::maybe_publish_status(double now, double uptime, double epsilon, const PolicyRunner& policy,
                                         const TransitionPublisher& out, WeightsInbox& inbox) {
  if (last_ < 0) last_ = now - period_s_;  // the first status at once
  if (now - last_ < period_s_) return;
  const double dt = now - last_;
  msg::ProcessStatus st;
  st.role("actor");
  st.host(host_name());
  st.pid(static_cast<uint32_t>(getpid()));
  st.actor(actor_);
  st.time(uptime);
  st.env_steps_per_s(static_cast<double>(policy_steps_ - last_policy_steps_) / dt);
  st.transitions_per_s(static_cast<double>(agent_steps_ - last_agent_steps_) / dt);
  st.transitions_total(out.sent_steps());
  st.epsilon(epsilon);
  st.version(policy.online_version());
  st.buffered(out.held());
  st.dropped(out.dropped());
  st.resent(out.resent_batches());
  st.recent_crash_percent(recent_.crash_percent());
  st.recent_dt(recent_.mean_dt());
  st.episodes(episodes_);
  st.recent_masked_per_episode(recent_.mean_masked());
  st.hpn_version(policy.hpn_version());
  st.hpn_validation_loss(-1);
  st.policy_lag(out.policy_lag());
  st.env_steps(env_steps_);
  st.rate_wait_s(rate_wait_s_);
  const Rejections refused = inbox.rejections();
  st.rejected(refused.total());
  st.rejections(refused.text());
  status_writer_->write(&st);
  last_ = now;
  last_policy_steps_ = policy_steps_;
  last_agent_steps_ = agent_steps_;
}

void ActorReporter::write_stats(const std::string& path, const PolicyRunner& policy, const TransitionPublisher& out,
                                WeightsInbox& inbox) const {
  const Rejections refused = inbox.rejections();
  log::info("actor ", actor_, ": sent ", out.sent_batches(), " batches, ", out.sent_steps(), " steps, ", episodes_,
            " episodes; dropped ", out.dropped(), ", still held ", out.held(), "; refused ", refused.total(),
            refused.total() ? " (" + refused.text() + ")" : std::string());
  if (policy.chain() != nullptr)
    log::info("actor ", actor_, ": predicted with HPN v", policy.hpn_version(), " at the end; ", inbox.completed(0),
              " HPN version(s) received");
  if (path.empty()) return;
  const nlohmann::json stats{{"actor", actor_},
                             {"batches", out.sent_batches()},
                             {"steps", out.sent_steps()},
                             {"env_steps", env_steps_},
                             {"rate_wait_s", rate_wait_s_},
                             {"episodes", episodes_},
                             {"masked", masked_},
                             {"fallbacks", fallbacks_},
                             {"dropped", out.dropped()},
                             {"held", out.held()},
                             {"resent_batches", out.resent_batches()},
                             {"unacknowledged", out.unacknowledged()},
                             {"online_version", policy.online_version()},
                             {"frozen_version", policy.frozen_version()},
                             {"policy_lag", out.policy_lag()},
                             {"policy_steps", policy_steps_},
                             {"corrupt_weights", refused.of("weights_checksum")},
                             {"refused_chunks", refused.of("weights_size")},
                             {"rejections", refused.by_reason()},
                             {"versions_received", inbox.completed(1)},
                             {"learner_instance", inbox.followed_instance()},
                             {"learner_switches", inbox.learner_switches()},
                             {"hpn_version", policy.hpn_version()},
                             {"hpn_versions_received", inbox.completed(0)}};
  const std::string text = stats.dump(2) + "\n";
  write_file_atomic(path, text.data(), text.size());
}

}  // namespace foresight::actor
