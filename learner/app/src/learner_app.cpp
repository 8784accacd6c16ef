#include "learner_app.hpp"

#include "checkpoint_server.hpp"
#include "checkpointer.hpp"
#include "episode_log.hpp"
#include "ingest.hpp"
#include "learner_presence.hpp"
#include "learner_status.hpp"
#include "trainee.hpp"
#include "training_loop.hpp"
#include "weight_broadcaster.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/schedule.hpp"
#include "foresight/nets/q_policy.hpp"

namespace foresight::learner_app {

namespace {

/// One writer per checkpoint directory, for the whole run (released by the kernel at any exit).
std::unique_ptr<DirectoryLock> lock_directory(const std::string& dir) {
  try {
    return std::make_unique<DirectoryLock>(dir, "foresight-learner on host " + host_name() + " pid " + std::to_string(getpid()));
  } catch (const LockHeld& e) {
    throw cli::ConflictError(std::string("checkpoint directory ") + e.what() + ": one directory has one learner");
  }
}

}  // namespace

struct LearnerApp::Impl {
  Impl(const fleet::FleetConfig& config, const LearnerOptions& options);
  void open_topics();
  void resume();
  void log_start() const;

  const fleet::FleetConfig& fc;
  const LearnerOptions o;
  std::unique_ptr<DirectoryLock> dir_lock;
  const int threads;
  Trainee t;  // network shape, trainer, replay, rate limiter
  RunProgress progress;
  const uint64_t instance = new_process_instance();
  Ingest ingest;  // (before the participant: a reader's listener outlives the participant that calls it)
  CheckpointRequests checkpoint_requests;
  LearnerPresence presence;
  net::Participant participant;
  std::unique_ptr<WeightBroadcaster> weights;
  std::unique_ptr<StatusReporter> status;
  std::unique_ptr<Checkpointer> ckpt;
  std::unique_ptr<CheckpointServer> checkpoint_server;
  std::unique_ptr<learner::SemiSequentialSchedule> schedule;
  EpisodeLog episodes;
  std::unique_ptr<TrainingLoop> loop;
};

LearnerApp::Impl::Impl(const fleet::FleetConfig& config, const LearnerOptions& options)
    : fc(config),
      o(options),
      dir_lock(lock_directory(config.learner.checkpoint_dir)),
      threads(nets::set_intra_op_threads(config.learner.threads)),
      t(config),
      ingest(t.frame_spec()),
      presence(instance, fleet::fleet_contract(config), config.learner.checkpoint_dir),
      participant("foresight-learner"),
      episodes(options.episodes_path) {
  // Claim the domain before anything is published: an older learner there makes this one refuse.
  presence.attach(participant);
  presence.claim(fc.learner.claim_wait_s);
  open_topics();
  resume();
  // pulls over DDS (foresight-eval --from-fleet), served from a thread of their own
  checkpoint_server = std::make_unique<CheckpointServer>(participant, checkpoint_requests, fc.learner.checkpoint_dir,
                                                         static_cast<size_t>(fc.learner.chunk_bytes),
                                                         fc.learner.checkpoint_serve_bytes_per_s, instance);
  schedule = std::make_unique<learner::SemiSequentialSchedule>(schedule_config(fc), progress.phase, t.trainer.updates());
  loop = std::make_unique<TrainingLoop>(
      TrainingLoop::Parts{t, ingest, *weights, *status, *ckpt, *schedule, episodes,
                          [this](int64_t v, int64_t hpn_v, uint64_t bytes) { presence.announce(v, hpn_v, bytes); }},
      progress, LoopLimits{o.duration_s, o.max_updates, o.max_episodes, fc.fleet.max_env_steps});
}

void LearnerApp::Impl::open_topics() {
  // transitions and episodes of the actors that follow this learner: its partition only (a reader
  // elsewhere on these topics never holds the actors' writers: net::learner_partition)
  const std::string partition = net::learner_partition(instance);
  participant.reader(participant.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_reader", &ingest,
                     partition);
  participant.reader(participant.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "transitions_reader", &ingest,
                     partition);
  weights = std::make_unique<WeightBroadcaster>(
      participant.writer(participant.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_writer"),
      static_cast<size_t>(fc.learner.chunk_bytes), instance);
  status = std::make_unique<StatusReporter>(
      participant.writer(participant.topic(net::kScheduleTopic, new msg::SchedulePubSubType()), "latest_writer"),
      participant.writer(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_writer"), instance);
  ckpt = std::make_unique<Checkpointer>(
      t.trainer, fc.learner.checkpoint_dir, fc.learner.checkpoint_every_s, fc.scenario, fc.hash(),
      participant.writer(participant.topic(net::kCheckpointsTopic, new msg::CheckpointAnnouncementPubSubType()), "latest_writer"),
      instance, nlohmann::json{{"approach", fc.approach}, {"safety", safety::to_json(fc.safety)}});
  if (t.hpn) ckpt->also_hpn(t.hpn.get());
}

/// The newest valid checkpoint: weights, optimizer, updates, phase, and the AV steps the rate
/// limiter and the exploration schedule count from.
void LearnerApp::Impl::resume() {
  ckpt->resume(&progress);
  t.env_steps = progress.env_steps;
  t.limiter.restore(static_cast<int64_t>(progress.env_steps), static_cast<int64_t>(progress.samples));
  if (fc.learner.curve_every_env_steps > 0)
    ckpt->keep_curve(fc.run_dir() + "/curve", static_cast<uint64_t>(fc.learner.curve_every_env_steps));
}

void LearnerApp::Impl::log_start() const {
  t.log_start(fc);
  log::info("learner: ", threads, " intra-op thread(s); rate limiter ",
            t.limiter.enabled() ? std::to_string(fc.learner.samples_per_insert) + " samples per AV step (+-" +
                                      std::to_string(static_cast<int>(fc.learner.samples_per_insert_tolerance)) + ")"
                                : std::string("off"),
            fc.fleet.max_env_steps > 0 ? ", budget " + std::to_string(fc.fleet.max_env_steps) + " AV steps" : std::string());
}

LearnerApp::LearnerApp(const fleet::FleetConfig& config, const LearnerOptions& options)
    : impl_(std::make_unique<Impl>(config, options)) {}

LearnerApp::~LearnerApp() = default;

void LearnerApp::stop() { impl_->loop->stop(); }

int LearnerApp::run() {
  Impl& a = *impl_;
  a.loop->broadcast_first();
  a.log_start();
  a.loop->run();
  nlohmann::json stats = a.ingest.stats();
  stats["older_learner_announcements_ignored"] = a.presence.ignored_older();
  stats["rate_wait_s"] = a.loop->rate_wait_s();  // the learner ahead of the data, waiting (rate limiter on)
  const int code = write_learner_stats(a.o.stats_path, stats, a.t, a.progress);
  if (!a.episodes.failure().empty()) throw std::runtime_error(a.episodes.failure());
  return code;
}

}  // namespace foresight::learner_app
