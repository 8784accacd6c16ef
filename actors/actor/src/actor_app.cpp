#include "actor_app.hpp"

#include "actor_reporter.hpp"
#include "av_watch.hpp"
#include "credit_gate.hpp"
#include "policy_runner.hpp"
#include "step_recorder.hpp"
#include "transition_publisher.hpp"
#include "weights_inbox.hpp"

#include "foresight/common/cli.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/frame_codec.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/decision_config.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/fleet/seeds.hpp"
#include "foresight/safety/episode_safety.hpp"

#include <atomic>
#include <vector>

namespace foresight::actor {

using eprosima::fastdds::dds::DataWriter;

namespace {

// Transitions and episodes go into the DDS partition of the learner instance followed (none before
// one is followed: instance 0), so that no other reader on the topics can hold them
// (net::learner_partition).
DataWriter* transitions_writer(net::Participant& p, uint64_t learner) {
  return p.writer(p.topic(net::kTransitionsTopic, new msg::TransitionBatchPubSubType()), "transitions_writer", nullptr,
                  net::learner_partition(learner));
}

DataWriter* episodes_writer(net::Participant& p, uint64_t learner) {
  return p.writer(p.topic(net::kEpisodesTopic, new msg::EpisodeSummaryPubSubType()), "transitions_writer", nullptr,
                  net::learner_partition(learner));
}

/// No weights blob may announce more than twice what this actor's own networks hold (float32
/// parameters) plus 1 MiB: three forged chunks of "1 GiB" each, before any announcement, took an
/// actor from 480 MB to 3.6 GB.
uint64_t blob_bound(int64_t parameters) { return 2 * 4 * static_cast<uint64_t>(parameters) + (1u << 20); }

uint64_t first_seed(const fleet::FleetConfig& fc, const ActorOptions& o) {
  return o.seed >= 0 ? static_cast<uint64_t>(o.seed) : fleet::first_training_seed(o.actor_id, fc.fleet.seed);
}

PublisherConfig publisher_config(const fleet::FleetConfig& fc, int actor_id, const FrameCodec& codec, uint64_t instance) {
  const auto& oc = fc.env.observation;
  return {static_cast<uint32_t>(actor_id),
          static_cast<uint16_t>(oc.channels()),
          static_cast<uint16_t>(oc.height),
          static_cast<uint16_t>(oc.width),
          static_cast<float>(codec.value_max()),
          static_cast<size_t>(fc.actor.batch_bytes),
          static_cast<size_t>(fc.actor.buffer_batches),
          instance};
}

}  // namespace

struct ActorApp::Impl {
  Impl(const fleet::FleetConfig& config, const ActorOptions& options);
  void wire_prediction();
  void follow_learner_if_replaced();
  bool out_of_credit();
  void step_envs();
  void publish_status();

