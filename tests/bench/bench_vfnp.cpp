// One VFN+P policy step of an actor (docs/prediction.md "Cost"), beside the plain VFN step: the
// `fast` preset on the highway with 3 AVs among 15 vehicles, one core.
//   BM_PolicyStep/0: VFN (3 frames) for the 3 AVs + the prioritizer (gp-indirect look-ahead,
//                    every action checked: the worst case of Algorithm 3) + env.step
//   BM_PolicyStep/1: VFN+P (HPN maps 32, the paper's widths): the HPN chain (M = 4, GP-corrected K', one batched HPN call per step
//                    for the 3 AVs) + the VFN over 3 + 4 frames + the prioritizer (hpn-gp
//                    look-ahead, every action checked) + env.step
//   BM_PolicyStep/2, /3: the same with HPN maps 16, 8 (8: the fleet's default, prediction.maps)
//   BM_Chain/<AVs>/<maps>: EnvChain::run alone (HPN latent 512, untrained: the cost does not
//                    depend on the weights)
// Run: OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 taskset -c 1 build/tests/foresight_bench_vfnp
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "foresight/env/env.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

using namespace foresight;
using sim::MetaAction;

namespace {

env::EnvConfig bench_config(int avs = 3) {
  env::EnvConfig c = env::default_env_config(sim::ScenarioKind::kHighway);
  c.observation = env::observation_preset("fast");
  c.scenario.n_avs = avs;
  c.scenario.n_hvs = 15 - avs;
  return c;
}

constexpr int kSteps = 4;

}  // namespace

static void BM_PolicyStep(benchmark::State& state) {
  const bool vfnp = state.range(0) >= 1;
  const int maps = state.range(0) == 1 ? 32 : state.range(0) == 2 ? 16 : 8;
  env::MultiAgentEnv e(bench_config());
  const int n = e.agent_count(), history = e.history_length();
  const nets::NetworkShape shape{4, history + (vfnp ? kSteps : 0), 32, 128, 5};
  nets::QPolicy policy(shape, "cpu");
  predictor::HybridPredictiveNetwork hpn(predictor::hpn_shape_for(e.config().observation, history, 512, maps));
  predictor::EnvChain chain(kSteps, 1.0, predictor::default_look_ahead_options());
  safety::SafetyConfig sc;
  sc.enabled = true;
  sc.look_ahead = vfnp ? "hpn-gp" : "gp-indirect";
  std::unique_ptr<safety::SafetyPrioritizer> prioritizer =
      vfnp ? std::make_unique<safety::SafetyPrioritizer>(sc, predictor::make_chain_look_ahead(chain.mutable_predictions()))
           : std::make_unique<safety::SafetyPrioritizer>(sc);
  std::vector<float> stacks(static_cast<size_t>(shape.stack_floats()) * n), q(static_cast<size_t>(shape.actions) * n);
  std::vector<MetaAction> actions(n, MetaAction::kIdle), idle(n, MetaAction::kIdle);
  std::vector<int> driving;
  RandomStream rng(1);
  uint64_t seed = 0;
  e.reset(seed);
  e.step(idle.data());
  safety::SafeChoice choice;
  for (auto _ : state) {
    if (e.episode_done()) {
      state.PauseTiming();
      e.reset(++seed);
      e.step(idle.data());
      state.ResumeTiming();
    }
    driving.clear();
    for (int k = 0; k < n; ++k)
      if (!e.agent(k).done) driving.push_back(k);
    if (vfnp) chain.run(e, &hpn, 0);
    for (int k = 0; k < n; ++k) {
      float* out = stacks.data() + static_cast<size_t>(shape.stack_floats()) * k;
      if (vfnp && !e.agent(k).done)
        predictor::write_vfn_input(e, k, chain.predictions()[static_cast<size_t>(k)], out);
      else
        e.copy_vm_stack(k, out);
    }
    policy.q_values(stacks.data(), n, q.data());
    for (int k : driving) {
      const auto order = safety::exploration_order(q.data() + static_cast<size_t>(shape.actions) * k, 0.0, rng);
      prioritizer->observe(e, k);
      for (MetaAction a : order) benchmark::DoNotOptimize(prioritizer->check(e, k, a));  // every action
      prioritizer->choose(e, k, order, &choice);
      actions[k] = choice.action;
    }
    e.step(actions.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(!vfnp     ? "VFN: VFN(3 frames) + prioritizer(gp-indirect, 5 checks/AV) + env.step"
                 : maps == 32 ? "VFN+P, HPN maps 32 (paper): chain(M=4, 3 AVs) + VFN(3+4 frames) + prioritizer(hpn-gp) + env.step"
                 : maps == 16 ? "VFN+P, HPN maps 16: the same"
                              : "VFN+P, HPN maps 8 (the fleet's default): the same");
}
BENCHMARK(BM_PolicyStep)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

static void BM_Chain(benchmark::State& state) {
  const int avs = static_cast<int>(state.range(0)), maps = static_cast<int>(state.range(1));
  env::MultiAgentEnv e(bench_config(avs));
  predictor::HybridPredictiveNetwork hpn(predictor::hpn_shape_for(e.config().observation, e.history_length(), 512, maps));
  predictor::EnvChain chain(kSteps, 1.0, predictor::default_look_ahead_options());
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  e.reset(0);
  for (int i = 0; i < 3; ++i) e.step(idle.data());
  std::vector<int> agents;
  for (int k = 0; k < avs; ++k) agents.push_back(k);
  for (auto _ : state) chain.run(e, &hpn, agents, 0);
  state.SetItemsProcessed(state.iterations() * avs);
}
BENCHMARK(BM_Chain)->ArgNames({"avs", "maps"})->Args({1, 32})->Args({3, 32})->Args({3, 16})->Args({3, 8})->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
