// Learner costs: one double-DQN update (batch 64) at the fast and the paper shapes, replay
// sampling, and the actor's batch-1 Q-value latency. Run pinned to two cores, OpenBLAS on one
// thread (its own threads otherwise fight libtorch's OpenMP ones; docs/learner.md):
//   OMP_NUM_THREADS=2 OPENBLAS_NUM_THREADS=1 taskset -c 0,1 ./build/tests/learner/foresight_bench_learner
// items_per_second is samples/s; the "updates/s" counter is updates per second. Arg 0 = fast
// (4x3x32x128), 1 = paper (1x10x64x500, 2 iterations), 2 = fast raster with summed layers;
// BM_ReplaySample's second Arg is the re-balanced replay's crash_share in percent.
#include "foresight/common/random.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/predictor/hpn.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>

using namespace foresight;
using namespace foresight::learner;

namespace {

Batch random_batch(const nets::NetworkShape& shape, int size, uint64_t seed) {
  RandomStream rng(seed, 1);
  Batch b;
  b.shape = shape;
  b.size = size;
  b.states.resize(static_cast<size_t>(size * shape.stack_floats()));
  b.next_states.resize(b.states.size());
  for (float& x : b.states) x = static_cast<float>(rng.uniform());
  for (float& x : b.next_states) x = static_cast<float>(rng.uniform());
  for (int i = 0; i < size; ++i) {
    b.actions.push_back(rng.integer(shape.actions));
    b.rewards.push_back(static_cast<float>(rng.uniform(-1.0, 1.0)));
    b.dones.push_back(rng.uniform() < 0.1 ? 1.0f : 0.0f);
  }
  return b;
}

nets::NetworkShape shape_arg(int64_t which) {
  switch (which) {
    case 0: return nets::fast_network_shape();                   // 4 x 3 x 32 x 128
    case 1: return nets::paper_network_shape();                  // 1 x 10 x 64 x 500
    case 3: return nets::NetworkShape{4, 7, 32, 128, 5};         // VFN+P fast: 3 history + 4 predicted
    // with the kinematic input (learner.kinematic_input): K of 9 rows x 5 per frame
    case 4: return nets::NetworkShape{4, 3, 32, 128, 5, nets::Trunk::kConv3d, nets::Head::kQ, 3 * 45};
    case 5: return nets::NetworkShape{4, 7, 32, 128, 5, nets::Trunk::kConv3d, nets::Head::kQ, 7 * 45};
    default: return nets::NetworkShape{1, 3, 32, 128, 5};        // fast raster, layers summed
  }
}

/// The least contended repetition: on a shared 2-core machine the median is pulled up by other
/// processes; the minimum is the cost of the work itself.
double min_of(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }

const char* shape_label(int64_t which) {
  return which == 0   ? "fast 4x3x32x128"
         : which == 1 ? "paper 1x10x64x500"
         : which == 3 ? "vfn-p fast 4x7x32x128"
         : which == 4 ? "fast 4x3x32x128 + K 135"
         : which == 5 ? "vfn-p fast 4x7x32x128 + K 315"
                      : "fast-summed 1x3x32x128";
}

void BM_DqnUpdate(benchmark::State& state) {
  const nets::NetworkShape shape = shape_arg(state.range(0));
  DqnTrainer trainer(shape, DqnConfig{}, "cpu", 1);
  const Batch batch = random_batch(shape, 64, 2);
  trainer.update(batch);  // warm-up: allocator, Adam state
  for (auto _ : state) benchmark::DoNotOptimize(trainer.update(batch));
  state.SetItemsProcessed(state.iterations() * batch.size);
  state.counters["updates/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["parameters"] = static_cast<double>(trainer.parameter_count());
  state.SetLabel(shape_label(state.range(0)));
}
BENCHMARK(BM_DqnUpdate)->Arg(0)->Arg(2)->Arg(3)->Arg(4)->Arg(5)->Unit(benchmark::kMillisecond)->UseRealTime()->ComputeStatistics("min", min_of);
BENCHMARK(BM_DqnUpdate)->Arg(1)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime()->ComputeStatistics("min", min_of);

void BM_QValuesBatch1(benchmark::State& state) {
  const nets::NetworkShape shape = shape_arg(state.range(0));
  nets::QPolicy policy(shape, "cpu");
  const Batch batch = random_batch(shape, 1, 3);
  float q[5];
  for (auto _ : state) {
    policy.q_values(batch.states.data(), 1, q);
    benchmark::DoNotOptimize(q);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(shape_label(state.range(0)));
}
BENCHMARK(BM_QValuesBatch1)->Arg(0)->Unit(benchmark::kMicrosecond)->UseRealTime()->ComputeStatistics("min", min_of);

/// Arg 1: the re-balanced replay's crash_share in percent (0 = off). Every fourth episode of 18
/// steps ends in a crash, which marks its last 4 steps: 5.6 % of the buffer is crash-related.
void BM_ReplaySample(benchmark::State& state) {
  const nets::NetworkShape shape = shape_arg(state.range(0));
  ReplayConfig config{8000, 1.0};
  config.crash_share = static_cast<double>(state.range(1)) / 100.0;
  ReplayBuffer replay(shape, config);
  RandomStream rng(4);
  std::vector<float> frame(static_cast<size_t>(shape.frame_floats()));
  for (int e = 0; e < 8000 / 18; ++e)
    for (int t = 0; t < 18; ++t) {
      for (float& x : frame) x = static_cast<float>(rng.uniform());
      replay.push(static_cast<uint64_t>(e), t, frame.data(), rng.integer(5), 0.0f, t == 17, false, t == 17 && e % 4 == 0);
    }
  Batch batch;
  replay.sample(64, rng, &batch);  // warm-up: the batch's memory
  for (auto _ : state) benchmark::DoNotOptimize(replay.sample(64, rng, &batch));
  const ReplayStats s = replay.stats();
  state.SetItemsProcessed(state.iterations() * 64);
  state.counters["replay_MB"] = static_cast<double>(s.bytes) / 1e6;
  state.counters["crash_drawn"] = s.sampled ? static_cast<double>(s.crash_sampled) / static_cast<double>(s.sampled) : 0.0;
  state.SetLabel(shape_label(state.range(0)));
}
BENCHMARK(BM_ReplaySample)->Args({0, 0})->Args({0, 30})->Unit(benchmark::kMicrosecond)->UseRealTime()->ComputeStatistics("min", min_of);

}  // namespace

// VFN+P's HPN in the learner (fast preset: 4 x 32 x 128, K 9 x 5, window 3, latent 512, maps 8 =
// the fleet's default or 32 = the paper's widths): one Adam
// step on a batch of 32 pairs, and what recomputing the predicted frames at the learner would cost
// instead of carrying them in the transitions: the M = 4 chain for the 64 states and 64 next states
// of one VFN batch (batch:128), one batched HPN call per chain step.
predictor::HpnShape fast_hpn(int maps) {
  return predictor::HpnShape{/*channels*/ 4, /*height*/ 32, /*width*/ 128, /*k_rows*/ 9, /*window*/ 3, /*latent*/ 512, maps};
}

void BM_HpnTrainStep(benchmark::State& state) {
  predictor::HybridPredictiveNetwork net(fast_hpn(static_cast<int>(state.range(0))), 1e-3, 1);
  const auto& s = net.shape();
  const int b = 32;
  RandomStream rng(3, 1);
  std::vector<float> vm_in(static_cast<size_t>(b) * s.window * s.frame_floats()), k_in(static_cast<size_t>(b) * s.window * s.k_floats()),
      vm_out(static_cast<size_t>(b) * s.frame_floats()), k_out(static_cast<size_t>(b) * s.k_floats());
  for (auto* v : {&vm_in, &k_in, &vm_out, &k_out})
    for (float& x : *v) x = static_cast<float>(rng.uniform());
  const predictor::HpnBatch batch{b, vm_in.data(), k_in.data(), vm_out.data(), k_out.data()};
  net.train_step(batch);
  for (auto _ : state) benchmark::DoNotOptimize(net.train_step(batch));
  state.SetItemsProcessed(state.iterations() * b);
  state.counters["parameters"] = static_cast<double>(net.parameter_count());
}
BENCHMARK(BM_HpnTrainStep)->ArgName("maps")->Arg(8)->Arg(32)->Unit(benchmark::kMillisecond)->UseRealTime()->ComputeStatistics("min", min_of);

void BM_RecomputeChain(benchmark::State& state) {
  predictor::HybridPredictiveNetwork net(fast_hpn(static_cast<int>(state.range(1))), 1e-3, 1);
  const auto& s = net.shape();
  const int b = static_cast<int>(state.range(0));
  RandomStream rng(4, 1);
  std::vector<float> vm(static_cast<size_t>(b) * s.window * s.frame_floats()), k(static_cast<size_t>(b) * s.window * s.k_floats());
  for (auto* v : {&vm, &k})
    for (float& x : *v) x = static_cast<float>(rng.uniform());
  std::vector<predictor::ChainResult> out;
  for (auto _ : state) net.predict_chain_batch(vm.data(), k.data(), b, 4, nullptr, &out);
  state.SetItemsProcessed(state.iterations() * b);
}
BENCHMARK(BM_RecomputeChain)->ArgNames({"batch", "maps"})->Args({128, 8})->Args({128, 32})->Unit(benchmark::kMillisecond)->UseRealTime()->ComputeStatistics("min", min_of);

BENCHMARK_MAIN();
