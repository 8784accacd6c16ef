// The LSTM and AE kinematic predictors (direct and indirect) on synthetic constant-velocity and
// constant-turn tracks at 5 Hz: learning, frame invariance, save/load, argument errors, factory.
#include "foresight/predictor/sequence_predictors.hpp"

#include "foresight/common/random.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <unistd.h>

using namespace foresight;
using namespace foresight::predictor;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 0.2;  // 5 Hz, the environment's kinematic rate

/// Constant speed v along heading psi; v, psi, start drawn from `rng` (v in [5, 30] m/s, psi
/// anywhere, start within 500 m of the origin), n samples from t0.
Track random_cv_track(RandomStream& rng, int n) {
  const double v = rng.uniform(5.0, 30.0), psi = rng.uniform(-kPi, kPi);
  const double x0 = rng.uniform(-500.0, 500.0), y0 = rng.uniform(-500.0, 500.0), t0 = rng.uniform(0.0, 50.0);
  Track t;
  for (int i = 0; i < n; ++i) {
    const double tau = i * kDt;
    t.push_back({t0 + tau, x0 + v * tau * std::cos(psi), y0 + v * tau * std::sin(psi), v, psi});
  }
  return t;
}

/// Exact constant turn: speed v [m/s], yaw rate w [rad/s], heading from psi0 (not wrapped).
Track turn_track(int n, double v, double psi0, double w, double x0, double y0) {
  Track t;
  for (int i = 0; i < n; ++i) {
    const double tau = i * kDt, psi = psi0 + w * tau;
    t.push_back(
        {tau, x0 + v / w * (std::sin(psi) - std::sin(psi0)), y0 - v / w * (std::cos(psi) - std::cos(psi0)), v, psi});
  }
  return t;
}

/// The track rotated by `a` [rad] about the origin (positions and heading).
Track rotated(const Track& track, double a) {
  Track out = track;
  const double c = std::cos(a), s = std::sin(a);
  for (KinematicState& q : out) {
    const double x = q.x, y = q.y;
    q.x = c * x - s * y;
    q.y = s * x + c * y;
    q.psi += a;
  }
  return out;
}

std::vector<TrackWindow> cv_windows(int tracks, uint64_t seed) {
  RandomStream rng(seed, 1);
  std::vector<Track> t;
  for (int i = 0; i < tracks; ++i) t.push_back(random_cv_track(rng, 50));
  return make_track_windows(t, 11, 20, 4);  // 5 windows per track
}

std::vector<double> grid_times(const Track& track, int steps) {
  std::vector<double> times;
  for (int k = 1; k <= steps; ++k) times.push_back(track.back().t + k * kDt);
  return times;
}

double wrapped(double d) { return d - 2.0 * kPi * std::round(d / (2.0 * kPi)); }

std::string temp_path(const std::string& tag) {
  return (std::filesystem::temp_directory_path() / ("foresight_seq_" + tag + "_" + std::to_string(::getpid()) + ".pt"))
      .string();
}

struct Trained {
  std::unique_ptr<SequencePredictor> net;
  double untrained_final = 0, trained_final = 0, cs_like_final = 0, seconds = 0;
  std::vector<SequenceEpochRecord> records;
};

/// Each method trained once (shared by the tests): 300 constant-velocity windows, 40 epochs;
/// errors on 150 windows of other tracks.
Trained& trained(const std::string& method) {
  static std::map<std::string, Trained> cache;
  auto it = cache.find(method);
  if (it != cache.end()) return it->second;
  static const std::vector<TrackWindow> train = cv_windows(60, 1), test = cv_windows(30, 2);
  Trained r;
  SequenceNetOptions o;
  o.method = method;
  r.net = std::make_unique<SequencePredictor>(o, 7);
  const auto t0 = std::chrono::steady_clock::now();
  r.net->fit_normalization(train);
  r.untrained_final = displacement_errors(test, r.net->predict_windows(test)).final_error;
  SequenceTrainOptions to;
  to.epochs = 40;
  to.seed = 3;
  r.records = r.net->train(train, test, to);
  r.trained_final = displacement_errors(test, r.net->predict_windows(test)).final_error;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return cache.emplace(method, std::move(r)).first->second;
}

const std::vector<std::string> kMethods{"lstm-direct", "lstm-indirect", "ae-direct", "ae-indirect"};

}  // namespace

