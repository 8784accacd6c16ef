// foresight-predict train-kinematic: trains one of the LSTM/AE kinematic baselines
// (sequence_predictors.hpp) on the per-vehicle 5 Hz tracks of recorded datasets.
#include "commands.hpp"
#include "cli_options.hpp"

#include "foresight/common/random.hpp"
#include "foresight/predictor/baselines.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/sequence_predictors.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

namespace foresight::predictor {

namespace {

const char* kTrainKinematicUsage = R"(usage:
  foresight-predict train-kinematic --data DIR[,DIR...] --method METHOD --out MODEL [--epochs N]
                                    [--history H] [--future F] [--stride S] [--seed S]
                                    [--max-windows N] [--batch B] [--lr LR]
      Trains METHOD (lstm-direct | lstm-indirect | ae-direct | ae-indirect) on every vehicle's
      kinematic track (DIR/index.json kinematic_rate, 5 Hz by default) of the train splits of the
      DIRs, validating on their validation splits: windows of H observed samples (default 11) and
      F predicted ones (default 20) every S samples (default 2); N epochs (default 20), batch B
      (64), Adam lr LR (1e-3), seed S (0). --max-windows N keeps a random N of the train windows
      and of the validation windows (0: all). Prints per epoch the train and validation loss and
      the validation displacement errors; writes MODEL (torch archive) and MODEL.json.
)";

/// The track cut wherever an interval differs from dt by more than 1e-6 relative (a vehicle
/// that left and re-entered, or a recording hiccup): windows must be uniformly sampled.
void split_at_gaps(const Track& track, double dt, std::vector<Track>* out, int* gaps) {
  Track part;
  for (const KinematicState& s : track) {
    if (!part.empty() && std::abs((s.t - part.back().t) - dt) > kUniformTolerance * dt) {
      out->push_back(std::move(part));
      part.clear();
      ++*gaps;
    }
    part.push_back(s);
  }
  if (!part.empty()) out->push_back(std::move(part));
}

/// A random `max` of the windows (all if max is 0 or not fewer).
void keep_random(std::vector<TrackWindow>* w, long long max, RandomStream& rng) {
  if (max <= 0 || w->size() <= static_cast<size_t>(max)) return;
  for (size_t i = 0; i < static_cast<size_t>(max); ++i) {
    const size_t j = i + static_cast<size_t>(rng.integer(static_cast<int>(w->size() - i)));
    std::swap((*w)[i], (*w)[j]);
  }
  w->resize(static_cast<size_t>(max));
}

/// Mean displacement error of a baseline at the last window step [m].
double baseline_final_error(KinematicPredictor& p, const std::vector<TrackWindow>& windows, int future, double dt) {
  std::vector<Track> predicted;
  predicted.reserve(windows.size());
  for (const TrackWindow& w : windows) {
    std::vector<double> times;
    for (int k = 1; k <= future; ++k) times.push_back(w.history.back().t + k * dt);
    predicted.push_back(p.predict(w.history, times));
  }
  return displacement_errors(windows, predicted).final_error;
}

}  // namespace

