// foresight-actor: runs several multi-agent environments, acts epsilon-greedily with the latest
// weights it received (the AV slot in training with w+, the others with w-), and publishes
// transitions in batches, episode summaries and its status over DDS. Starts before or after the
// learner; while no learner is matched it keeps a bounded buffer of batches and says so.
#include "foresight/common/atomic_file.hpp"
#include "foresight/common/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/learner/q_policy.hpp"
#include "foresight/sim/scenario.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>

#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>

using namespace foresight;
using namespace eprosima::fastdds::dds;
namespace msg = foresight::msg;

namespace {

const char* kUsage = R"(usage: foresight-actor --config FILE.json [--actor-id N] [--seed S] [--duration SEC]
                       [--max-steps K] [--stats OUT.json]
  Runs the environments of the config's "actor" section for the "scenario" named there and
  publishes transitions to the learner over DDS (domain $FORESIGHT_DOMAIN, QoS $FORESIGHT_QOS).
  Stops on Ctrl-C/SIGTERM, after --duration seconds or after --max-steps policy steps per env;
  --stats writes what it sent (batches, steps, episodes) as JSON at exit.
)";

struct ActorConfig {
  std::string scenario = "highway";
  int envs = 2;
  size_t batch_bytes = 100000;    ///< publish a batch once its frames reach this size [bytes]
  int buffer_batches = 512;       ///< batches kept while no learner is matched
  double status_period = 1.0;     ///< [s]
  double epsilon = 1.0;           ///< until the learner's schedule arrives
  double max_steps_per_s = 0;     ///< policy steps per second per env; 0 = as fast as possible
  std::string device = "cpu";
};

ActorConfig read_actor_config(const nlohmann::json& root, const std::string& file) {
  ConfigSection r(&root, file);
  ActorConfig c;
  c.scenario = r.choice("scenario", c.scenario, sim::scenario_names());
  auto s = r.section("actor");
  c.envs = s.integer("envs", c.envs, 1, 64);
  c.batch_bytes = static_cast<size_t>(s.integer("batch_bytes", static_cast<int>(c.batch_bytes), 1, 64 << 20));
  c.buffer_batches = s.integer("buffer_batches", c.buffer_batches, 1, 1 << 20);
  c.status_period = s.number("status_period", c.status_period, 0.05, 60);
  c.epsilon = s.number("epsilon", c.epsilon, 0, 1);
  c.max_steps_per_s = s.number("max_steps_per_s", c.max_steps_per_s, 0, 1e6);
  c.device = s.choice("device", c.device, {"cpu", "cuda", "auto"});
  s.finish();
  return c;
}

// Receives the latest weights and schedule; the main loop polls them.
class Inbox : public DataReaderListener {
 public:
  void on_data_available(DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mu_);
    const std::string topic = reader->get_topicdescription()->get_name();
    SampleInfo info;
    if (topic == net::kWeightsTopic) {
      msg::WeightsChunk c;
      while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || c.model() < 1 || c.model() > 2) continue;
        auto& a = assemblers_[c.model()];
        std::vector<uint8_t> blob;
        if (a.add(c.version(), c.chunk(), c.chunks(), c.total_bytes(), c.checksum(), c.bytes(), &blob)) {
          pending_[c.model()] = std::move(blob);
          pending_version_[c.model()] = c.version();
          ++completed_[c.model()];
        }
      }
    } else if (topic == net::kScheduleTopic) {
      msg::Schedule s;
      while (reader->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        // A restarted learner numbers its versions from its checkpoint: forget the version
        // numbers of the previous one, or its weights would be ignored as stale.
        if (has_schedule_ && s.learner_instance() != schedule_.learner_instance()) {
          for (int m = 1; m <= 2; ++m) assemblers_[m] = net::ChunkAssembler{};
          log::info("actor: a new learner instance (version ", s.learner_version(), "): accepting its weights");
        }
        schedule_ = s;
        has_schedule_ = true;
      }
    }
  }
  /// Takes a newly completed blob of `model` (1 online, 2 frozen); returns its version or -1.
  int64_t take_weights(int model, std::vector<uint8_t>* out) {
    std::lock_guard<std::mutex> lock(mu_);
    if (pending_[model].empty()) return -1;
    out->swap(pending_[model]);
    pending_[model].clear();
    return pending_version_[model];
  }
  bool schedule(msg::Schedule* out) {
    std::lock_guard<std::mutex> lock(mu_);
    if (has_schedule_) *out = schedule_;
    return has_schedule_;
  }
  uint64_t completed(int model) {
    std::lock_guard<std::mutex> lock(mu_);
    return completed_[model];
  }
  uint64_t corrupt() {
    std::lock_guard<std::mutex> lock(mu_);
    return assemblers_[1].corrupt + assemblers_[2].corrupt;
  }

 private:
  std::mutex mu_;
  net::ChunkAssembler assemblers_[3];
  std::vector<uint8_t> pending_[3];
  int64_t pending_version_[3] = {-1, -1, -1};
  uint64_t completed_[3] = {0, 0, 0};
  msg::Schedule schedule_;
  bool has_schedule_ = false;
};