TEST(SequencePredictors, EachMethodLearnsConstantVelocityMotion) {
  for (const std::string& m : kMethods) {
    const Trained& t = trained(m);
    // Vehicles at 5-30 m/s travel 20-120 m in 4 s; a net that has not learnt the speed from the
    // displacements is off by metres to tens of metres.
    std::printf("%-14s untrained FDE %.2f m -> trained %.3f m (40 epochs, 300 windows, %.2f s)\n", m.c_str(),
                t.untrained_final, t.trained_final, t.seconds);
    EXPECT_LT(t.trained_final, 1.5) << m;
    EXPECT_LT(t.trained_final, 0.1 * t.untrained_final) << m;
    EXPECT_LT(t.records.back().train_loss, 0.1 * t.records.front().train_loss) << m;
    // The per-epoch validation record is the same number as the batched prediction gives.
    EXPECT_NEAR(t.records.back().validation_final_error, t.trained_final, 1e-6) << m;
    EXPECT_LE(t.records.back().validation_mean_error, t.records.back().validation_final_error) << m;
    EXPECT_TRUE(std::isfinite(t.records.back().validation_loss)) << m;
    EXPECT_NEAR(t.net->options().dt, kDt, 1e-12) << m << ": dt from the data";
  }
}

TEST(SequencePredictors, RotatedTrackGivesTheRotatedPrediction) {
  // A constant turn whose heading crosses +-pi during the history (unwrapping) and its copy
  // rotated by 90 degrees: the relative frame makes the two predictions rotations of each other.
  Track track = turn_track(15, 14.0, 2.9, 0.15, 300.0, -40.0);
  for (KinematicState& s : track) s.psi = std::atan2(std::sin(s.psi), std::cos(s.psi));  // jumps from +pi to -pi
  const Track turned = rotated(track, kPi / 2);  // headings 4.47 .. 4.83 rad, no jump
  for (const std::string& m : kMethods) {
    SequencePredictor& net = *trained(m).net;
    const Track p = net.predict(track, grid_times(track, 20));
    const Track q = net.predict(turned, grid_times(turned, 20));
    const Track pr = rotated(p, kPi / 2);
    ASSERT_EQ(q.size(), 20u);
    for (size_t k = 0; k < q.size(); ++k) {
      EXPECT_NEAR(q[k].x, pr[k].x, 2e-3) << m << " step " << k;
      EXPECT_NEAR(q[k].y, pr[k].y, 2e-3) << m << " step " << k;
      EXPECT_NEAR(q[k].v, pr[k].v, 1e-3) << m << " step " << k;
      EXPECT_NEAR(wrapped(q[k].psi - pr[k].psi), 0.0, 1e-4) << m << " step " << k;
    }
  }
}

TEST(SequencePredictors, SingleAndBatchedPredictionsAgree) {
  const std::vector<TrackWindow> w = cv_windows(3, 9);
  for (const std::string& m : kMethods) {
    SequencePredictor& net = *trained(m).net;
    const std::vector<Track> batch = net.predict_windows(w);
    ASSERT_EQ(batch.size(), w.size());
    for (size_t i = 0; i < w.size(); ++i) {
      const Track one = net.predict(w[i].history, grid_times(w[i].history, 20));
      ASSERT_EQ(one.size(), batch[i].size());
      for (size_t k = 0; k < one.size(); ++k) {
        EXPECT_NEAR(one[k].x, batch[i][k].x, 1e-4) << m;  // float32 GEMMs of other batch sizes round differently
        EXPECT_NEAR(one[k].y, batch[i][k].y, 1e-4) << m;
        EXPECT_NEAR(one[k].t, batch[i][k].t, 1e-9) << m;
      }
    }
  }
}

TEST(SequencePredictors, InterpolatesBetweenGridPoints) {
  RandomStream rng(4, 1);
  const Track track = random_cv_track(rng, 12);
  SequencePredictor& net = *trained("lstm-indirect").net;
  const Track grid = net.predict(track, grid_times(track, 20));
  const double tl = track.back().t;
  const Track p = net.predict(track, {tl + 0.1, tl + 0.2, tl + 0.25, tl + 3.9, tl + 4.0});
  ASSERT_EQ(p.size(), 5u);
  const KinematicState& last = track.back();
  // Half way between the last observation and grid point 1.
  EXPECT_NEAR(p[0].x, 0.5 * (last.x + grid[0].x), 1e-9);
  EXPECT_NEAR(p[0].y, 0.5 * (last.y + grid[0].y), 1e-9);
  EXPECT_NEAR(p[0].v, 0.5 * (last.v + grid[0].v), 1e-9);
  // On the grid: the grid state.
  EXPECT_NEAR(p[1].x, grid[0].x, 1e-9);
  EXPECT_NEAR(p[1].psi, grid[0].psi, 1e-12);
  // A quarter of the way from grid point 1 to 2.
  EXPECT_NEAR(p[2].x, 0.75 * grid[0].x + 0.25 * grid[1].x, 1e-9);
  EXPECT_NEAR(p[2].y, 0.75 * grid[0].y + 0.25 * grid[1].y, 1e-9);
  EXPECT_NEAR(p[3].x, 0.5 * (grid[18].x + grid[19].x), 1e-9);
  EXPECT_NEAR(p[4].x, grid[19].x, 1e-9);
  EXPECT_NEAR(p[4].y, grid[19].y, 1e-9);
  EXPECT_DOUBLE_EQ(p[4].t, tl + 4.0);
}

