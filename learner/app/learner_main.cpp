// foresight-learner: ingests transitions from every actor into a replay buffer that stores each
// frame once, trains the Q-network with double DQN, publishes weights on a period, runs the
// semi-sequential schedule (paper Algorithm 4), writes checkpoints atomically and resumes from
// the latest one on restart. Malformed samples are rejected and counted without stopping.
#include "foresight/common/atomic_file.hpp"
#include "foresight/common/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/common/random.hpp"
#include "foresight/env/env.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/q_policy.hpp"
#include "foresight/learner/replay_buffer.hpp"

#include "foresightPubSubTypes.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>

using namespace foresight;
using namespace eprosima::fastdds::dds;
namespace msg = foresight::msg;

namespace {

const char* kUsage = R"(usage: foresight-learner --config FILE.json [--duration SEC] [--max-updates N]
                         [--checkpoint-dir DIR] [--stats OUT.json] [--episodes-log OUT.csv]
  Trains from the transitions of every actor on DDS domain $FORESIGHT_DOMAIN and publishes weights
  and the schedule. Resumes from the newest valid checkpoint in the checkpoint directory. Stops on
  Ctrl-C/SIGTERM, after --duration seconds or --max-updates updates, writing a final checkpoint;
  --stats writes what it received per actor and what it rejected as JSON at exit; --episodes-log
  appends one CSV line per episode summary (for the learning curve).
)";

struct LearnerConfig {
  int replay_capacity = 8000;
  int prefill = 500;               ///< transitions before the first update (the paper's E_ini)
  double max_replay_ratio = 4.0;   ///< sampled transitions per received transition, at most
  int publish_every = 20;          ///< updates between weight broadcasts
  int phase_updates = 500;         ///< updates per semi-sequential phase
  double epsilon_start = 1.0, epsilon_end = 0.05;
  double epsilon_decay_updates = 2000;  ///< updates over which epsilon falls linearly
  double checkpoint_every = 60;    ///< [s]
  std::string checkpoint_dir = "runs/local/checkpoints";
  int chunk_bytes = 1 << 20;
  std::string device = "auto";
  learner::DqnConfig dqn;
};

LearnerConfig read_learner_config(const nlohmann::json& root, const std::string& file) {
  ConfigSection r(&root, file);
  LearnerConfig c;
  auto s = r.section("learner");
  c.replay_capacity = s.integer("replay_capacity", c.replay_capacity, 64, 10000000);
  c.prefill = s.integer("prefill", c.prefill, 1, 10000000);
  c.max_replay_ratio = s.number("max_replay_ratio", c.max_replay_ratio, 0.01, 1000);
  c.publish_every = s.integer("publish_every", c.publish_every, 1, 1000000);
  c.phase_updates = s.integer("phase_updates", c.phase_updates, 1, 100000000);
  c.epsilon_start = s.number("epsilon_start", c.epsilon_start, 0, 1);
  c.epsilon_end = s.number("epsilon_end", c.epsilon_end, 0, 1);
  c.epsilon_decay_updates = s.number("epsilon_decay_updates", c.epsilon_decay_updates, 1, 1e12);
  c.checkpoint_every = s.number("checkpoint_every", c.checkpoint_every, 0.1, 1e9);
  c.checkpoint_dir = s.text("checkpoint_dir", c.checkpoint_dir);
  c.chunk_bytes = s.integer("chunk_bytes", c.chunk_bytes, 1024, 64 << 20);
  c.device = s.choice("device", c.device, {"cpu", "cuda", "auto"});
  c.dqn = learner::read_dqn_config(s.section("dqn"));
  s.finish();
  return c;
}

// Takes transitions and episodes off the DDS readers, validates them and queues them for the
// training thread. Per-actor counters let the tests check that nothing was lost.
class Ingest : public DataReaderListener {
 public:
  Ingest(int channels, int height, int width, int actions) : c_(channels), h_(height), w_(width), actions_(actions) {}

