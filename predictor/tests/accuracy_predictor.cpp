// Accuracy report of the kinematic predictors on highway-env recordings: position error at 1-4 s
// per method, the per-vehicle fit against a thorough (30-start, tight-tolerance) reference fit of
// the same series, and GP-indirect with one hyperparameter set fitted offline (online mode).
// Usage: foresight_predictor_accuracy [--quick] [--restarts N] SCENE.json...
// (numbers in docs/predictor.md; --restarts sets the per-vehicle fits' restarts, default 2).
#include "foresight/predictor/gp_fit.hpp"
#include "foresight/predictor/gp_predictor.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"

#include "track_builders.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

using namespace foresight::predictor;
using namespace foresight::predictor::testing;

namespace {

constexpr int kStride = 2;    // frames of 1/15 s per sample: dt = 0.133 s
constexpr int kHistory = 20;  // samples in the observed window (2.5 s)
constexpr int kHorizon = 30;  // predicted samples (4 s)
constexpr int kShift = 5;     // samples between window starts

struct Window {
  Track observed, future;
};

std::vector<Window> windows_of(const std::vector<Track>& tracks, int max_windows) {
  std::vector<Window> out;
  for (const Track& t : tracks) {
    for (size_t s = 0; s + kHistory + kHorizon <= t.size(); s += kShift) {
      out.push_back({Track(t.begin() + static_cast<long>(s), t.begin() + static_cast<long>(s + kHistory)),
                     Track(t.begin() + static_cast<long>(s + kHistory),
                           t.begin() + static_cast<long>(s + kHistory + kHorizon))});
      if (max_windows > 0 && static_cast<int>(out.size()) >= max_windows) return out;
    }
  }
  return out;
}

Series series_of(const Track& t, bool heading) {
  Series s;
  s.t.resize(static_cast<Eigen::Index>(t.size()));
  s.y.resize(s.t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    s.t[static_cast<Eigen::Index>(i)] = t[i].t;
    s.y[static_cast<Eigen::Index>(i)] = heading ? t[i].psi : t[i].v;
  }
  return s;
}

struct ErrorStats {
  double sum[4] = {0, 0, 0, 0};
  int count = 0;
  bool finite = true;
  void add(const Track& p, const Track& truth) {
    const int steps[4] = {7, 15, 22, 29};  // 1.07, 2.13, 3.07, 4.0 s
    for (int k = 0; k < 4; ++k) {
      const auto& a = p[static_cast<size_t>(steps[k])];
      const auto& b = truth[static_cast<size_t>(steps[k])];
      const double e = std::hypot(a.x - b.x, a.y - b.y);
      finite &= std::isfinite(e);
      sum[k] += e;
    }
    ++count;
  }
};

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  int restarts = FitOptions().restarts;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      quick = true;
    } else if (a == "--restarts" && i + 1 < argc) {
      restarts = std::atoi(argv[++i]);
    } else {
      scenes.push_back(a);
    }
  }
  PredictorOptions per_vehicle;
  per_vehicle.fit.restarts = restarts;
  if (scenes.empty()) {
    std::fprintf(stderr, "usage: foresight_predictor_accuracy [--quick] SCENE.json...\n");
    return 1;
  }
  const int max_windows = quick ? 6 : 0;

  // Offline: one shared hyperparameter set per series kind over the first scene's windows.
  const std::vector<Window> train = windows_of(highway_env_tracks(scenes[0], kStride), quick ? 20 : 0);
  std::vector<Series> speeds, headings;
  for (const Window& w : train) {
    speeds.push_back(series_of(w.observed, false));
    headings.push_back(series_of(w.observed, true));
  }
  FitOptions shared_fit;
  shared_fit.restarts = 4;
  auto t0 = std::chrono::steady_clock::now();
  auto speed_lml = make_multi_series_lml(speeds, LmlBackend::kDenseBlocks);
  auto heading_lml = make_multi_series_lml(headings, LmlBackend::kDenseBlocks);
  const FitResult speed_fit = fit_shared(*speed_lml, shared_fit);
  const FitResult heading_fit = fit_shared(*heading_lml, shared_fit);
  const double shared_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto print_h = [](const char* what, const FitResult& f) {
    std::printf("  %s: sigma_l^2 %.4g, sigma_f^2 %.4g, l %.4g s, sigma_n^2 %.4g (LML %.2f, %d evaluations)\n", what,
                f.hyperparameters.linear_variance, f.hyperparameters.signal_variance, f.hyperparameters.length_scale,
                f.hyperparameters.noise_variance, f.log_marginal_likelihood, f.evaluations);
  };
  std::printf("offline shared fit over %zu windows of %s (dense blocks, %.2f s):\n", train.size(), scenes[0].c_str(),
              shared_s);
  print_h("speed", speed_fit);
  print_h("heading", heading_fit);

  PredictorOptions online_options = per_vehicle;
  online_options.speed = speed_fit.hyperparameters;
  online_options.heading = heading_fit.hyperparameters;
  const std::vector<std::string> methods{"cs", "ca", "gp-direct", "gp-indirect", "gp-indirect-online"};
  bool ok = true;
  for (const std::string& scene : scenes) {
    const std::vector<Window> windows = windows_of(highway_env_tracks(scene, kStride), max_windows);
    std::printf("\n%s: %zu windows (%d samples observed, %d predicted, dt %.4f s)\n", scene.c_str(), windows.size(),
                kHistory, kHorizon, kStride / 15.0);
    std::printf("  %-20s %8s %8s %8s %8s   [mean PE, m]\n", "method", "1.07 s", "2.13 s", "3.07 s", "4.0 s");
    for (const std::string& m : methods) {
      auto p = m == "gp-indirect-online" ? make_kinematic_predictor("gp-indirect", online_options)
                                         : make_kinematic_predictor(m, per_vehicle);
      ErrorStats e;
      const auto start = std::chrono::steady_clock::now();
      for (const Window& w : windows) {
        std::vector<double> times;
        for (const auto& s : w.future) times.push_back(s.t);
        e.add(p->predict(w.observed, times), w.future);
      }
      const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() /
                        static_cast<double>(windows.size());
      std::printf("  %-20s %8.3f %8.3f %8.3f %8.3f   (%.1f us per vehicle)\n", m.c_str(), e.sum[0] / e.count,
                  e.sum[1] / e.count, e.sum[2] / e.count, e.sum[3] / e.count, us);
      ok &= e.finite;
    }

    // Per-vehicle fit (defaults) against a thorough reference fit of the same series.
    double worst_gap = 0.0, sum_gap = 0.0, worst_dx = 0.0;
    int within = 0, fits = 0;
    FitOptions reference;
    reference.restarts = 29;
    reference.lbfgs.gradient_tolerance = 1e-9;
    reference.lbfgs.function_tolerance = 0.0;
    reference.lbfgs.max_iterations = 2000;
    PredictorOptions reference_options;
    reference_options.fit = reference;
    GpIndirectPredictor fast(per_vehicle), slow(reference_options);
    for (const Window& w : windows) {
      std::vector<double> times;
      for (const auto& s : w.future) times.push_back(s.t);
      const Track a = fast.predict(w.observed, times);
      const Track b = slow.predict(w.observed, times);
      for (int k = 0; k < 2; ++k) {
        const double gap = slow.last_fits()[static_cast<size_t>(k)].log_marginal_likelihood -
                           fast.last_fits()[static_cast<size_t>(k)].log_marginal_likelihood;
        worst_gap = std::max(worst_gap, gap);
        sum_gap += gap;
        within += gap <= 1e-3 ? 1 : 0;
        ++fits;
      }
      worst_dx = std::max(worst_dx, std::hypot(a.back().x - b.back().x, a.back().y - b.back().y));
    }
    std::printf("  gp-indirect fit (%d restarts) vs 30-start reference: LML gap mean %.2e, max %.2e nats; %d/%d series "
                "within 1e-3; max position difference at 4 s %.3g m\n",
                restarts, sum_gap / fits, worst_gap, within, fits, worst_dx);
  }
  return ok ? 0 : 1;
}