TEST(SequenceErrors, PredictRejectsWrongIntervalShortTrackAndTimesBeyondTheHorizon) {
  SequencePredictor& net = *trained("ae-direct").net;
  RandomStream rng(5, 1);
  const Track track = random_cv_track(rng, 12);
  // Wrong sampling interval: 10 Hz.
  Track fast = track;
  for (size_t i = 0; i < fast.size(); ++i) fast[i].t = 0.1 * static_cast<double>(i);
  try {
    net.predict(fast, {fast.back().t + 0.2});
    ADD_FAILURE() << "no throw for a 0.1 s track";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("0.1 s"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0.2 s"), std::string::npos) << msg;
  }
  // Too few samples: 10 < history 11.
  const Track short_track(track.end() - 10, track.end());
  try {
    net.predict(short_track, {short_track.back().t + 0.2});
    ADD_FAILURE() << "no throw for 10 samples";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("history = 11"), std::string::npos) << e.what();
  }
  // Beyond t_L + 20 * 0.2 s.
  try {
    net.predict(track, {track.back().t + 1.0, track.back().t + 4.2});
    ADD_FAILURE() << "no throw beyond the horizon";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("horizon of 4 s"), std::string::npos) << e.what();
  }
  EXPECT_THROW(net.predict(track, {track.back().t}), std::invalid_argument);  // not after the last sample
  // A longer track uses its last 11 samples.
  RandomStream rng2(5, 1);
  const Track longer = random_cv_track(rng2, 30);
  EXPECT_NO_THROW(net.predict(longer, {longer.back().t + 4.0}));
  EXPECT_NEAR(net.horizon(), 4.0, 1e-12);
}

TEST(SequenceErrors, UntrainedModelAndBadTrainingData) {
  SequenceNetOptions o;
  o.method = "lstm-direct";
  SequencePredictor net(o);
  EXPECT_FALSE(net.ready());
  RandomStream rng(6, 1);
  const Track track = random_cv_track(rng, 12);
  EXPECT_THROW(net.predict(track, {track.back().t + 0.2}), std::logic_error);
  EXPECT_THROW(net.save(temp_path("untrained")), std::logic_error);
  // Windows at a second interval after the first one set dt = 0.2 s.
  std::vector<TrackWindow> w = cv_windows(2, 3);
  for (KinematicState& s : w.back().future) s.t = w.back().history.back().t + 2.0 * (s.t - w.back().history.back().t);
  EXPECT_THROW(net.fit_normalization(w), std::invalid_argument);
  EXPECT_THROW(net.train({}, {}), std::invalid_argument);
  o.method = "gru-direct";
  EXPECT_THROW(SequencePredictor{o}, std::invalid_argument);
  o.method = "lstm-indirect";
  o.speed_input = true;
  EXPECT_THROW(SequencePredictor{o}, std::invalid_argument);
  o.method = "ae-direct";
  o.history = 1;
  EXPECT_THROW(SequencePredictor{o}, std::invalid_argument);
}

TEST(SequenceErrors, DirectWithSpeedInputTrains) {
  SequenceNetOptions o;
  o.method = "ae-direct";
  o.speed_input = true;
  SequencePredictor net(o, 2);
  const std::vector<TrackWindow> w = cv_windows(20, 8);
  SequenceTrainOptions to;
  to.epochs = 3;
  int calls = 0;
  const auto records = net.train(w, {}, to, [&](const SequenceEpochRecord& r) { EXPECT_EQ(r.epoch, ++calls); });
  EXPECT_EQ(calls, 3);
  EXPECT_TRUE(std::isnan(records.back().validation_loss));  // no validation windows
  EXPECT_EQ(net.predict_windows(w).size(), w.size());
}

