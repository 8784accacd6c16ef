// What an actor tells others besides transitions: one EpisodeSummary per finished episode, its
// ProcessStatus every status_period_s, and the --stats JSON at exit.
#pragma once

#include "policy_runner.hpp"
#include "transition_publisher.hpp"

#include "foresight/common/recent_episodes.hpp"
#include "foresight/env/env.hpp"

#include <cstdint>
#include <string>

namespace eprosima::fastdds::dds {
class DataWriter;
}
namespace foresight::net {
class Participant;
}

namespace foresight::actor {

class ActorReporter {
 public:
  ActorReporter(uint32_t actor_id, double status_period_s, eprosima::fastdds::dds::DataWriter* episodes,
                eprosima::fastdds::dds::DataWriter* status);
  /// A new learner instance: a new episodes writer (see TransitionPublisher::learner_replaced).
  void use_episodes_writer(eprosima::fastdds::dds::DataWriter* episodes) { episodes_writer_ = episodes; }
  /// Waits up to `timeout_s` for the learner to acknowledge the episode summaries.
  void wait_for_acknowledgments(double timeout_s);
  void episode_done(const env::EpisodeMetrics& m, uint64_t episode, int64_t policy_version);
  /// Counts one policy step of one env with `agent_steps` AV steps.
  void count_step(uint64_t agent_steps) {
    ++policy_steps_;
    agent_steps_ += agent_steps;
  }
  /// The rate limiter's side in the status: AV steps sent in all and seconds waited for credit.
  void set_rate(uint64_t env_steps, double wait_s) {
    env_steps_ = env_steps;
    rate_wait_s_ = wait_s;
  }
  void maybe_publish_status(double now, double uptime, double epsilon, const PolicyRunner& policy,
                            const TransitionPublisher& out, WeightsInbox& inbox);
  void write_stats(const std::string& path, const PolicyRunner& policy, const TransitionPublisher& out,
                   WeightsInbox& inbox) const;
  uint64_t episodes() const { return episodes_; }

 private:
  uint32_t actor_;
  double period_s_;
  eprosima::fastdds::dds::DataWriter* episodes_writer_;
  eprosima::fastdds::dds::DataWriter* status_writer_;
  RecentEpisodes recent_{20};
  uint64_t episodes_ = 0, masked_ = 0, fallbacks_ = 0, policy_steps_ = 0, agent_steps_ = 0, last_policy_steps_ = 0, last_agent_steps_ = 0;
  double last_ = -1;
  uint64_t env_steps_ = 0;
  double rate_wait_s_ = 0;
};

}  // namespace foresight::actor
