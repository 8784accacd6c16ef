// What watching one AV on foresight-monitor's page costs an actor (issue 26; docs/distributed.md
// "The fleet in a browser"): the actor's policy step of one environment (the fleet's vfn-p preset
// on the highway: the HPN chain, the VFN, the hpn-gp prioritizer, env.step) with
//   BM_ActorStep/0: nobody watching (the watch is one atomic load per step)
//   BM_ActorStep/1: watched: the AV's frame and prediction kept every step, a view published
//                   through a real Fast DDS writer at most twice a second of the bench's clock
//   BM_ActorStep/2: watched, a view published at every step (the worst case: 2 Hz is the cap)
// Run: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 taskset -c 1 build/tests/foresight_bench_watch
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "av_watch.hpp"
#include "policy_runner.hpp"

#include "foresight/common/process.hpp"
#include "foresight/fleet/fleet_config.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

using namespace foresight;

static void BM_ActorStep(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));
  const auto root = nlohmann::json::parse(R"({"approach": "vfn-p"})");
  const fleet::FleetConfig fc = fleet::read_fleet_config(root, "bench.json");
  env::MultiAgentEnv env(fc.env);
  actor::PolicyRunner policy(fleet::network_shape(fc), "cpu", 0);
  policy.enable_prediction(std::make_unique<predictor::HybridPredictiveNetwork>(fleet::hpn_shape(fc)),
                           std::make_unique<predictor::EnvChain>(fc.prediction.horizon_steps,
                                                                 1.0 / fc.env.scenario.policy_frequency, fc.safety.gp));
  policy.use_initial_weights(0);
  auto prioritizer = policy.make_prioritizer(fc.safety);
  const FrameCodec codec(fc.env.observation.frame_value_max());
  actor::AvWatch watch(1, codec, fc.prediction.horizon_steps);
  net::Participant participant("foresight-actor-1");
  watch.subscribe(participant);
  msg::WatchRequest r;  // what the monitor sends about once a second while a page shows AV 0
  r.actor(1);
  r.slot(0);
  r.lease_s(3);
  RandomStream rng(1);
  std::vector<sim::MetaAction> actions;
  std::vector<int> online;
  std::vector<safety::SafeChoice> choices;
  uint64_t seed = 0, episode = 0, step = 0;
  double clock = 0;  // the watch's clock: 0.1 s per step (a 10 Hz actor), or 1 s (a view every step)
  env.reset(seed);
  for (auto _ : state) {
    if (env.episode_done()) {
      state.PauseTiming();
      env.reset(++seed);
      ++episode;
      state.ResumeTiming();
    }
    policy.choose(env, 0, 0.0, rng, &actions, &online, prioritizer.get(), &choices);
    clock += mode == 2 ? 1.0 : 0.1;
    if (mode > 0 && (mode == 2 || step % 10 == 0)) watch.request(r, clock);  // once a second of the clock
    ++step;
    if (watch.watched(clock)) watch.record(clock, env, episode, policy, actions, online, choices);
    env.step(actions.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["views"] = static_cast<double>(watch.views_sent());
  state.SetLabel(mode == 0 ? "nobody watching" : mode == 1 ? "watched, a view per 0.5 s (10 steps/s)" : "watched, a view every step");
}
BENCHMARK(BM_ActorStep)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
