// foresight-predict fit-gp: the offline half of the GP predictors' online mode. One shared
// hyperparameter set per series kind (speed, heading for GP-indirect; x, y for GP-direct) fitted
// by maximising the summed LML of many windows of the datasets' train-split tracks
// (MultiSeriesLml + fit_shared; each window normalised and time-centred on its own, as a
// per-vehicle fit would see it). Writes a predictor config {"history": H, "fixed": {...}} that
// `kinematics --config` and `eval --config` read, so that a prediction is one conditioning per
// series with no optimisation.
#include "foresight/common/atomic_file.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/gp_fit.hpp"
#include "foresight/predictor/gp_predictor.hpp"

#include "commands.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

namespace {

nlohmann::json to_json(const GpHyperparameters& h) {
  return {{"linear_variance", h.linear_variance},
          {"signal_variance", h.signal_variance},
          {"length_scale", h.length_scale},
          {"noise_variance", h.noise_variance}};
}

struct FitGpArgs {
  std::string data, out, backend = "dense", vehicles;
  int history = 11, stride = 5, restarts = 4;
  long long max_windows = 2000;
};

int fit_gp(const FitGpArgs& args) {
  const std::vector<std::string> dirs = cli::split_list(args.data);
  if (dirs.empty()) throw cli::UsageError("--data needs at least one dataset directory");
  const int history = args.history;
  const int stride = args.stride;
  const long long max_windows = args.max_windows;
  FitOptions fit;
  fit.restarts = args.restarts;
  const LmlBackend backend = args.backend == "dense" ? LmlBackend::kDenseBlocks : LmlBackend::kCholmod;
  const std::string& vehicles = args.vehicles;

  // Windows of `history` samples every `stride` samples, spread over all datasets' tracks.
  std::vector<Series> kinds[4];  // speed, heading, x, y
  long long windows = 0;
  for (const std::string& dir : dirs) {
    for (const VehicleTrack& v : load_kinematic_tracks(dir, "train")) {
      if (!vehicle_selected(vehicles, v.is_av)) continue;
      const Track& tr = v.track;
      for (size_t s = 0; s + static_cast<size_t>(history) <= tr.size(); s += static_cast<size_t>(stride)) {
        Series a[4];
        for (Series& x : a) {
          x.t.resize(history);
          x.y.resize(history);
        }
        for (int i = 0; i < history; ++i) {
          const KinematicState& k = tr[s + static_cast<size_t>(i)];
          // times from the window's first sample: the origin the online GP conditions with
          for (Series& x : a) x.t[i] = k.t - tr[s].t;
          a[0].y[i] = k.v;
          a[1].y[i] = k.psi;
          a[2].y[i] = k.x;
          a[3].y[i] = k.y;
        }
        unwrap_angles(a[1].y);  // as GP-indirect sees its heading series
        for (int j = 0; j < 4; ++j) kinds[j].push_back(std::move(a[j]));
        ++windows;
      }
    }
  }
  if (windows == 0) {
    throw std::invalid_argument(args.data + ": no train windows of " + std::to_string(history) +
                                " samples (record more episodes, or a smaller --history)");
  }
  // Keep an evenly spread subset: the fit's cost is linear in the windows.
  if (windows > max_windows) {
    for (std::vector<Series>& k : kinds) {
      std::vector<Series> kept;
      kept.reserve(static_cast<size_t>(max_windows));
      for (long long i = 0; i < max_windows; ++i) kept.push_back(std::move(k[static_cast<size_t>(i * windows / max_windows)]));
      k = std::move(kept);
    }
  }
  std::printf("fit-gp: %zu windows of %d samples (%lld available, %s vehicles), %s backend, %d starts per kind\n",
              kinds[0].size(), history, windows, vehicles.c_str(), backend_name(backend), fit.restarts + 1);
  const char* names[4] = {"speed", "heading", "x", "y"};
  nlohmann::json fixed;
  for (int j = 0; j < 4; ++j) {
    const auto t0 = std::chrono::steady_clock::now();
    auto lml = make_multi_series_lml(kinds[j], backend);
    const FitResult r = fit_shared(*lml, fit);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const GpHyperparameters& h = r.hyperparameters;
    std::printf("  %-7s sigma_l^2 %.4g  sigma_f^2 %.4g  l %.4g s  sigma_n^2 %.4g  (LML %.1f nats, %d evaluations, %.1f s)\n",
                names[j], h.linear_variance, h.signal_variance, h.length_scale, h.noise_variance,
                r.log_marginal_likelihood, r.evaluations, secs);
    std::fflush(stdout);
    fixed[names[j]] = to_json(h);
  }
  // The fixed hyperparameters hold for this time origin only (the linear kernel sees t): say so.
  const nlohmann::json out = {{"gp", {{"time_origin", "first"}}}, {"history", history}, {"fixed", fixed}};
  write_text_atomic(args.out, out.dump(1) + "\n");
  std::printf("wrote %s (use as --config of kinematics or eval)\n", args.out.c_str());
  return 0;
}

}  // namespace

CommandRun add_fit_gp(CLI::App& app) {
  auto a = std::make_shared<FitGpArgs>();
  auto* c = app.add_subcommand("fit-gp", "fit shared GP hyperparameters for the online GP predictors");
  c->footer(
      "Fits one shared GP hyperparameter set per series (speed, heading, x, y) over windows of H samples\n"
      "of the train splits' tracks (at most N, evenly spread; R + 1 starts) and writes\n"
      "{\"history\": H, \"fixed\": {...}}: the --config of kinematics and eval for online conditioning (no\n"
      "per-vehicle fit).");
  add_data_option(*c, a->data, true);
  c->add_option("--out", a->out, "predictor config")->required()->type_name("GP.json");
  cli::add_integer(*c, "--history", a->history, 3, 10000, "samples per window H");
  cli::add_integer(*c, "--stride", a->stride, 1, 10000, "samples between windows");
  cli::add_integer(*c, "--max-windows", a->max_windows, 1, 1000000000, "windows fitted at most N");
  cli::add_integer(*c, "--restarts", a->restarts, 0, 100, "extra random starts R");
  cli::add_choice(*c, "--backend", a->backend, {"dense", "cholmod"}, "LML solver");
  add_vehicles_option(*c, a->vehicles);
  return [a] { return fit_gp(*a); };
}

}  // namespace foresight::predictor
