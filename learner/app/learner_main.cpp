// foresight-learner: ingests transitions from every actor into a replay buffer that stores each
// frame once, trains the Q-network with double DQN, publishes weights and the semi-sequential
// schedule (paper Algorithm 4), writes checkpoints atomically and resumes from the latest one on
// restart. This file only wires the parts (ingest, schedule, broadcaster, checkpointer, episode
// log, status); each is a unit of its own beside it or in learner/.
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
#include "foresight/common/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/schedule.hpp"
#include "foresight/nets/q_policy.hpp"

using namespace foresight;
using namespace foresight::learner_app;
namespace msg = foresight::msg;

int main(int argc, char** argv) {
  CLI::App app{"Trains the VFN from the transitions of every actor on DDS domain $FORESIGHT_DOMAIN and publishes "
               "weights and the schedule; resumes from the newest valid checkpoint; stops on Ctrl-C/SIGTERM, after "
               "--duration seconds, --max-updates updates, --max-episodes episodes or fleet.max_env_steps AV steps, "
               "writing a final checkpoint.", "foresight-learner"};
  std::string config_path, checkpoint_dir, stats_path, episodes_path;
  double duration = 1e9;
  long long max_updates = -1, max_episodes = -1;
  bool check_only = false;
  cli::add_config(app, config_path, true, "fleet config (JSON)");
  cli::add_number(app, "--duration", duration, 0, 1e9, "seconds of training");
  cli::add_integer(app, "--max-updates", max_updates, -1, 1000000000000LL, "stop after this many updates; -1: no limit");
  cli::add_integer(app, "--max-episodes", max_episodes, -1, 1000000000LL,
                   "stop once this many episodes were received, counting those of the resumed checkpoint; "
                   "-1: the config's fleet.max_episodes (0 there: no limit)");
  app.add_option("--checkpoint-dir", checkpoint_dir, "overrides learner.checkpoint_dir")->type_name("DIR");
  app.add_option("--stats", stats_path, "writes what was received per actor and rejected, as JSON at exit")->type_name("OUT.json");
  app.add_option("--episodes-log", episodes_path, "appends one CSV line per episode (the learning curve)")->type_name("OUT.csv");
  app.add_flag("--check-config", check_only, "validate the whole config file, print the launcher's values as JSON, exit");
  return cli::run_cli("foresight-learner", app, argc, argv, [&] {
    fleet::FleetConfig fc = fleet::read_fleet_config(config_path);
    check_memory(fc, config_path);
    if (check_only) return print_launch_values(fc);
    if (!checkpoint_dir.empty()) fc.learner.checkpoint_dir = checkpoint_dir;
    if (max_episodes < 0) max_episodes = fc.fleet.max_episodes > 0 ? fc.fleet.max_episodes : -1;
    install_stop_handlers();
    // One writer per checkpoint directory, for the whole run (released by the kernel at any exit).
    std::unique_ptr<DirectoryLock> dir_lock;
    try {
      dir_lock = std::make_unique<DirectoryLock>(fc.learner.checkpoint_dir,
                                                 "foresight-learner on host " + host_name() + " pid " + std::to_string(getpid()));
    } catch (const LockHeld& e) {
      throw cli::ConflictError(std::string("checkpoint directory ") + e.what() + ": one directory has one learner");
    }
    const int threads = nets::set_intra_op_threads(fc.learner.threads);
    Trainee t(fc);  // network shape, trainer, replay, rate limiter
    RunProgress progress;
    const uint64_t instance = new_process_instance();

    Ingest ingest(t.frame_spec());  // a reader's listener outlives the participant that calls it
    CheckpointRequests checkpoint_requests;
    LearnerPresence presence(instance, fleet::fleet_contract(fc), fc.learner.checkpoint_dir);
    net::Participant participant("foresight-learner");
    // Claim the domain before anything is published: an older learner there makes this one refuse.
    presence.attach(participant);
    presence.claim(fc.learner.claim_wait_s);
    // transitions and episodes of the actors that follow this learner: its partition only (a
    // reader elsewhere on these topics never holds the actors' writers: net::learner_partition)
    const std::string partition = net::learner_partition(instance);
    participant.reader(participant.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_reader", &ingest,
                       partition);
    participant.reader(participant.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "transitions_reader", &ingest,
                       partition);
    WeightBroadcaster weights(participant.writer(participant.topic(net::kWeightsTopic, new msg::WeightsChunkPubSubType()), "weights_writer"),
                              static_cast<size_t>(fc.learner.chunk_bytes), instance);
    StatusReporter status(participant.writer(participant.topic(net::kScheduleTopic, new msg::SchedulePubSubType()), "latest_writer"),
                          participant.writer(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_writer"),
                          instance);
    Checkpointer ckpt(t.trainer, fc.learner.checkpoint_dir, fc.learner.checkpoint_every_s, fc.scenario, fc.hash(),
                      participant.writer(participant.topic(net::kCheckpointsTopic, new msg::CheckpointAnnouncementPubSubType()), "latest_writer"),
                      instance, nlohmann::json{{"approach", fc.approach}, {"safety", safety::to_json(fc.safety)}});
    if (t.hpn) ckpt.also_hpn(t.hpn.get());
    ckpt.resume(&progress);
    t.env_steps = progress.env_steps;
    t.limiter.restore(static_cast<int64_t>(progress.env_steps), static_cast<int64_t>(progress.samples));
    if (fc.learner.curve_every_env_steps > 0)
      ckpt.keep_curve(fc.run_dir() + "/curve", static_cast<uint64_t>(fc.learner.curve_every_env_steps));
    // pulls over DDS (foresight-eval --from-fleet), served from a thread of their own
    CheckpointServer checkpoint_server(participant, checkpoint_requests, fc.learner.checkpoint_dir,
                                       static_cast<size_t>(fc.learner.chunk_bytes), fc.learner.checkpoint_serve_bytes_per_s,
                                       instance);
    learner::SemiSequentialSchedule schedule(schedule_config(fc), progress.phase, t.trainer.updates());
    EpisodeLog episodes(episodes_path);

    TrainingLoop loop({t, ingest, weights, status, ckpt, schedule, episodes,
                       [&presence](int64_t v, int64_t hpn_v, uint64_t bytes) { presence.announce(v, hpn_v, bytes); }},
                      progress, {duration, max_updates, max_episodes, fc.fleet.max_env_steps});
    loop.broadcast_first();
    t.log_start(fc);
    log::info("learner: ", threads, " intra-op thread(s); rate limiter ",
              t.limiter.enabled() ? std::to_string(fc.learner.samples_per_insert) + " samples per AV step (+-" +
                                        std::to_string(static_cast<int>(fc.learner.samples_per_insert_tolerance)) + ")"
                                  : std::string("off"),
              fc.fleet.max_env_steps > 0 ? ", budget " + std::to_string(fc.fleet.max_env_steps) + " AV steps" : std::string());
    loop.run();
    nlohmann::json stats = ingest.stats();
    stats["older_learner_announcements_ignored"] = presence.ignored_older();
    stats["rate_wait_s"] = loop.rate_wait_s();  // the learner ahead of the data, waiting (rate limiter on)
    const int code = write_learner_stats(stats_path, stats, t, progress);
    if (!episodes.failure().empty()) throw std::runtime_error(episodes.failure());
    return code;
  });
}