TEST(SequenceSaveLoad, RoundTripGivesIdenticalPredictions) {
  const Track track = turn_track(14, 20.0, 0.4, -0.05, 10.0, 5.0);
  const std::vector<double> times = grid_times(track, 20);
  for (const std::string& m : {std::string("lstm-direct"), std::string("ae-indirect")}) {
    SequencePredictor& net = *trained(m).net;
    const std::string path = temp_path(m);
    net.save(path);
    ASSERT_TRUE(std::filesystem::exists(path + ".json"));
    const auto loaded = SequencePredictor::load(path);
    EXPECT_STREQ(loaded->name(), m.c_str());
    EXPECT_EQ(loaded->options().history, 11);
    EXPECT_EQ(loaded->options().future, 20);
    EXPECT_EQ(loaded->options().dt, net.options().dt);
    const Track a = net.predict(track, times), b = loaded->predict(track, times);
    ASSERT_EQ(a.size(), b.size());
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].x, b[k].x) << m;
      EXPECT_EQ(a[k].y, b[k].y) << m;
      EXPECT_EQ(a[k].v, b[k].v) << m;
      EXPECT_EQ(a[k].psi, b[k].psi) << m;
    }
    std::filesystem::remove(path);
    std::filesystem::remove(path + ".json");
  }
}

TEST(SequenceSaveLoad, BadFilesThrowNamingTheFile) {
  auto expect_named = [](const std::string& path, const std::string& needle) {
    try {
      SequencePredictor::load(path);
      ADD_FAILURE() << "no throw for " << path;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string missing = temp_path("missing");
  expect_named(missing, missing);

  // A foreign JSON (the HPN's format).
  const std::string foreign = temp_path("foreign");
  std::ofstream(foreign + ".json") << R"({"format": "foresight-hpn", "version": 1})";
  expect_named(foreign, foreign + ".json");

  // Valid metadata, corrupt weights.
  const std::string corrupt = temp_path("corrupt");
  trained("ae-direct").net->save(corrupt);
  std::ofstream(corrupt, std::ios::trunc) << "not a torch archive";
  expect_named(corrupt, corrupt);

  // Metadata whose sizes do not match the weights (AE input width depends on history).
  const std::string mismatch = temp_path("mismatch");
  trained("ae-direct").net->save(mismatch);
  std::filesystem::copy_file(mismatch, mismatch + ".w", std::filesystem::copy_options::overwrite_existing);
  {
    std::ifstream in(mismatch + ".json");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t pos = text.find("\"history\": 11");
    ASSERT_NE(pos, std::string::npos) << text;
    text.replace(pos, 13, "\"history\": 12");
    std::ofstream(mismatch + ".json", std::ios::trunc) << text;
  }
  expect_named(mismatch, mismatch);

  for (const std::string& p : {foreign, corrupt, mismatch}) {
    std::filesystem::remove(p);
    std::filesystem::remove(p + ".json");
  }
  std::filesystem::remove(mismatch + ".w");
}

TEST(SequenceFactory, MakesAllEightMethods) {
  const Track track = turn_track(14, 20.0, 0.4, -0.05, 10.0, 5.0);
  const std::vector<double> times = grid_times(track, 20);
  ASSERT_EQ(kinematic_method_names().size(), 8u);
  for (const std::string& m : kinematic_method_names()) {
    std::string path;
    if (is_sequence_method(m)) {
      path = temp_path("factory_" + m);
      trained(m).net->save(path);
    }
    const auto p = make_any_kinematic_predictor(m, PredictorOptions{}, path);
    ASSERT_TRUE(p) << m;
    EXPECT_STREQ(p->name(), m.c_str());
    const Track out = p->predict(track, times);
    EXPECT_EQ(out.size(), times.size()) << m;
    if (!path.empty()) {
      std::filesystem::remove(path);
      std::filesystem::remove(path + ".json");
    }
  }
}

TEST(SequenceFactory, NetsNeedAModelOfTheirMethod) {
  try {
    make_any_kinematic_predictor("lstm-indirect", PredictorOptions{}, "");
    ADD_FAILURE() << "no throw without a model";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("--model"), std::string::npos) << msg;
    EXPECT_NE(msg.find("train-kinematic"), std::string::npos) << msg;
  }
  const std::string path = temp_path("factory_wrong");
  trained("ae-direct").net->save(path);
  EXPECT_THROW(make_any_kinematic_predictor("lstm-direct", PredictorOptions{}, path), std::invalid_argument);
  EXPECT_NO_THROW(make_any_kinematic_predictor("ae-direct", PredictorOptions{}, path));
  EXPECT_THROW(make_any_kinematic_predictor("kalman", PredictorOptions{}, path), std::invalid_argument);
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".json");
}
