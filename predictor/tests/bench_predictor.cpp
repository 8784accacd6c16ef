// Benchmarks of the GP predictor: per-vehicle fit + predict (the paper's per-step GP work), online
// conditioning of a whole scene with fixed hyperparameters, and the offline multi-track LML +
// gradient with dense blocks vs CHOLMOD. Figures and commands are in docs/predictor.md.
#include "foresight/predictor/gp_fit.hpp"
#include "foresight/predictor/gp_predictor.hpp"

#include "track_builders.hpp"

#include "foresight/common/random.hpp"

#include <benchmark/benchmark.h>

using namespace foresight;
using namespace foresight::predictor;
using namespace foresight::predictor::testing;

namespace {

constexpr int kSamples = 20;      // observed samples per series
constexpr double kDt = 0.1;       // [s]
constexpr double kHorizon = 4.0;  // [s] -> 40 predicted steps

/// A lane change while accelerating, with measurement-like noise on v and psi.
Track vehicle_track(int i) {
  RandomStream rng(100 + static_cast<uint64_t>(i));
  Track t = lane_change_track(kSamples, kDt, 18.0 + 0.5 * i, 0.4 - 0.05 * (i % 8), 0.03 + 0.005 * (i % 5),
                              0.1 * (i % 7), 2.5);
  for (auto& s : t) {
    s.v += 0.02 * rng.normal();
    s.psi += 0.002 * rng.normal();
  }
  return t;
}

Series speed_series(const Track& t) {
  Series s;
  s.t.resize(kSamples);
  s.y.resize(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    s.t[i] = t[static_cast<size_t>(i)].t;
    s.y[i] = t[static_cast<size_t>(i)].v;
  }
  return s;
}

// GP-indirect for one vehicle: fit v and psi (restarts = range(0)), predict 40 steps, integrate.
void BM_GpIndirectFitPredict(benchmark::State& state) {
  PredictorOptions o;
  o.fit.restarts = static_cast<int>(state.range(0));
  GpIndirectPredictor p(o);
  const Track track = vehicle_track(3);
  const std::vector<double> times = horizon_times(track, kHorizon);
  int evaluations = 0;
  for (auto _ : state) {
    Track out = p.predict(track, times);
    benchmark::DoNotOptimize(out.data());
    evaluations = p.last_fits()[0].evaluations + p.last_fits()[1].evaluations;
  }
  state.counters["lml_evals"] = evaluations;
}
BENCHMARK(BM_GpIndirectFitPredict)->ArgName("restarts")->Arg(0)->Arg(2)->Unit(benchmark::kMicrosecond);

// One series (what the ~78 ms scikit-learn figure measures): fit + predict 40 points.
void BM_GpSeriesFitPredict(benchmark::State& state) {
  FitOptions o;
  o.restarts = static_cast<int>(state.range(0));
  const Series s = speed_series(vehicle_track(3));
  const Eigen::VectorXd ts = Eigen::VectorXd::LinSpaced(40, 2.0, 5.9);
  GaussianProcess gp;
  Eigen::VectorXd mean(40), var;
  for (auto _ : state) {
    gp.set_data(s.t, s.y);
    fit_series(gp, o);
    gp.predict(ts, mean, &var);
    benchmark::DoNotOptimize(mean.data());
  }
}
BENCHMARK(BM_GpSeriesFitPredict)->ArgName("restarts")->Arg(0)->Arg(2)->Unit(benchmark::kMicrosecond);

// One LML + gradient evaluation of a 20-sample series (the unit of work of every fit).
void BM_GpLmlGradient(benchmark::State& state) {
  const Series s = speed_series(vehicle_track(3));
  GaussianProcess gp;
  gp.set_data(s.t, s.y);
  const GpHyperparameters h{0.3, 1.2, 0.8, 0.01};
  LogParameters g;
  for (auto _ : state) benchmark::DoNotOptimize(gp.condition(h, &g));
}
BENCHMARK(BM_GpLmlGradient)->Unit(benchmark::kMicrosecond);

// Online: every vehicle of a scene conditioned on its last 20 samples with fixed (offline-fitted)
// hyperparameters and predicted 4 s ahead, per simulation step.
void BM_SceneOnlineConditioning(benchmark::State& state) {
  const int vehicles = static_cast<int>(state.range(0));
  PredictorOptions o;
  o.speed = GpHyperparameters{0.05, 0.4, 0.8, 0.01};
  o.heading = GpHyperparameters{0.01, 0.2, 1.2, 0.001};
  GpIndirectPredictor p(o);
  std::vector<Track> scene;
  for (int i = 0; i < vehicles; ++i) scene.push_back(vehicle_track(i));
  const std::vector<double> times = horizon_times(scene[0], kHorizon);
  for (auto _ : state) {
    for (const Track& t : scene) {
      Track out = p.predict(t, times);
      benchmark::DoNotOptimize(out.data());
    }
  }
  state.counters["vehicles/s"] = benchmark::Counter(static_cast<double>(vehicles) * static_cast<double>(state.iterations()),
                                                   benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SceneOnlineConditioning)->ArgName("vehicles")->Arg(20)->Unit(benchmark::kMicrosecond);

std::vector<Series> offline_tracks(int count) {
  std::vector<Series> out;
  for (int i = 0; i < count; ++i) out.push_back(speed_series(vehicle_track(i)));
  return out;
}

// Offline: summed LML + gradient over range(0) tracks of 20 samples, per optimiser iteration.
void BM_MultiTrackLmlGradient(benchmark::State& state, LmlBackend backend) {
  auto lml = make_multi_series_lml(offline_tracks(static_cast<int>(state.range(0))), backend);
  const GpHyperparameters h{0.3, 1.2, 0.8, 0.01};
  LogParameters g;
  for (auto _ : state) benchmark::DoNotOptimize(lml->evaluate(h, &g));
}
BENCHMARK_CAPTURE(BM_MultiTrackLmlGradient, dense, LmlBackend::kDenseBlocks)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MultiTrackLmlGradient, cholmod, LmlBackend::kCholmod)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);

