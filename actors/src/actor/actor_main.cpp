// foresight-actor: runs several multi-agent environments, acts epsilon-greedily with the latest
// weights it received (the AV slot in training with w+, the others with w-), and publishes
// transitions in batches, episode summaries and its status over DDS. Starts before or after the
// learner; while no learner is matched it holds a bounded queue of batches and says so. This file
// only wires the parts beside it (publisher, inbox, policy runner, reporter).
#include "actor_reporter.hpp"
#include "credit_gate.hpp"
#include "policy_runner.hpp"
#include "step_recorder.hpp"
#include "transition_publisher.hpp"
#include "weights_inbox.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/common/dds.hpp"
#include "foresight/common/frame_codec.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/safety/episode_safety.hpp"

#include <memory>

using namespace foresight;
using namespace foresight::actor;
using eprosima::fastdds::dds::DataWriter;
namespace msg = foresight::msg;

int main(int argc, char** argv) {
  CLI::App app{"Runs the environments of the fleet config's \"actor\" section and publishes transitions to the "
               "learner over DDS (domain $FORESIGHT_DOMAIN, QoS $FORESIGHT_QOS); stops on Ctrl-C/SIGTERM, after "
               "--duration seconds or --max-steps policy steps per env.", "foresight-actor"};
  std::string config_path, stats_path;
  int actor_id = 0;
  long long seed_opt = -1, max_steps = -1;
  double duration = 1e9;
  cli::add_config(app, config_path, true, "fleet config (JSON)");
  cli::add_integer(app, "--actor-id", actor_id, 0, 4095, "this actor's id");
  cli::add_integer(app, "--seed", seed_opt, -1, cli::kMaxSeed,
                   "first episode seed; -1: 1000003 x actor id + 1000000007 x fleet.seed");
  cli::add_number(app, "--duration", duration, 0, 1e9, "seconds to run");
  cli::add_integer(app, "--max-steps", max_steps, -1, 1000000000000LL, "policy steps per env; -1: no limit");
  app.add_option("--stats", stats_path, "writes what was sent (batches, steps, episodes) as JSON at exit")->type_name("OUT.json");
  return cli::run_cli("foresight-actor", app, argc, argv, [&] {
    const fleet::FleetConfig fc = fleet::read_fleet_config(config_path);
    const uint64_t seed = seed_opt >= 0 ? static_cast<uint64_t>(seed_opt)
                                        : static_cast<uint64_t>(actor_id) * 1000003ULL +
                                              static_cast<uint64_t>(fc.fleet.seed) * 1000000007ULL;
    install_stop_handlers();
    std::vector<std::unique_ptr<env::MultiAgentEnv>> envs;
    std::vector<uint64_t> episode(static_cast<size_t>(fc.actor.envs), 0);
    for (int e = 0; e < fc.actor.envs; ++e) {
      envs.push_back(std::make_unique<env::MultiAgentEnv>(fc.env));
      envs.back()->reset(seed + static_cast<uint64_t>(e) * 7919);
    }
    const auto& oc = fc.env.observation;
    const nets::NetworkShape shape = fleet::network_shape(fc);
    const std::string device = fc.actor.device == "auto" ? nets::default_device() : fc.actor.device;
    const FrameCodec codec(oc.frame_value_max());

    WeightsInbox inbox(fleet::fleet_contract(fc));  // a reader's listener outlives the participant that calls it
    net::Participant participant("foresight-actor-" + std::to_string(actor_id));
    // Transitions and episodes go out through a participant of their own, made anew for each
    // learner instance followed: a learner that died while this host was cut off can stay in the
    // participant's discovery database (the discovery server never retracts it to a client that was
    // away), and its stale reader would keep the reliable writers' histories full for good.
    const std::string sender_name = "foresight-actor-" + std::to_string(actor_id) + "-sender";
    // Its writers are in the DDS partition of that learner instance (none before one is followed:
    // instance 0), so that no other reader on the topics can hold them (net::learner_partition).
    auto sender = std::make_unique<net::Participant>(sender_name);
    const auto transitions_writer = [](net::Participant& p, uint64_t learner) {
      return p.writer(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_writer", nullptr,
                      net::learner_partition(learner));
    };
    const auto episodes_writer = [](net::Participant& p, uint64_t learner) {
      return p.writer(p.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "transitions_writer", nullptr,
                      net::learner_partition(learner));
    };
    DataWriter* w_transitions = transitions_writer(*sender, 0);
    // Transitions go out once a learner that this actor fits has announced itself (the handshake).
    TransitionSink sink = dds_sink(&w_transitions);
    sink.matched = [&inbox, dds_matched = sink.matched] { return dds_matched() && inbox.learner_fits(); };
    const uint64_t actor_instance = new_process_instance();
    CreditGate credit(actor_instance, fc.learner.samples_per_insert > 0);  // the learner's rate limiter
    uint64_t av_sent = 0, av_total = 0;  // AV steps sent to the learner followed, and in all
    double credit_wait_s = 0;
    TransitionPublisher out({static_cast<uint32_t>(actor_id), static_cast<uint16_t>(oc.channels()), static_cast<uint16_t>(oc.height),
                             static_cast<uint16_t>(oc.width), static_cast<float>(codec.value_max()),
                             static_cast<size_t>(fc.actor.batch_bytes), static_cast<size_t>(fc.actor.buffer_batches),
                             actor_instance},
                            std::move(sink));
    out.track_learner_version([&inbox] { return inbox.known_version(); });
    ActorReporter report(static_cast<uint32_t>(actor_id), fc.actor.status_period_s, episodes_writer(*sender, 0),
                         participant.writer(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_writer"));
    PolicyRunner policy(shape, device, static_cast<uint32_t>(actor_id));
    // No weights blob may announce more than twice what this actor's own networks hold (float32
    // parameters) plus 1 MiB: three forged chunks of "1 GiB" each, before any announcement, took
    // an actor from 480 MB to 3.6 GB.
    const auto blob_bound = [](int64_t parameters) { return 2 * 4 * static_cast<uint64_t>(parameters) + (1u << 20); };
    inbox.bound_blob_bytes(1, blob_bound(policy.parameter_count()));
    inbox.bound_blob_bytes(2, blob_bound(policy.parameter_count()));
    log::info("actor ", actor_id, ": ", fc.actor.envs, " ", fc.scenario, " env(s), ", fc.env.scenario.n_avs, " AVs each, frames ",
              oc.channels(), "x", oc.height, "x", oc.width, " coded to ", codec.value_max(), ", device ", device,
              ", approach ", fc.approach, ", safety prioritizer ", fc.safety.enabled ? fc.safety.look_ahead : std::string("off"));

    StepRecorder recorder(static_cast<uint32_t>(actor_id), codec);
    recorder.send_kinematics(shape.k_floats > 0);
    if (fc.prediction.enabled) {  // VFN+P: the HPN chain for every AV, its frames in the VFN's input
      const predictor::HpnShape hpn_shape = fleet::hpn_shape(fc);
      auto hpn = std::make_unique<predictor::HybridPredictiveNetwork>(hpn_shape);
      inbox.bound_blob_bytes(0, blob_bound(hpn->parameter_count()));
      policy.enable_prediction(std::move(hpn),
                               std::make_unique<predictor::EnvChain>(fc.prediction.horizon_steps,
                                                                     1.0 / fc.env.scenario.policy_frequency, fc.safety.gp));
      recorder.send_predictions(policy.chain());
      log::info("actor ", actor_id, ": VFN+P: ", hpn_shape.window, " history + ", fc.prediction.horizon_steps,
                " predicted frames (persistence until the learner's HPN arrives)");
    }
    inbox.subscribe(participant);  // (after the bounds above)
    std::unique_ptr<safety::SafetyPrioritizer> prioritizer;  // its look-ahead from the one factory (hpn-gp: the chain's)
    if (fc.safety.enabled) prioritizer = policy.make_prioritizer(fc.safety);
    std::vector<safety::SafeChoice> choices;
    std::vector<safety::EpisodeSafety> safety_counts(static_cast<size_t>(fc.actor.envs));
    RandomStream rng(seed, 99);
    double epsilon = fc.actor.epsilon;
    uint32_t training_slot = 0;
    std::vector<sim::MetaAction> actions;
    std::vector<int> online;
    const double t0 = monotonic_seconds();
    std::string misfit;
    uint64_t followed = 0;  // the learner instance the writers were made for
    for (long long steps = 0; !stop_requested() && monotonic_seconds() - t0 < duration && (max_steps < 0 || steps < max_steps); ++steps) {
      if (misfit = inbox.misfit(); !misfit.empty()) break;
      if (const uint64_t instance = inbox.followed_instance(); instance != followed) {
        // the first learner, or a restarted one: new writers in its partition, nothing stale
        // matched to the old one
        out.learner_replaced([&] {
          sender.reset();
          sender = std::make_unique<net::Participant>(sender_name);
          w_transitions = transitions_writer(*sender, instance);
          report.use_episodes_writer(episodes_writer(*sender, instance));
        });
        // what the new learner will count from this actor first: the batches sent again (its
        // grants are what it has received plus a share; counting from 0 here would leave this
        // actor that much credit for ever, and it ran past the step budget); no newcomer share
        // until it lists this actor
        av_sent = out.pending_av_steps();
        credit.learner_replaced(av_sent);
        followed = instance;
      }
      policy.load_new_weights(inbox);
      if (msg::Schedule sched; inbox.schedule(&sched)) {
        epsilon = sched.epsilon();
        training_slot = sched.training_slot();
        credit.update(sched, av_sent);
      }
      // the rate limiter: a step of every env only within the learner's grant
      uint64_t needed = 0;
      for (const auto& en : envs)
        for (int k = 0; k < en->agent_count(); ++k) needed += en->agent(k).done ? 0 : 1;
      if (!credit.allows(av_sent, needed)) {
        out.close_batch();  // what is held goes out: the learner grants more once it has it
        out.flush();        // (also with no open batch: held batches wait for a matched learner)
        const double w0 = monotonic_seconds();
        usleep(1000);
        credit_wait_s += monotonic_seconds() - w0;
        report.set_rate(av_total, credit_wait_s);
        report.maybe_publish_status(monotonic_seconds(), monotonic_seconds() - t0, epsilon, policy, out, inbox);
        --steps;  // nothing was stepped (the loop's ++steps restores the count)
        continue;
      }
      for (int e = 0; e < fc.actor.envs; ++e) {
        env::MultiAgentEnv& en = *envs[e];
        policy.choose(en, training_slot, epsilon, rng, &actions, &online, prioritizer.get(), &choices);
        safety_counts[e].add(choices);
        recorder.before(en, e, episode[e], actions, choices);
        en.step(actions.data());
        report.count_step(recorder.after(en, online, policy, &out));
        av_sent += recorder.real_steps();
        av_total += recorder.real_steps();
        if (en.episode_done()) {
          env::EpisodeMetrics m = en.metrics();
          safety_counts[e].finish(&m);
          report.episode_done(m, episode[e], policy.online_version());
          en.reset(seed + static_cast<uint64_t>(e) * 7919 + ++episode[e] * 104729);
        }
      }
      out.flush();
      pace(fc.actor.max_steps_per_s, t0, steps + 1);  // an optional cap (the rate limiter is the pacing)
      report.set_rate(av_total, credit_wait_s);
      report.maybe_publish_status(monotonic_seconds(), monotonic_seconds() - t0, epsilon, policy, out, inbox);
    }
    if (!misfit.empty()) {  // nothing was sent to it; what is held is dropped with the process
      report.write_stats(stats_path, policy, out, inbox);
      throw cli::ConflictError(misfit);
    }
    out.drain(10.0);  // give the learner a moment to take what is held, then report
    w_transitions->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
    report.wait_for_acknowledgments(5.0);
    report.write_stats(stats_path, policy, out, inbox);
    return 0;
  });
}
