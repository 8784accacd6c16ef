// Simulator throughput. BM_DenseScene steps the 51-vehicle, 4-lane scene recorded from highway-env
// (tests/data/highway_env_extra/d1_dense_51veh.json) and reports vehicle-steps per second
// (items_per_second); BM_Scenario runs whole policy steps of each scenario with idle AVs.
#include "foresight/env/env.hpp"
#include "foresight/sim/fixture.hpp"
#include "foresight/sim/scenario.hpp"

#include <benchmark/benchmark.h>

using namespace foresight::sim;

static void BM_DenseScene(benchmark::State& state) {
  const std::string path = std::string(FORESIGHT_TEST_DATA_DIR) + "/highway_env_extra/d1_dense_51veh.json";
  Fixture f = load_fixture_file(path);
  const int frames = static_cast<int>(state.range(0));
  int64_t vehicle_steps = 0;
  for (auto _ : state) {
    Road road = *f.road;  // the same 150-step scene every iteration (a copy is ~1% of the steps)
    for (int k = 0; k < frames; ++k) {
      road.act();
      road.step(f.dt);
    }
    vehicle_steps += static_cast<int64_t>(frames) * road.vehicle_count();
    benchmark::DoNotOptimize(road.vehicles().data());
  }
  state.SetItemsProcessed(vehicle_steps);
  state.counters["vehicles"] = f.road->vehicle_count();
}
BENCHMARK(BM_DenseScene)->Arg(150)->Unit(benchmark::kMillisecond);

static void BM_Scenario(benchmark::State& state) {
  const auto kind = static_cast<ScenarioKind>(state.range(0));
  Simulation sim(default_scenario_config(kind));
  std::vector<MetaAction> idle(sim.av_count(), MetaAction::kIdle);
  uint64_t seed = 0;
  int64_t policy_steps = 0, vehicle_frames = 0;
  for (auto _ : state) {
    if (sim.done()) {
      state.PauseTiming();
      sim.reset(++seed);
      idle.assign(sim.av_count(), MetaAction::kIdle);
      state.ResumeTiming();
    }
    const int n = sim.road().vehicle_count();
    sim.step(idle.data());
    ++policy_steps;
    vehicle_frames += static_cast<int64_t>(n) * sim.config().simulation_frequency / sim.config().policy_frequency;
  }
  state.SetItemsProcessed(policy_steps);
  state.counters["vehicle_steps_per_s"] = benchmark::Counter(static_cast<double>(vehicle_frames), benchmark::Counter::kIsRate);
  state.SetLabel(scenario_names()[state.range(0)]);
}
BENCHMARK(BM_Scenario)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

// Multi-agent policy steps with every AV's VelocityMap and K rendered (and the social reward),
// per scenario (first argument) and observation preset (second: 0 fast, 1 paper).
static void BM_EnvStep(benchmark::State& state) {
  const auto kind = static_cast<ScenarioKind>(state.range(0));
  auto cfg = foresight::env::default_env_config(kind);
  cfg.observation = foresight::env::observation_preset(state.range(1) ? "paper" : "fast");
  foresight::env::MultiAgentEnv env(cfg);
  std::vector<MetaAction> idle(env.agent_count(), MetaAction::kIdle);
  uint64_t seed = 0;
  int64_t steps = 0, agent_steps = 0;
  for (auto _ : state) {
    if (env.episode_done()) {
      state.PauseTiming();
      env.reset(++seed);
      idle.assign(env.agent_count(), MetaAction::kIdle);
      state.ResumeTiming();
    }
    env.step(idle.data());
    ++steps;
    agent_steps += env.agent_count();
  }
  state.SetItemsProcessed(steps);
  state.counters["agent_obs_per_s"] = benchmark::Counter(static_cast<double>(agent_steps), benchmark::Counter::kIsRate);
  state.SetLabel(scenario_names()[state.range(0)] + (state.range(1) ? " paper" : " fast"));
}
BENCHMARK(BM_EnvStep)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}})->Unit(benchmark::kMicrosecond);

// Rendering alone: one VelocityMap of the highway's first AV.
static void BM_RenderVelocityMap(benchmark::State& state) {
  auto cfg = foresight::env::default_env_config(ScenarioKind::kHighway);
  cfg.observation = foresight::env::observation_preset(state.range(0) ? "paper" : "fast");
  Simulation sim(cfg.scenario);
  std::vector<int> avs;
  for (int k = 0; k < sim.av_count(); ++k) avs.push_back(sim.av_index(k));
  std::vector<unsigned char> visible;
  std::vector<float> vm(cfg.observation.frame_floats());
  for (auto _ : state) {
    foresight::env::perceived_vehicles(sim.road(), cfg.observation, avs[0], avs, &visible);
    foresight::env::render_velocity_map(sim.road(), cfg.observation, avs[0], visible, vm.data());
    benchmark::DoNotOptimize(vm.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(state.range(0) ? "paper" : "fast");
}
BENCHMARK(BM_RenderVelocityMap)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