  const fleet::FleetConfig& fc;
  const ActorOptions o;
  const uint64_t seed;
  const nets::NetworkShape shape;
  const std::string device;
  const FrameCodec codec;
  const uint64_t actor_instance = new_process_instance();
  std::vector<std::unique_ptr<env::MultiAgentEnv>> envs;
  std::vector<uint64_t> episode;
  WeightsInbox inbox;  // (before the participant: a reader's listener outlives the participant that calls it)
  AvWatch watch;       // foresight-monitor's page: one AV's view while someone watches (likewise before it)
  net::Participant participant;
  // Transitions and episodes go out through a participant of their own, made anew for each learner
  // instance followed: a learner that died while this host was cut off can stay in the
  // participant's discovery database (the discovery server never retracts it to a client that was
  // away), and its stale reader would keep the reliable writers' histories full for good.
  const std::string sender_name;
  std::unique_ptr<net::Participant> sender;
  DataWriter* w_transitions = nullptr;
  std::unique_ptr<TransitionPublisher> out;
  CreditGate credit;  // the learner's rate limiter
  std::unique_ptr<ActorReporter> report;
  PolicyRunner policy;
  StepRecorder recorder;
  std::unique_ptr<safety::SafetyPrioritizer> prioritizer;  // its look-ahead from the one factory (hpn-gp: the chain's)
  std::vector<safety::SafeChoice> choices;
  std::vector<safety::EpisodeSafety> safety_counts;
  RandomStream rng;
  double epsilon;
  uint32_t training_slot = 0;
  std::vector<sim::MetaAction> actions;
  std::vector<int> online;
  uint64_t followed = 0;               // the learner instance the writers were made for
  uint64_t av_sent = 0, av_total = 0;  // AV steps sent to the learner followed, and in all
  double credit_wait_s = 0, t0 = 0;
  std::atomic<bool> stop{false};
};

ActorApp::Impl::Impl(const fleet::FleetConfig& config, const ActorOptions& options)
    : fc(config),
      o(options),
      seed(first_seed(config, options)),
      shape(fleet::network_shape(config)),
      device(config.actor.device == "auto" ? nets::default_device() : config.actor.device),
      codec(config.env.observation.frame_value_max()),
      episode(static_cast<size_t>(config.actor.envs), 0),
      inbox(fleet::fleet_contract(config)),
      watch(static_cast<uint32_t>(options.actor_id), codec, config.prediction.enabled ? config.prediction.horizon_steps : 0),
      participant("foresight-actor-" + std::to_string(options.actor_id)),
      sender_name("foresight-actor-" + std::to_string(options.actor_id) + "-sender"),
      sender(std::make_unique<net::Participant>(sender_name)),
      credit(actor_instance, config.learner.samples_per_insert > 0),
      policy(shape, device, static_cast<uint32_t>(options.actor_id)),
      recorder(static_cast<uint32_t>(options.actor_id), codec),
      safety_counts(static_cast<size_t>(config.actor.envs)),
      rng(seed, 99),
      epsilon(config.actor.epsilon) {
  for (int e = 0; e < fc.actor.envs; ++e) {
    envs.push_back(std::make_unique<env::MultiAgentEnv>(fc.env));
    envs.back()->reset(fleet::training_episode_seed(seed, e, 0));
  }
  w_transitions = transitions_writer(*sender, 0);
  // Transitions go out once a learner that this actor fits has announced itself (the handshake).
  TransitionSink sink = dds_sink(&w_transitions);
  sink.matched = [this, dds_matched = sink.matched] { return dds_matched() && inbox.learner_fits(); };
  out = std::make_unique<TransitionPublisher>(publisher_config(fc, o.actor_id, codec, actor_instance), std::move(sink));
  out->track_learner_version([this] { return inbox.known_version(); });
  report = std::make_unique<ActorReporter>(
      static_cast<uint32_t>(o.actor_id), fc.actor.status_period_s, episodes_writer(*sender, 0),
      participant.writer(participant.topic(net::kStatusTopic, new msg::ProcessStatusPubSubType()), "status_writer"));
  inbox.bound_blob_bytes(1, blob_bound(policy.parameter_count()));
  inbox.bound_blob_bytes(2, blob_bound(policy.parameter_count()));
  const auto& oc = fc.env.observation;
  log::info("actor ", o.actor_id, ": ", fc.actor.envs, " ", fc.scenario, " env(s), ", fc.env.scenario.n_avs, " AVs each, frames ",
            oc.channels(), "x", oc.height, "x", oc.width, " coded to ", codec.value_max(), ", device ", device, ", approach ",
            fc.approach, ", safety prioritizer ", fc.safety.enabled ? fc.safety.look_ahead : std::string("off"));
  recorder.send_kinematics(shape.k_floats > 0);
  if (fc.prediction.enabled) wire_prediction();
  inbox.subscribe(participant);  // (after the bounds above)
  watch.subscribe(participant);
  if (fc.safety.enabled) prioritizer = policy.make_prioritizer(fc.safety);
}

/// VFN+P: the HPN chain for every AV, its frames in the VFN's input.
void ActorApp::Impl::wire_prediction() {
  const double step_s = 1.0 / fc.env.scenario.policy_frequency;
  inbox.bound_blob_bytes(0, blob_bound(fleet::enable_prediction(policy, fc, fc.safety.gp, step_s)));
  recorder.send_predictions(policy.chain());
  log::info("actor ", o.actor_id, ": VFN+P: ", fleet::hpn_shape(fc).window, " history + ", fc.prediction.horizon_steps,
            " predicted frames (persistence until the learner's HPN arrives)");
}

void ActorApp::Impl::follow_learner_if_replaced() {
  const uint64_t instance = inbox.followed_instance();
  if (instance == followed) return;
  // the first learner, or a restarted one: new writers in its partition, nothing stale matched to
  // the old one
  out->learner_replaced([&] {
    sender.reset();
    sender = std::make_unique<net::Participant>(sender_name);
    w_transitions = transitions_writer(*sender, instance);
    report->use_episodes_writer(episodes_writer(*sender, instance));
  });
  // what the new learner will count from this actor first: the batches sent again (its grants are
  // what it has received plus a share; counting from 0 here would leave this actor that much credit
  // for ever, and it ran past the step budget); no newcomer share until it lists this actor
  av_sent = out->pending_av_steps();
  credit.learner_replaced(av_sent);
  followed = instance;
}

/// The rate limiter: a step of every env only within the learner's grant. Out of credit, what is
/// held goes out (the learner grants more once it has it) and the actor waits a moment.
bool ActorApp::Impl::out_of_credit() {
  uint64_t needed = 0;
  for (const auto& en : envs)
    for (int k = 0; k < en->agent_count(); ++k) needed += en->agent(k).done ? 0 : 1;
  if (credit.allows(av_sent, needed)) return false;
  out->close_batch();
  out->flush();  // (also with no open batch: held batches wait for a matched learner)
  const double w0 = monotonic_seconds();
  usleep(1000);
  credit_wait_s += monotonic_seconds() - w0;
  publish_status();
  return true;
}

void ActorApp::Impl::step_envs() {
  for (int e = 0; e < fc.actor.envs; ++e) {
    env::MultiAgentEnv& en = *envs[e];
    policy.choose(en, training_slot, epsilon, rng, &actions, &online, prioritizer.get(), &choices);
    if (e == 0) {  // foresight-monitor's page: nobody watching, one clock read and one atomic load
      if (const double now = monotonic_seconds(); watch.watched(now)) watch.record(now, en, episode[0], policy, actions, online, choices);
    }
    safety_counts[e].add(choices);
    recorder.before(en, e, episode[e], actions, choices);
    en.step(actions.data());
    report->count_step(recorder.after(en, online, policy, out.get()));
    av_sent += recorder.real_steps();
    av_total += recorder.real_steps();
    if (en.episode_done()) {
      env::EpisodeMetrics m = en.metrics();
      safety_counts[e].finish(&m);
      report->episode_done(m, episode[e], policy.online_version());
      en.reset(fleet::training_episode_seed(seed, e, ++episode[e]));
    }
  }
  out->flush();
}

void ActorApp::Impl::publish_status() {
  report->set_rate(av_total, credit_wait_s);
  report->maybe_publish_status(monotonic_seconds(), monotonic_seconds() - t0, epsilon, policy, *out, inbox);
}

ActorApp::ActorApp(const fleet::FleetConfig& config, const ActorOptions& options) : impl_(std::make_unique<Impl>(config, options)) {}

ActorApp::~ActorApp() = default;

void ActorApp::stop() { impl_->stop.store(true); }

int ActorApp::run() {
  Impl& a = *impl_;
  a.t0 = monotonic_seconds();
  std::string misfit;
  for (long long steps = 0; !a.stop.load() && !stop_requested() && monotonic_seconds() - a.t0 < a.o.duration_s &&
                            (a.o.max_steps < 0 || steps < a.o.max_steps);) {
    if (misfit = a.inbox.misfit(); !misfit.empty()) break;
    a.follow_learner_if_replaced();
    a.policy.load_new_weights(a.inbox);
    if (msg::Schedule sched; a.inbox.schedule(&sched)) {
      a.epsilon = sched.epsilon();
      a.training_slot = sched.training_slot();
      a.credit.update(sched, a.av_sent);
    }
    if (a.out_of_credit()) continue;  // nothing was stepped
    a.step_envs();
    ++steps;
    pace(a.fc.actor.max_steps_per_s, a.t0, steps);  // an optional cap (the rate limiter is the pacing)
    a.publish_status();
  }
  if (!misfit.empty()) {  // nothing was sent to it; what is held is dropped with the process
    a.report->write_stats(a.o.stats_path, a.policy, *a.out, a.inbox);
    throw cli::ConflictError(misfit);
  }
  a.out->drain(10.0);  // give the learner a moment to take what is held, then report
  a.w_transitions->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  a.report->wait_for_acknowledgments(5.0);
  a.report->write_stats(a.o.stats_path, a.policy, *a.out, a.inbox);
  return 0;
}

}  // namespace foresight::actor