int train_kinematic_main(int argc, char** argv) {
  for (int i = 2; i < argc; ++i) {
    if (std::string(argv[i]) == "--help") {
      std::cout << kTrainKinematicUsage;
      return 0;
    }
  }
  auto opt = cli::parse_options(argc, argv,
                                {"--data", "--method", "--out", "--epochs", "--history", "--future", "--stride",
                                 "--seed", "--max-windows", "--batch", "--lr"},
                                {"--data", "--method", "--out"});
  SequenceNetOptions net_options;
  net_options.method = opt["--method"];
  if (!is_sequence_method(net_options.method)) {
    throw std::invalid_argument("--method must be lstm-direct, lstm-indirect, ae-direct or ae-indirect, got '" +
                                net_options.method + "'");
  }
  net_options.history = static_cast<int>(cli::parse_int(opt, "--history", 11, 2, 1000));
  net_options.future = static_cast<int>(cli::parse_int(opt, "--future", 20, 1, 1000));
  const int stride = static_cast<int>(cli::parse_int(opt, "--stride", 2, 1, 1000000));
  const long long max_windows = cli::parse_int(opt, "--max-windows", 0, 0, 1LL << 40);
  SequenceTrainOptions train_options;
  train_options.epochs = static_cast<int>(cli::parse_int(opt, "--epochs", 20, 1, 1000000));
  train_options.batch = static_cast<int>(cli::parse_int(opt, "--batch", 64, 1, 1 << 20));
  train_options.learning_rate = cli::parse_double(opt, "--lr", 1e-3);
  train_options.seed = static_cast<uint64_t>(cli::parse_int(opt, "--seed", 0, 0, 1LL << 62));
  const std::vector<std::string> dirs = cli::split_list(opt["--data"]);
  if (dirs.empty()) throw std::invalid_argument("--data needs at least one dataset directory");

  const auto t0 = std::chrono::steady_clock::now();
  // One sampling interval for all datasets: a model is trained for one dt.
  const double rate = dataset_kinematic_rate(dirs.front());
  for (size_t i = 1; i < dirs.size(); ++i) {
    const double r = dataset_kinematic_rate(dirs[i]);
    if (std::abs(r - rate) > 1e-9 * rate) {
      char msg[64];
      std::snprintf(msg, sizeof msg, "%.9g Hz differs from ", r);
      std::string text = dirs[i] + ": kinematic_rate " + msg + dirs[0] + "'s ";
      std::snprintf(msg, sizeof msg, "%.9g Hz", rate);
      throw std::invalid_argument(text + msg + "; train on datasets recorded at one rate");
    }
  }
  net_options.dt = 1.0 / rate;
  std::vector<Track> train_tracks, val_tracks;
  int gaps = 0;
  for (const std::string& dir : dirs) {
    for (const VehicleTrack& v : load_kinematic_tracks(dir, "train"))
      split_at_gaps(v.track, net_options.dt, &train_tracks, &gaps);
    for (const VehicleTrack& v : load_kinematic_tracks(dir, "validation"))
      split_at_gaps(v.track, net_options.dt, &val_tracks, &gaps);
  }
  std::vector<TrackWindow> train = make_track_windows(train_tracks, net_options.history, net_options.future, stride);
  std::vector<TrackWindow> validation = make_track_windows(val_tracks, net_options.history, net_options.future, stride);
  if (train.empty()) {
    throw std::invalid_argument(opt["--data"] + ": no training windows (" + std::to_string(train_tracks.size()) +
                                " train tracks, none with history + future = " +
                                std::to_string(net_options.history + net_options.future) + " samples)");
  }
  RandomStream pick(train_options.seed, 7);
  keep_random(&train, max_windows, pick);
  keep_random(&validation, max_windows, pick);

  SequencePredictor net(net_options, train_options.seed);
  const double horizon = net_options.future * net_options.dt;
  std::printf(
      "%s: dt %.6g s, history %d, future %d (%.3g s), %lld parameters; %zu train / %zu validation windows "
      "from %zu / %zu tracks (%d cut at gaps)\n",
      net_options.method.c_str(), net_options.dt, net_options.history, net_options.future, horizon,
      static_cast<long long>(net.parameter_count()), train.size(), validation.size(), train_tracks.size(),
      val_tracks.size(), gaps);
  if (!validation.empty()) {
    ConstantSpeedPredictor cs;
    ConstantAccelerationPredictor ca;
    std::printf("validation baselines, displacement error at %.3g s: cs %.3f m, ca %.3f m\n", horizon,
                baseline_final_error(cs, validation, net_options.future, net_options.dt),
                baseline_final_error(ca, validation, net_options.future, net_options.dt));
  }
  std::fflush(stdout);
  net.train(train, validation, train_options, [&](const SequenceEpochRecord& r) {
    std::printf("epoch %d/%d: train loss %.6f  ", r.epoch, train_options.epochs, r.train_loss);
    if (validation.empty()) {
      std::printf("validation: no windows  %.1f s\n", r.seconds);
    } else {
      std::printf("validation loss %.6f, displacement error at %.3g s %.3f m (mean over steps %.3f m)  %.1f s\n",
                  r.validation_loss, horizon, r.validation_final_error, r.validation_mean_error, r.seconds);
    }
    std::fflush(stdout);
  });
  net.save(opt["--out"]);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("trained %s in %.1f s on %zu train / %zu validation windows; wrote %s and %s.json\n",
              net_options.method.c_str(), secs, train.size(), validation.size(), opt["--out"].c_str(),
              opt["--out"].c_str());
  return 0;
}

}  // namespace foresight::predictor