  void on_data_available(DataReader* reader) override {
    const std::string topic = reader->get_topicdescription()->get_name();
    SampleInfo info;
    if (topic == net::kTransitionsTopic) {
      msg::TransitionBatch b;
      while (reader->take_next_sample(&b, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) accept(b);
      }
    } else if (topic == net::kEpisodesTopic) {
      msg::EpisodeSummary e;
      while (reader->take_next_sample(&e, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        std::lock_guard<std::mutex> lock(mu_);
        episodes_.push_back(e);
        ++episodes_total_;
      }
    }
  }

  void accept(const msg::TransitionBatch& b) {
    const size_t frame = static_cast<size_t>(c_) * h_ * w_;
    std::lock_guard<std::mutex> lock(mu_);
    auto& a = actors_[b.actor()];
    ++a.batches;
    if (a.next_sequence != b.sequence_number()) {
      if (b.sequence_number() > a.next_sequence) a.gaps += b.sequence_number() - a.next_sequence;
    }
    a.next_sequence = b.sequence_number() + 1;
    if (b.channels() != c_ || b.height() != h_ || b.width() != w_) {
      rejected_ += b.steps().size();
      a.rejected += b.steps().size();
      note_rejection("batch of actor " + std::to_string(b.actor()) + " has frames " + std::to_string(b.channels()) +
                     "x" + std::to_string(b.height()) + "x" + std::to_string(b.width()));
      return;
    }
    for (const auto& s : b.steps()) {
      if (s.frame().size() != frame || s.action() >= actions_ || !std::isfinite(s.reward())) {
        ++rejected_;
        ++a.rejected;
        note_rejection("step of actor " + std::to_string(b.actor()) + ": frame bytes " +
                       std::to_string(s.frame().size()) + " (want " + std::to_string(frame) + "), action " +
                       std::to_string(s.action()) + ", reward " + std::to_string(s.reward()));
        continue;
      }
      queue_.push_back(s);
      ++a.steps;
      ++steps_total_;
    }
  }

  void note_rejection(const std::string& what) {
    if (rejected_ <= 5 || rejected_ % 1000 == 0) log::warn("learner: rejected ", what, " (", rejected_, " so far)");
  }

  template <typename F>
  void drain(F&& f, std::vector<msg::EpisodeSummary>* episodes) {
    std::deque<msg::AgentStep> q;
    {
      std::lock_guard<std::mutex> lock(mu_);
      q.swap(queue_);
      episodes->assign(episodes_.begin(), episodes_.end());
      episodes_.clear();
    }
    for (const auto& s : q) f(s);
  }

  nlohmann::json stats() {
    std::lock_guard<std::mutex> lock(mu_);
    nlohmann::json per_actor = nlohmann::json::object();
    for (const auto& [id, a] : actors_) {
      per_actor[std::to_string(id)] = {{"batches", a.batches}, {"steps", a.steps}, {"gaps", a.gaps}, {"rejected", a.rejected}};
    }
    return {{"actors", per_actor}, {"steps", steps_total_}, {"rejected", rejected_}, {"episodes", episodes_total_}};
  }
  uint64_t rejected() {
    std::lock_guard<std::mutex> lock(mu_);
    return rejected_;
  }
  uint64_t steps_total() {
    std::lock_guard<std::mutex> lock(mu_);
    return steps_total_;
  }

 private:
  struct PerActor {
    uint64_t batches = 0, steps = 0, gaps = 0, rejected = 0, next_sequence = 0;
  };
  int c_, h_, w_, actions_;
  std::mutex mu_;
  std::deque<msg::AgentStep> queue_;
  std::deque<msg::EpisodeSummary> episodes_;
  std::map<uint32_t, PerActor> actors_;
  uint64_t rejected_ = 0, steps_total_ = 0, episodes_total_ = 0;
};

void publish_weights(DataWriter* w, int model, int64_t version, const std::vector<uint8_t>& blob, size_t chunk_bytes) {
  const uint64_t sum = net::word_checksum64(blob.data(), blob.size());
  const uint32_t chunks = static_cast<uint32_t>(std::max<size_t>(1, (blob.size() + chunk_bytes - 1) / chunk_bytes));
  const size_t size = (blob.size() + chunks - 1) / chunks;
  for (uint32_t c = 0; c < chunks; ++c) {
    msg::WeightsChunk m;
    m.model(static_cast<uint8_t>(model));
    m.version(version);
    m.chunk(c);
    m.chunks(chunks);
    m.total_bytes(blob.size());
    m.checksum(sum);
    const size_t begin = c * size, end = std::min(blob.size(), begin + size);
    m.bytes().assign(blob.begin() + static_cast<std::ptrdiff_t>(begin), blob.begin() + static_cast<std::ptrdiff_t>(end));
    w->write(&m);
  }
}

int run(int argc, char** argv) {
  Options opt(argc, argv, {"--config", "--duration", "--max-updates", "--checkpoint-dir", "--stats", "--episodes-log"});
  if (opt.help()) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::string path;
  const nlohmann::json root = required_config(opt, &path);
  ConfigSection top(&root, path);
  const std::string scenario = top.choice("scenario", "highway", sim::scenario_names());
  const env::EnvConfig ec = env::read_env_config(root, path, sim::scenario_kind(scenario),
                                                 {"scenario", "actor", "learner", "fleet", "eval"});
  LearnerConfig lc = read_learner_config(root, path);
  if (opt.has("--checkpoint-dir")) lc.checkpoint_dir = opt.get("--checkpoint-dir");
  const double duration = opt.number("--duration", 1e18, 0, 1e18);
  const long max_updates = opt.integer("--max-updates", -1, -1, 1L << 40);
  install_stop_handlers();

  const auto& oc = ec.observation;
  const int frames = 1 + static_cast<int>(std::lround(oc.history_seconds * ec.scenario.policy_frequency));
  const learner::NetworkShape shape{oc.channels(), frames, oc.height, oc.width, sim::kActionCount};
  const std::string device = lc.device == "auto" ? learner::default_device() : lc.device;
  learner::DqnTrainer trainer(shape, lc.dqn, device, 12345);
  learner::ReplayConfig rc;
  rc.capacity = lc.replay_capacity;
  learner::ReplayBuffer replay(shape, rc);
  std::vector<float> frame_f(static_cast<size_t>(oc.channels()) * oc.height * oc.width);
  // frames travel as round(255 v); the replay stores them the same way, so this round trip is exact
  auto push_step = [&](const msg::AgentStep& s) {
    const auto& f = s.frame();
    for (size_t i = 0; i < f.size() && i < frame_f.size(); ++i) frame_f[i] = f[i] / 255.0f;
    replay.push(s.stream(), static_cast<int>(s.t()), frame_f.data(), f.size(), s.action(), s.reward(), s.done(),
                s.unsafe());
  };
  RandomStream rng(777, 1);

  int64_t version = 0;
  uint64_t phase = 0;
  uint64_t transitions_at_start = 0;
  nlohmann::json meta;
  if (trainer.load_latest_checkpoint(lc.checkpoint_dir, &meta)) {
    const auto& m = meta.contains("metrics") ? meta["metrics"] : meta;
    version = m.value("version", int64_t{0});
    phase = m.value("phase", uint64_t{0});
    transitions_at_start = m.value("transitions", uint64_t{0});
    log::info("learner: resumed from checkpoint version ", version, " (", trainer.updates(), " updates) in ",
              lc.checkpoint_dir);
  }
  const int slots = ec.scenario.n_avs;
  const auto t0_wall = std::chrono::system_clock::now().time_since_epoch().count();

  net::Participant participant("foresight-learner");
  Ingest ingest(oc.channels(), oc.height, oc.width, sim::kActionCount);
  auto* t_transitions = participant.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType());
  auto* t_episodes = participant.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType());
  auto* t_weights = participant.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType());
  auto* t_schedule = participant.topic(net::kScheduleTopic, new msg::SchedulePubSubType());
  auto* t_status = participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType());
  auto* t_checkpoints = participant.topic(net::kCheckpointsTopic, new msg::CheckpointAnnouncementPubSubType());
  participant.reader(t_transitions, "transitions_reader", &ingest);
  participant.reader(t_episodes, "transitions_reader", &ingest);
  DataWriter* w_weights = participant.writer(t_weights, "weights_writer");
  DataWriter* w_schedule = participant.writer(t_schedule, "latest_writer");
  DataWriter* w_status = participant.writer(t_status, "status_writer");
  DataWriter* w_checkpoints = participant.writer(t_checkpoints, "latest_writer");

  // epsilon follows the learner's progress, not the actors' speed
  const uint64_t instance = fnv1a64(&t0_wall, sizeof t0_wall, static_cast<uint64_t>(getpid()));
  auto epsilon_at = [&](uint64_t /*transitions*/) {
    const double f = std::min(1.0, static_cast<double>(trainer.updates()) / lc.epsilon_decay_updates);
    return lc.epsilon_start + (lc.epsilon_end - lc.epsilon_start) * f;
  };
  auto publish_schedule = [&](uint64_t transitions) {
    msg::Schedule s;
    s.phase(phase);
    s.training_slot(static_cast<uint32_t>(phase % static_cast<uint64_t>(slots)));
    s.epsilon(static_cast<float>(epsilon_at(transitions)));
    s.learner_version(version);
    s.learner_instance(instance);
    w_schedule->write(&s);
  };
  // the first broadcast: online and frozen weights and the schedule
  publish_weights(w_weights, 1, version, trainer.online_weights(), static_cast<size_t>(lc.chunk_bytes));
  publish_weights(w_weights, 2, version, trainer.target_weights(), static_cast<size_t>(lc.chunk_bytes));
  publish_schedule(transitions_at_start);

  std::deque<std::pair<bool, double>> recent;
  std::vector<msg::EpisodeSummary> episodes;
  std::FILE* episodes_log = nullptr;
  if (opt.has("--episodes-log")) {
    const std::string log_path = opt.get("--episodes-log");
    const bool fresh = !std::ifstream(log_path).good();
    episodes_log = std::fopen(log_path.c_str(), "a");
    if (!episodes_log) throw std::runtime_error("cannot open '" + log_path + "' for appending");
    if (fresh) std::fprintf(episodes_log, "time_s,version,updates,actor,episode,crashed,dt_av,mean_return,length\n");
  }
  learner::Batch batch;
  const double t0 = monotonic_seconds();
  double last_status = t0, last_checkpoint = t0, last_rate_t = t0, loss = 0;
  uint64_t last_rate_updates = trainer.updates(), last_rate_steps = 0, sampled = 0, received = 0;
  int64_t updates_since_publish = 0;
  uint64_t phase_start = trainer.updates();
  double update_rate = 0, step_rate = 0;

  auto checkpoint = [&](const char* why) {
    const auto stats = ingest.stats();
    double crashes = 0, dt = 0;
    for (const auto& [c, d] : recent) {
      crashes += c;
      dt += d;
    }
    const double crash_pct = recent.empty() ? 0 : 100.0 * crashes / recent.size();
    const double dt_mean = recent.empty() ? 0 : dt / recent.size();
    nlohmann::json m{{"version", version},   {"phase", phase},         {"updates", trainer.updates()},
                     {"transitions", transitions_at_start + received}, {"scenario", scenario},
                     {"recent_crash_percent", crash_pct}, {"recent_dt", dt_mean},
                     {"config_hash", net::fnv1a64(reinterpret_cast<const uint8_t*>(root.dump().data()), root.dump().size())}};
    const std::string where = trainer.save_checkpoint(lc.checkpoint_dir, m);
    msg::CheckpointAnnouncement a;
    a.version(version);
    a.updates(trainer.updates());
    a.path(where);
    a.crash_percent(crash_pct);
    a.dt(dt_mean);
    w_checkpoints->write(&a);
    log::info("learner: checkpoint v", version, " (", why, ") -> ", where);
  };

  log::info("learner: shape ", shape.channels, "x", shape.frames, "x", shape.height, "x", shape.width, ", replay ",
            lc.replay_capacity, ", device ", device, ", ", slots, " AV slot(s)");
  while (!stop_requested() && monotonic_seconds() - t0 < duration &&
         (max_updates < 0 || static_cast<long>(trainer.updates()) < max_updates)) {
    ingest.drain(
        [&](const msg::AgentStep& s) {
          push_step(s);
          ++received;
        },
        &episodes);
    for (const auto& e : episodes) {
      if (episodes_log) {
        std::fprintf(episodes_log, "%.3f,%ld,%ld,%u,%lu,%d,%.2f,%.4f,%u\n", monotonic_seconds() - t0, (long)version,
                     (long)trainer.updates(), e.actor(), (unsigned long)e.episode(), e.crashed() ? 1 : 0, e.dt_av(),
                     e.mean_return(), e.length());
        std::fflush(episodes_log);
      }
      recent.emplace_back(e.crashed(), e.dt_av());
      if (recent.size() > 50) recent.pop_front();
    }
    const bool ready = replay.sampleable() >= static_cast<size_t>(lc.prefill) &&
                       static_cast<double>(sampled) < lc.max_replay_ratio * static_cast<double>(received);
    if (ready && replay.sample(lc.dqn.batch_size, rng, &batch)) {
      try {
        loss = trainer.update(batch);
      } catch (const learner::NonFiniteLossError& e) {
        log::warn("learner: skipped an update: ", e.what());
      }
      sampled += static_cast<uint64_t>(lc.dqn.batch_size);
      if (++updates_since_publish >= lc.publish_every) {
        ++version;
        publish_weights(w_weights, 1, version, trainer.online_weights(), static_cast<size_t>(lc.chunk_bytes));
        updates_since_publish = 0;
      }
      if (trainer.updates() - phase_start >= static_cast<uint64_t>(lc.phase_updates)) {
        // end of the phase: w- = w+ is disseminated and the next AV slot trains
        ++phase;
        phase_start = trainer.updates();
        ++version;
        const auto w = trainer.online_weights();
        publish_weights(w_weights, 1, version, w, static_cast<size_t>(lc.chunk_bytes));
        publish_weights(w_weights, 2, version, w, static_cast<size_t>(lc.chunk_bytes));
        publish_schedule(transitions_at_start + received);
        log::info("learner: phase ", phase, ": slot ", phase % static_cast<uint64_t>(slots), " trains, w- = w+ (v",
                  version, ")");
      }
    } else {
      usleep(2000);
    }
    const double now = monotonic_seconds();
    if (now - last_status >= 1.0) {
      update_rate = (trainer.updates() - last_rate_updates) / (now - last_rate_t);
      step_rate = (received - last_rate_steps) / (now - last_rate_t);
      last_rate_updates = trainer.updates();
      last_rate_steps = received;
      last_rate_t = now;
      last_status = now;
      publish_schedule(transitions_at_start + received);
      msg::ProcessStatus st;
      st.role("learner");
      st.host(host_name());
      st.pid(static_cast<uint32_t>(getpid()));
      st.time(now - t0);
      st.updates_per_s(update_rate);
      st.transitions_per_s(step_rate);
      st.transitions_total(received);
      st.replay_size(replay.size());
      st.replay_capacity(static_cast<uint64_t>(lc.replay_capacity));
      st.loss(loss);
      st.epsilon(epsilon_at(transitions_at_start + received));
      st.version(version);
      st.rejected(ingest.rejected() + replay.rejected());
      double crashes = 0, dt = 0;
      for (const auto& [c, d] : recent) {
        crashes += c;
        dt += d;
      }
      st.recent_crash_percent(recent.empty() ? 0 : 100.0 * crashes / recent.size());
      st.recent_dt(recent.empty() ? 0 : dt / recent.size());
      w_status->write(&st);
    }
    if (now - last_checkpoint >= lc.checkpoint_every) {
      checkpoint("periodic");
      last_checkpoint = now;
    }
  }
  // take what is still queued, then a final checkpoint
  ingest.drain(
      [&](const msg::AgentStep& s) {
        push_step(s);
        ++received;
      },
      &episodes);
  checkpoint("final");
  if (episodes_log) std::fclose(episodes_log);
  auto stats = ingest.stats();
  stats["updates"] = trainer.updates();
  stats["version"] = version;
  stats["replay_size"] = replay.size();
  stats["replay_bytes"] = replay.stats().bytes;
  stats["replay_rejected"] = replay.rejected();
  log::info("learner: ", trainer.updates(), " updates, version ", version, ", received ", stats["steps"].get<uint64_t>(),
            " steps, rejected ", stats["rejected"].get<uint64_t>());
  if (opt.has("--stats")) {
    const std::string text = stats.dump(2) + "\n";
    write_file_atomic(opt.get("--stats"), text.data(), text.size());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return foresight::run_main("foresight-learner", run, argc, argv); }
