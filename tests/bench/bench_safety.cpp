// The safety prioritizer's cost in an actor's policy step (docs/safety.md "Cost"). The scene is
// the `fast` observation preset on the highway with 3 AVs among 15 vehicles.
//   BM_ActorStep/0: VFN forward for the 3 AVs (nets::QPolicy, untrained weights) + env.step, the
//                   actions those of /1 (its prioritizer runs with the clock stopped: same scenes).
//   BM_ActorStep/1: the same + the prioritizer with the GP-indirect look-ahead checking EVERY
//                   action of every AV (observe + 5 checks each; the worst case of Algorithm 3).
//   BM_ActorStep/2: the same with the constant-speed look-ahead.
//   BM_PrioritizerPerAgent/<look-ahead>: observe + 5 checks of one AV (0: cs, 1: gp-indirect).
//   BM_Observe/<look-ahead>: observe() alone (one check = (PerAgent - Observe) / 5).
//   BM_Rollout: the ego rollout of one check alone.
// Run on one core: OMP_NUM_THREADS=1 taskset -c 1 build/tests/foresight_bench_safety
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "foresight/env/env.hpp"
#include "foresight/nets/network_shape.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

using namespace foresight;
using sim::MetaAction;

namespace {

env::EnvConfig bench_config() {
  env::EnvConfig c = env::default_env_config(sim::ScenarioKind::kHighway);
  c.observation = env::observation_preset("fast");
  c.scenario.n_avs = 3;
  c.scenario.n_hvs = 12;
  return c;
}

safety::SafetyConfig safety_config(const char* look_ahead) {
  safety::SafetyConfig c;
  c.enabled = true;
  c.look_ahead = look_ahead;
  return c;
}

/// Steps `env` until it is at a policy step with history (and resets it when the episode ends).
void advance(env::MultiAgentEnv& e, uint64_t* seed, const std::vector<MetaAction>& idle) {
  if (e.episode_done()) {
    e.reset(++*seed);
    e.step(idle.data());
  }
}

}  // namespace

static void BM_ActorStep(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(0));  // 0 no prioritizer, 1 gp-indirect, 2 cs
  env::MultiAgentEnv e(bench_config());
  const nets::NetworkShape shape = nets::fast_network_shape();
  nets::QPolicy policy(shape, "cpu");
  safety::SafetyPrioritizer prioritizer(safety_config(mode == 2 ? "cs" : "gp-indirect"));
  const int n = e.agent_count();
  std::vector<float> stacks(static_cast<size_t>(shape.stack_floats()) * n), q(static_cast<size_t>(shape.actions) * n);
  std::vector<MetaAction> actions(n, MetaAction::kIdle), idle(n, MetaAction::kIdle);
  RandomStream rng(1);
  uint64_t seed = 0;
  e.reset(seed);
  e.step(idle.data());
  safety::SafeChoice choice;
  int64_t unsafe = 0, decisions = 0;
  for (auto _ : state) {
    if (e.episode_done()) {
      state.PauseTiming();
      advance(e, &seed, idle);
      state.ResumeTiming();
    }
    for (int k = 0; k < n; ++k) e.copy_vm_stack(k, stacks.data() + static_cast<size_t>(shape.stack_floats()) * k);
    policy.q_values(stacks.data(), n, q.data());
    // Mode 0 chooses the same actions as mode 1 with the clock stopped, so that both drive the same
    // scenes and the difference is the prioritizer alone.
    if (mode == 0) state.PauseTiming();
    for (int k = 0; k < n; ++k) {
      if (e.agent(k).done) continue;
      const float* qk = q.data() + static_cast<size_t>(shape.actions) * k;
      const auto order = safety::exploration_order(qk, 0.0, rng);
      prioritizer.observe(e, k);
      for (MetaAction a : order) {
        const safety::ActionCheck c = prioritizer.check(e, k, a);  // every action, the worst case
        unsafe += !c.safe;
      }
      prioritizer.choose(e, k, order, &choice);  // reuses the observation and the checks
      actions[k] = choice.action;
      ++decisions;
    }
    if (mode == 0) state.ResumeTiming();
    e.step(actions.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["unsafe_per_decision"] = decisions ? static_cast<double>(unsafe) / decisions : 0.0;
  state.SetLabel(mode == 0   ? "VFN + env.step (actions of /1, chosen off the clock)"
                 : mode == 1 ? "VFN + prioritizer(gp-indirect, 5 checks/AV) + env.step"
                             : "VFN + prioritizer(cs, 5 checks/AV) + env.step");
}
BENCHMARK(BM_ActorStep)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

static void BM_PrioritizerPerAgent(benchmark::State& state) {
  const bool gp = state.range(0) == 1;
  env::MultiAgentEnv e(bench_config());
  safety::SafetyPrioritizer prioritizer(safety_config(gp ? "gp-indirect" : "cs"));
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  uint64_t seed = 0;
  e.reset(seed);
  e.step(idle.data());
  int k = 0, steps = 0;
  for (auto _ : state) {
    prioritizer.observe(e, k);
    for (int a = 0; a < sim::kActionCount; ++a)
      benchmark::DoNotOptimize(prioritizer.check(e, k, static_cast<MetaAction>(a)));
    if (++k == e.agent_count()) {  // a new scene every round of agents
      state.PauseTiming();
      k = 0;
      e.step(idle.data());
      if (++steps % 10 == 0 || e.episode_done()) {
        e.reset(++seed);
        e.step(idle.data());
      }
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(gp ? "observe(gp-indirect) + 5 checks, one AV" : "observe(cs) + 5 checks, one AV");
}
BENCHMARK(BM_PrioritizerPerAgent)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

static void BM_Observe(benchmark::State& state) {
  const bool gp = state.range(0) == 1;
  env::MultiAgentEnv e(bench_config());
  safety::SafetyPrioritizer prioritizer(safety_config(gp ? "gp-indirect" : "cs"));
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  e.reset(0);
  e.step(idle.data());
  int k = 0;
  for (auto _ : state) {
    prioritizer.observe(e, k);
    k = (k + 1) % e.agent_count();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["perceived"] = static_cast<double>(prioritizer.futures(0).size());
  state.SetLabel(gp ? "observe(gp-indirect) alone: the look-ahead of one AV"
                    : "observe(cs) alone: the look-ahead of one AV");
}
BENCHMARK(BM_Observe)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

static void BM_Rollout(benchmark::State& state) {
  env::MultiAgentEnv e(bench_config());
  std::vector<MetaAction> idle(e.agent_count(), MetaAction::kIdle);
  e.reset(0);
  e.step(idle.data());
  sim::EgoRollout rollout = sim::EgoRollout::for_scenario(e.config().scenario, 4, 5);
  const int ego = e.simulation().av_index(0);
  int a = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rollout.run(e.simulation().road(), ego, static_cast<MetaAction>(a)).data());
    a = (a + 1) % sim::kActionCount;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("ego rollout alone: 4 policy steps x 15 frames");
}
BENCHMARK(BM_Rollout)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
