// Simulator throughput. BM_DenseScene steps the 51-vehicle, 4-lane scene recorded from highway-env
// (tests/data/highway_env_extra/d1_dense_51veh.json) and reports vehicle-steps per second
// (items_per_second); BM_Scenario runs whole policy steps of each scenario with idle AVs.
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

BENCHMARK_MAIN();
