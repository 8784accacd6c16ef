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

    // the first broadcast: the announcement, online and frozen weights and the schedule
    const std::vector<uint8_t> first = t.trainer.online_weights();
    const int64_t hpn_first = t.hpn ? t.hpn->updates() : -1;
    presence.announce(progress.version, hpn_first,
                      std::max<uint64_t>(first.size(), t.hpn ? t.hpn->weights().size() : 0));
    weights.publish(Model::kOnline, progress.version, first);
    weights.publish(Model::kFrozen, progress.version, t.trainer.target_weights());
    if (t.hpn && t.hpn->publish_due()) weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
    status.publish_schedule(schedule, t, progress.version, monotonic_seconds());
    t.log_start(fc);
    log::info("learner: ", threads, " intra-op thread(s); rate limiter ",
              t.limiter.enabled() ? std::to_string(fc.learner.samples_per_insert) + " samples per AV step (+-" +
                                        std::to_string(static_cast<int>(fc.learner.samples_per_insert_tolerance)) + ")"
                                  : std::string("off"),
              fc.fleet.max_env_steps > 0 ? ", budget " + std::to_string(fc.fleet.max_env_steps) + " AV steps" : std::string());
    const double t0 = monotonic_seconds();
    // Training time and episodes add up over the runs of one checkpoint directory (a resumed run
    // goes on from the checkpoint's): the episode log's time axis, the checkpoint's train_s.
    const double train_s_at_start = progress.train_s;
    std::vector<msg::EpisodeSummary> new_episodes;
    auto take_queued = [&] {
      const double now = monotonic_seconds();
      ingest.drain([&](const msg::AgentStep& s, uint64_t sender) { t.push(s, sender, now); }, &new_episodes);
      progress.transitions = t.transitions_at_start + t.received;
      progress.env_steps = t.env_steps;
      progress.samples = static_cast<uint64_t>(t.limiter.samples());
      if (new_episodes.empty()) return;  // the window only changes with new episodes
      for (const auto& e : new_episodes) episodes.add(e, train_s_at_start + monotonic_seconds() - t0, progress.version, t.trainer.updates());
      progress.episodes += new_episodes.size();
      progress.recent_crash_percent = episodes.recent().crash_percent();
      progress.recent_dt = episodes.recent().mean_dt();
      progress.recent_masked = episodes.recent().mean_masked();
    };
    t.transitions_at_start = progress.transitions;
    double rate_wait_s = 0;  // the learner held back by the rate limiter (ahead of the data)
    bool steps_spent = false;
    auto budget_left = [&] {
      return monotonic_seconds() - t0 < duration && (max_updates < 0 || t.trainer.updates() < max_updates) &&
             (max_episodes < 0 || progress.episodes < static_cast<uint64_t>(max_episodes)) && !steps_spent;
    };
    while (!stop_requested() && budget_left()) {
      take_queued();
      const Trainee::Step done = t.train_once(progress.version);
      if (done == Trainee::Step::kHpnOnly) {
        if (t.hpn->publish_due()) weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
      } else if (done == Trainee::Step::kUpdated) {
        const learner::ScheduleStep step = schedule.after_update(t.trainer.updates());
        if (step.publish_online) {
          const std::vector<uint8_t> w = t.trainer.online_weights();
          weights.publish(Model::kOnline, ++progress.version, w);
          if (step.publish_frozen) weights.publish(Model::kFrozen, progress.version, w);  // w- = w+
        }
        if (t.hpn && t.hpn->publish_due()) weights.publish(Model::kHpn, t.hpn->updates(), t.hpn->weights());
        progress.phase = schedule.phase();
        if (step.phase_changed) status.phase_changed(schedule, t, progress.version, monotonic_seconds());
      } else {
        // the step budget is spent once every AV step was received and no further update is allowed
        // (below the prefill with the budget spent: no more data comes, e.g. a learner resumed at its budget)
        if (t.limiter.budget_spent() && (t.waiting_for_data() || !t.limiter.enabled() || t.below_prefill())) steps_spent = true;
        const double w0 = monotonic_seconds();
        usleep(t.limiter.enabled() ? 500 : 2000);
        if (t.waiting_for_data()) rate_wait_s += monotonic_seconds() - w0;
      }
      const double now = monotonic_seconds();
      status.maybe_publish_grants(schedule, t, progress.version, now);
      if (status.maybe_publish(now, now - t0, schedule, t, progress, ingest.rejections(), rate_wait_s)) {
        // (an announcement claiming an older learner, now, is ignored and counted: LearnerPresence)
        presence.announce(progress.version, t.hpn ? t.hpn->updates() : -1, weights.max_bytes());
      }
      progress.train_s = train_s_at_start + (now - t0);
      progress.samples = static_cast<uint64_t>(t.limiter.samples());
      ckpt.maybe_save(now, progress);
      ckpt.maybe_curve(progress);
    }
    take_queued();  // what is still queued, then the final checkpoint
    progress.train_s = train_s_at_start + (monotonic_seconds() - t0);
    if (max_episodes >= 0 && progress.episodes >= static_cast<uint64_t>(max_episodes))
      log::info("learner: ", progress.episodes, " episodes received (--max-episodes ", max_episodes, "): stopping");
    if (steps_spent)
      log::info("learner: ", t.env_steps, " AV steps received (fleet.max_env_steps ", fc.fleet.max_env_steps, "), ",
                t.trainer.updates(), " updates (", t.limiter.ratio(), " samples per AV step): stopping");
    log::info("learner: waited ", rate_wait_s, " s on the rate limiter for data");
    ckpt.save("final", progress);
    ckpt.final_curve(progress);
    nlohmann::json stats = ingest.stats();
    stats["older_learner_announcements_ignored"] = presence.ignored_older();
    stats["rate_wait_s"] = rate_wait_s;  // the learner ahead of the data, waiting (rate limiter on)
    const int code = write_learner_stats(stats_path, stats, t, progress);
    if (!episodes.failure().empty()) throw std::runtime_error(episodes.failure());
    return code;
  });
}