// The same without the gradient: factorisation, solve and log-determinant only.
void BM_MultiTrackLml(benchmark::State& state, LmlBackend backend) {
  auto lml = make_multi_series_lml(offline_tracks(static_cast<int>(state.range(0))), backend);
  const GpHyperparameters h{0.3, 1.2, 0.8, 0.01};
  for (auto _ : state) benchmark::DoNotOptimize(lml->evaluate(h, nullptr));
}
BENCHMARK_CAPTURE(BM_MultiTrackLml, dense, LmlBackend::kDenseBlocks)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MultiTrackLml, cholmod, LmlBackend::kCholmod)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);

// The one-off set-up of each backend (normalisation; CHOLMOD's symbolic analysis).
void BM_MultiTrackSetup(benchmark::State& state, LmlBackend backend) {
  const std::vector<Series> tracks = offline_tracks(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(make_multi_series_lml(tracks, backend));
}
BENCHMARK_CAPTURE(BM_MultiTrackSetup, dense, LmlBackend::kDenseBlocks)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MultiTrackSetup, cholmod, LmlBackend::kCholmod)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMicrosecond);

// A whole offline fit (default FitOptions: one start) over 200 tracks with each backend.
void BM_MultiTrackFit(benchmark::State& state, LmlBackend backend) {
  auto lml = make_multi_series_lml(offline_tracks(static_cast<int>(state.range(0))), backend);
  int evaluations = 0;
  for (auto _ : state) evaluations = fit_shared(*lml).evaluations;
  state.counters["lml_evals"] = evaluations;
}
BENCHMARK_CAPTURE(BM_MultiTrackFit, dense, LmlBackend::kDenseBlocks)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MultiTrackFit, cholmod, LmlBackend::kCholmod)
    ->ArgName("tracks")->Arg(200)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
