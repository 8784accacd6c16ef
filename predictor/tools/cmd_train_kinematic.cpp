// foresight-predict train-kinematic: trains one of the LSTM/AE kinematic baselines
// (sequence_predictors.hpp) on the per-vehicle 5 Hz tracks of recorded datasets.
#include "commands.hpp"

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

const char* kTrainKinematicHelp =
    "Trains METHOD on every vehicle's kinematic track (DIR/index.json kinematic_rate, 5 Hz by default)\n"
    "of the train splits of the DIRs, validating on their validation splits: windows of H observed\n"
    "samples and F predicted ones every S samples. --max-windows N keeps a random N of the train\n"
    "windows and of the validation windows (0: all). Prints per epoch the train and validation loss\n"
    "and the validation displacement errors; writes MODEL (torch archive) and MODEL.json.";

struct TrainKinematicArgs {
  std::string data, out;
  SequenceNetOptions net;
  SequenceTrainOptions train;
  int stride = 2;
  long long max_windows = 0;
};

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

int train_kinematic(const TrainKinematicArgs& a) {
  SequenceNetOptions net_options = a.net;
  const int stride = a.stride;
  const long long max_windows = a.max_windows;
  const SequenceTrainOptions& train_options = a.train;
  const std::vector<std::string> dirs = cli::split_list(a.data);
  if (dirs.empty()) throw cli::UsageError("--data needs at least one dataset directory");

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
    throw std::invalid_argument(a.data + ": no training windows (" + std::to_string(train_tracks.size()) +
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
  net.save(a.out);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("trained %s in %.1f s on %zu train / %zu validation windows; wrote %s and %s.json\n",
              net_options.method.c_str(), secs, train.size(), validation.size(), a.out.c_str(), a.out.c_str());
  return 0;
}

}  // namespace

CommandRun add_train_kinematic(CLI::App& app) {
  auto a = std::make_shared<TrainKinematicArgs>();
  auto* c = app.add_subcommand("train-kinematic", "train an LSTM or AE kinematic predictor on recorded tracks");
  c->footer(kTrainKinematicHelp);
  add_data_option(*c, a->data, true);
  c->add_option("--method", a->net.method, "network (lstm-direct|lstm-indirect|ae-direct|ae-indirect)")
      ->required()
      ->type_name("METHOD")
      ->check(cli::one_of({"lstm-direct", "lstm-indirect", "ae-direct", "ae-indirect"}));
  c->add_option("--out", a->out, "model file")->required()->type_name("MODEL");
  cli::add_integer(*c, "--epochs", a->train.epochs, 1, 1000000, "epochs");
  cli::add_integer(*c, "--history", a->net.history, 2, 1000, "observed samples per window H");
  cli::add_integer(*c, "--future", a->net.future, 1, 1000, "predicted samples per window F");
  cli::add_integer(*c, "--stride", a->stride, 1, 1000000, "samples between windows S");
  cli::add_integer(*c, "--seed", a->train.seed, 0, cli::kMaxSeed, "random seed");
  cli::add_integer(*c, "--max-windows", a->max_windows, 0, 1000000000, "windows kept per split, 0: all");
  cli::add_integer(*c, "--batch", a->train.batch, 1, 1000000, "batch size");
  cli::add_number(*c, "--lr", a->train.learning_rate, 0.000001, 1, "Adam learning rate");
  return [a] { return train_kinematic(*a); };
}

}  // namespace foresight::predictor