uint64_t stream_key(uint32_t actor, int env, int agent, uint64_t episode) {
  return (static_cast<uint64_t>(actor) << 44) ^ (static_cast<uint64_t>(env) << 36) ^
         (static_cast<uint64_t>(agent) << 30) ^ (episode & ((1ULL << 30) - 1));
}

int run(int argc, char** argv) {
  Options opt(argc, argv, {"--config", "--actor-id", "--seed", "--duration", "--max-steps", "--stats"});
  if (opt.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::string path;
  const nlohmann::json root = required_config(opt, &path);
  const ActorConfig ac = read_actor_config(root, path);
  const sim::ScenarioKind kind = sim::scenario_kind(ac.scenario);
  const env::EnvConfig ec =
      env::read_env_config(root, path, kind, {"scenario", "actor", "learner", "fleet", "eval"});
  const uint32_t actor_id = static_cast<uint32_t>(opt.integer("--actor-id", 0, 0, 4095));
  const uint64_t seed = static_cast<uint64_t>(opt.integer("--seed", static_cast<long>(actor_id) * 1000003L, 0, 1L << 40));
  const double duration = opt.number("--duration", 1e18, 0, 1e18);
  const long max_steps = opt.integer("--max-steps", -1, -1, 1L << 40);
  install_stop_handlers();

  // environments
  std::vector<std::unique_ptr<env::MultiAgentEnv>> envs;
  std::vector<uint64_t> episode(ac.envs, 0);
  for (int e = 0; e < ac.envs; ++e) {
    envs.push_back(std::make_unique<env::MultiAgentEnv>(ec));
    envs.back()->reset(seed + static_cast<uint64_t>(e) * 7919);
  }
  const auto& oc = ec.observation;
  const int agents_max = ec.scenario.n_avs;
  const learner::NetworkShape shape{oc.channels(), envs[0]->history_length(), oc.height, oc.width, sim::kActionCount};
  const std::string device = ac.device == "auto" ? learner::default_device() : ac.device;
  learner::QPolicy online(shape, device), frozen(shape, device);
  int64_t online_version = -1, frozen_version = -1;

  // DDS
  net::Participant participant("foresight-actor-" + std::to_string(actor_id));
  auto* t_transitions = participant.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType());
  auto* t_episodes = participant.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType());
  auto* t_weights = participant.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType());
  auto* t_schedule = participant.topic(net::kScheduleTopic, new msg::SchedulePubSubType());
  auto* t_status = participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType());
  DataWriter* w_transitions = participant.writer(t_transitions, "transitions_writer");
  DataWriter* w_episodes = participant.writer(t_episodes, "transitions_writer");
  DataWriter* w_status = participant.writer(t_status, "status_writer");
  Inbox inbox;
  participant.reader(t_weights, "weights_reader", &inbox);
  participant.reader(t_schedule, "latest_reader", &inbox);

  RandomStream rng(seed, 99);
  const size_t frame_floats = oc.frame_floats();
  const size_t stack_floats = frame_floats * shape.frames;
  std::vector<float> stacks(stack_floats * agents_max);
  std::vector<float> q(static_cast<size_t>(agents_max) * sim::kActionCount);
  std::vector<sim::MetaAction> actions(agents_max);
  std::vector<std::vector<uint8_t>> frames(agents_max);  // s_t of each agent, quantised

  msg::TransitionBatch batch;
  batch.actor(actor_id);
  batch.channels(static_cast<uint16_t>(oc.channels()));
  batch.height(static_cast<uint16_t>(oc.height));
  batch.width(static_cast<uint16_t>(oc.width));
  size_t batch_frame_bytes = 0;
  uint64_t next_sequence = 0;
  std::deque<msg::TransitionBatch> held;  // not yet accepted by the writer
  bool learner_away_reported = false;
  uint64_t sent_batches = 0, sent_steps = 0, dropped = 0, episodes_sent = 0;

  auto learner_matched = [&] {
    PublicationMatchedStatus st;
    w_transitions->get_publication_matched_status(st);
    return st.current_count > 0;
  };
  auto flush_held = [&] {
    if (!learner_matched()) {
      if (!learner_away_reported && !held.empty()) {
        log::warn("actor ", actor_id, ": no learner matched: holding ", held.size(), " batch(es), at most ",
                  ac.buffer_batches);
        learner_away_reported = true;
      }
      return;
    }
    if (learner_away_reported) {
      log::info("actor ", actor_id, ": learner matched: sending ", held.size(), " held batch(es)");
      learner_away_reported = false;
    }
    while (!held.empty()) {
      if (!w_transitions->write(&held.front())) return;  // history full past max_blocking_time: retry later
      sent_steps += held.front().steps().size();
      ++sent_batches;
      held.pop_front();
    }
  };
  auto close_batch = [&] {
    if (batch.steps().empty()) return;
    batch.sequence_number(next_sequence++);
    held.push_back(batch);
    if (static_cast<int>(held.size()) > ac.buffer_batches) {
      held.pop_front();
      ++dropped;
      if (dropped == 1 || dropped % 100 == 0) log::warn("actor ", actor_id, ": buffer full, dropped ", dropped, " batch(es)");
    }
    batch.steps().clear();
    batch_frame_bytes = 0;
    flush_held();
  };

  std::deque<std::pair<bool, double>> recent;  // (crashed, dt) of the last 20 episodes
  double epsilon = ac.epsilon;
  uint32_t training_slot = 0;
  const double t0 = monotonic_seconds();
  double last_status = t0, last_rate_t = t0;
  uint64_t policy_steps = 0, last_rate_steps = 0, agent_steps = 0, last_rate_agent_steps = 0;
  double env_rate = 0, agent_rate = 0;
  long steps_done = 0;
  log::info("actor ", actor_id, ": ", ac.envs, " ", ac.scenario, " env(s), ", agents_max, " AVs each, frames ", oc.channels(),
            "x", oc.height, "x", oc.width, ", device ", device);

  std::vector<uint8_t> blob;
  while (!stop_requested() && monotonic_seconds() - t0 < duration && (max_steps < 0 || steps_done < max_steps)) {
    // newest weights and schedule
    int64_t v;
    if ((v = inbox.take_weights(1, &blob)) >= 0) {
      try {
        online.load_weights(blob);
        online_version = v;
      } catch (const std::exception& e) {
        log::warn("actor ", actor_id, ": rejected online weights v", v, ": ", e.what());
      }
    }
    if ((v = inbox.take_weights(2, &blob)) >= 0) {
      try {
        frozen.load_weights(blob);
        frozen_version = v;
      } catch (const std::exception& e) {
        log::warn("actor ", actor_id, ": rejected frozen weights v", v, ": ", e.what());
      }
    }
    msg::Schedule sched;
    if (inbox.schedule(&sched)) {
      epsilon = sched.epsilon();
      training_slot = sched.training_slot();
    }

    for (int e = 0; e < ac.envs; ++e) {
      env::MultiAgentEnv& en = *envs[e];
      const int n = en.agent_count();
      // act: the training slot with w+, the others with w- (w+ until a frozen copy exists)
      int n_online = 0, n_frozen = 0;
      std::vector<int> use_online(n, 0);
      for (int k = 0; k < n; ++k) {
        const bool slot_trains = static_cast<uint32_t>(k) == training_slot % static_cast<uint32_t>(n);
        use_online[k] = slot_trains || frozen_version < 0;
        (use_online[k] ? n_online : n_frozen)++;
      }
      for (int k = 0; k < n; ++k) {
        const float* f = en.vm_frame(k, 0);
        frames[k].resize(frame_floats);
        for (size_t i = 0; i < frame_floats; ++i) {
          frames[k][i] = static_cast<uint8_t>(std::lround(std::min(1.0f, std::max(0.0f, f[i])) * 255.0f));
        }
      }
      auto choose = [&](learner::QPolicy& policy, bool want_online, int64_t version) {
        std::vector<int> ks;
        for (int k = 0; k < n; ++k) {
          if (use_online[k] == want_online) ks.push_back(k);
        }
        if (ks.empty()) return;
        for (size_t j = 0; j < ks.size(); ++j) en.copy_vm_stack(ks[j], stacks.data() + j * stack_floats);
        if (version >= 0) policy.q_values(stacks.data(), static_cast<int>(ks.size()), q.data());
        for (size_t j = 0; j < ks.size(); ++j) {
          int a;
          if (version < 0 || rng.uniform() < epsilon) {
            a = rng.integer(sim::kActionCount);
          } else {
            const float* qs = q.data() + j * sim::kActionCount;
            a = static_cast<int>(std::max_element(qs, qs + sim::kActionCount) - qs);
          }
          actions[ks[j]] = static_cast<sim::MetaAction>(a);
        }
      };
      choose(online, true, online_version);
      choose(frozen, false, frozen_version);
      std::vector<int> was_done(n);
      for (int k = 0; k < n; ++k) was_done[k] = en.agent(k).done;
      const int t = en.simulation().steps();
      en.step(actions.data());
      ++policy_steps;
      for (int k = 0; k < n; ++k) {
        if (was_done[k]) continue;
        msg::AgentStep s;
        s.stream(stream_key(actor_id, e, k, episode[e]));
        s.t(static_cast<uint32_t>(t));
        s.agent(static_cast<uint8_t>(k));
        s.action(static_cast<uint8_t>(actions[k]));
        s.reward(static_cast<float>(en.agent(k).reward));
        s.done(en.agent(k).done);
        s.unsafe(false);
        s.policy_version(use_online[k] ? online_version : frozen_version);
        s.frame(frames[k]);
        batch_frame_bytes += frames[k].size();
        batch.steps().push_back(std::move(s));
        ++agent_steps;
      }
      if (batch_frame_bytes >= ac.batch_bytes) close_batch();
      if (en.episode_done()) {
        const auto m = en.metrics();
        msg::EpisodeSummary es;
        es.actor(actor_id);
        es.episode(episode[e]);
        es.scenario(m.scenario);
        es.behaviour(m.behaviour);
        es.crashed(m.crashed);
        es.dt_av(static_cast<float>(m.dt_av));
        double ret = 0;
        for (double r : m.returns) ret += r;
        es.mean_return(static_cast<float>(m.returns.empty() ? 0 : ret / m.returns.size()));
        es.length(static_cast<uint32_t>(m.steps));
        es.mission(m.mission);
        es.policy_version(online_version);
        w_episodes->write(&es);
        ++episodes_sent;
        recent.emplace_back(m.crashed, m.dt_av);
        if (recent.size() > 20) recent.pop_front();
        ++episode[e];
        en.reset(seed + static_cast<uint64_t>(e) * 7919 + episode[e] * 104729);
      }
    }
    ++steps_done;
    flush_held();
    if (ac.max_steps_per_s > 0) {
      // leave the CPU to the learner: at most max_steps_per_s policy steps per second per env
      const double due = t0 + steps_done / ac.max_steps_per_s;
      const double wait = due - monotonic_seconds();
      if (wait > 0) usleep(static_cast<useconds_t>(std::min(wait, 1.0) * 1e6));
    }

    const double now = monotonic_seconds();
    if (now - last_status >= ac.status_period) {
      env_rate = (policy_steps - last_rate_steps) / (now - last_rate_t);
      agent_rate = (agent_steps - last_rate_agent_steps) / (now - last_rate_t);
      last_rate_steps = policy_steps;
      last_rate_agent_steps = agent_steps;
      last_rate_t = now;
      last_status = now;
      msg::ProcessStatus st;
      st.role("actor");
      st.host(host_name());
      st.pid(static_cast<uint32_t>(getpid()));
      st.actor(actor_id);
      st.time(now - t0);
      st.env_steps_per_s(env_rate);
      st.transitions_per_s(agent_rate);
      st.transitions_total(sent_steps);
      st.epsilon(epsilon);
      st.version(online_version);
      st.buffered(held.size());
      st.dropped(dropped);
      double crashes = 0, dt = 0;
      for (const auto& [c, d] : recent) {
        crashes += c;
        dt += d;
      }
      st.recent_crash_percent(recent.empty() ? 0 : 100.0 * crashes / recent.size());
      st.recent_dt(recent.empty() ? 0 : dt / recent.size());
      st.episodes(episodes_sent);
      w_status->write(&st);
    }
  }
  close_batch();
  // give the learner a moment to take what is held, then report
  const double drain_until = monotonic_seconds() + 10.0;
  while (!held.empty() && monotonic_seconds() < drain_until) {
    flush_held();
    if (!held.empty()) usleep(50000);
  }
  w_transitions->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  w_episodes->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  log::info("actor ", actor_id, ": sent ", sent_batches, " batches, ", sent_steps, " steps, ", episodes_sent,
            " episodes; dropped ", dropped, ", still held ", held.size());
  if (opt.has("--stats")) {
    const nlohmann::json stats{{"actor", actor_id},          {"batches", sent_batches}, {"steps", sent_steps},
                               {"episodes", episodes_sent},  {"dropped", dropped},      {"held", held.size()},
                               {"online_version", online_version}, {"frozen_version", frozen_version},
                               {"policy_steps", policy_steps}, {"corrupt_weights", inbox.corrupt()},
                               {"versions_received", inbox.completed(1)}};
    const std::string text = stats.dump(2) + "\n";
    write_file_atomic(opt.get("--stats"), text.data(), text.size());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return foresight::run_main("foresight-actor", run, argc, argv); }
