// Benchmark of the HPN prediction chain (paper Algorithm 1) per AV per policy step on the fast
// observation preset: HPN 4 x 32 x 128 VMs, K 9 x 5, window W = 3, latent 512; chains of M = 1,
// 2, 4 steps (M = 4 is the paper's 4 s horizon at the 1 Hz policy rate) for one AV, without and
// with the GP correction of K, the latter including building the correction (GP-indirect online
// conditioning of the ego and the 8 row vehicles, k_correction_from_env); and one HPN call for
// the 6 AVs of a highway scene at once. Inputs are real environment frames. libtorch is pinned
// to one thread. Run (one line):
//   OMP_NUM_THREADS=1 taskset -c 1 ./build/tests/predictor/foresight_bench_hpn
//       --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "foresight/predictor/gp_predictor.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/k_correction.hpp"

#include <benchmark/benchmark.h>
#include <torch/utils.h>

#include <cstring>
#include <memory>

using namespace foresight;
using namespace foresight::predictor;

namespace {

/// A highway scene a few policy steps in (full kinematic histories) and its HPN.
struct Scene {
  std::unique_ptr<env::MultiAgentEnv> env;
  std::unique_ptr<HybridPredictiveNetwork> net;
  HpnShape shape;
  double interval = 1.0;  ///< chain step [s] = 1 / policy_frequency

  Scene() {
    env = std::make_unique<env::MultiAgentEnv>(env::default_env_config(sim::ScenarioKind::kHighway));
    env->reset(7);
    std::vector<sim::MetaAction> idle(static_cast<size_t>(env->agent_count()), sim::MetaAction::kIdle);
    for (int i = 0; i < 3; ++i) env->step(idle.data());
    const env::ObservationConfig& o = env->config().observation;
    shape.channels = o.channels();
    shape.height = o.height;
    shape.width = o.width;
    shape.k_rows = o.k_rows();
    shape.window = 3;
    net = std::make_unique<HybridPredictiveNetwork>(shape, 1e-3, 0);
    interval = 1.0 / env->config().scenario.policy_frequency;
  }

  /// Agent k's window of the last W frames, oldest first, appended to vm and k.
  void window(int agent, std::vector<float>* vm, std::vector<float>* k) const {
    for (int age = shape.window - 1; age >= 0; --age) {
      const float* v = env->vm_frame(agent, age);
      const float* kk = env->k_frame(agent, age);
      vm->insert(vm->end(), v, v + shape.frame_floats());
      k->insert(k->end(), kk, kk + shape.k_floats());
    }
  }
};

Scene& scene() {
  static Scene s;
  return s;
}

/// GP-indirect with fixed hyperparameters (online conditioning, no fit): the shared fit over the
/// five scenarios' recordings of deploy/predict-eval.sh (`foresight-predict fit-gp`, normalised
/// units; docs/predictor.md "Prediction comparison").
PredictorOptions online_options() {
  PredictorOptions o;
  GpHyperparameters v, psi;
  v.linear_variance = 1.671;
  v.signal_variance = 0.4385;
  v.length_scale = 0.3951;
  v.noise_variance = 6.661e-3;
  psi.linear_variance = 0.6042;
  psi.signal_variance = 0.2529;
  psi.length_scale = 0.303;
  psi.noise_variance = 1.681e-2;
  o.speed = v;
  o.heading = psi;
  return o;
}

// One AV's chain of M = range(0) steps; range(1) = 1 adds the GP correction (built each time).
void BM_Chain(benchmark::State& state) {
  Scene& s = scene();
  const int steps = static_cast<int>(state.range(0));
  const bool corrected = state.range(1) != 0;
  std::vector<float> vm, k;
  s.window(0, &vm, &k);
  GpIndirectPredictor gp(online_options());
  for (auto _ : state) {
    if (corrected) {
      const KCorrection c = k_correction_from_env(*s.env, 0, steps, s.interval, &gp);
      ChainResult r = s.net->predict_chain(vm.data(), k.data(), steps, &c);
      benchmark::DoNotOptimize(r.k.data());
    } else {
      ChainResult r = s.net->predict_chain(vm.data(), k.data(), steps);
      benchmark::DoNotOptimize(r.k.data());
    }
  }
}
BENCHMARK(BM_Chain)
    ->ArgNames({"steps", "corrected"})
    ->ArgsProduct({{1, 2, 4}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

// Building the correction alone (GP-indirect online for the ego and 8 row vehicles), M = range(0).
void BM_CorrectionOnly(benchmark::State& state) {
  Scene& s = scene();
  const int steps = static_cast<int>(state.range(0));
  GpIndirectPredictor gp(online_options());
  for (auto _ : state) {
    const KCorrection c = k_correction_from_env(*s.env, 0, steps, s.interval, &gp);
    benchmark::DoNotOptimize(c.k.data());
  }
}
BENCHMARK(BM_CorrectionOnly)->ArgName("steps")->Arg(1)->Arg(4)->Unit(benchmark::kMicrosecond);

// One HPN step for range(0) AVs in one call (6 = every AV of the highway scene).
void BM_PredictBatch(benchmark::State& state) {
  Scene& s = scene();
  const int batch = static_cast<int>(state.range(0));
  std::vector<float> vm, k;
  for (int b = 0; b < batch; ++b) s.window(b % s.env->agent_count(), &vm, &k);
  std::vector<float> vm_next(batch * s.shape.frame_floats()), k_next(batch * s.shape.k_floats());
  for (auto _ : state) {
    s.net->predict(vm.data(), k.data(), batch, vm_next.data(), k_next.data());
    benchmark::DoNotOptimize(vm_next.data());
  }
  // seconds per AV (shown in the time unit's base, s)
  state.counters["per_av"] = benchmark::Counter(static_cast<double>(state.iterations()) * batch,
                                                benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PredictBatch)->ArgName("batch")->Arg(1)->Arg(6)->Unit(benchmark::kMillisecond);

// BM_PredictBatch with VM head range(0) (0 sigmoid, the original HPN; 1 residual; 2
// residual-vehicles, the default) for range(1) AVs: the options' inference cost.
void BM_PredictHead(benchmark::State& state) {
  Scene& s = scene();
  const VmHead head = state.range(0) == 0 ? VmHead::kSigmoid
                                           : (state.range(0) == 1 ? VmHead::kResidual : VmHead::kResidualVehicles);
  HybridPredictiveNetwork net(s.shape, 1e-3, 0, HpnOptions{1.0, head});
  const int batch = static_cast<int>(state.range(1));
  std::vector<float> vm, k;
  for (int b = 0; b < batch; ++b) s.window(b % s.env->agent_count(), &vm, &k);
  std::vector<float> vm_next(batch * s.shape.frame_floats()), k_next(batch * s.shape.k_floats());
  for (auto _ : state) {
    net.predict(vm.data(), k.data(), batch, vm_next.data(), k_next.data());
    benchmark::DoNotOptimize(vm_next.data());
  }
}
BENCHMARK(BM_PredictHead)
    ->ArgNames({"head", "batch"})
    ->ArgsProduct({{0, 1, 2}, {1, 6}})
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  torch::set_num_threads(1);  // one intra-op thread: the figure is per core
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
