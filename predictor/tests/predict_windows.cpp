// In-process counterpart of `foresight-predict kinematics` for many windows at once, for
// tests/bench/gp_sklearn_compare.py: reads each TRACK.csv, predicts HORIZON seconds with METHOD
// (GP defaults, or --config as the CLI reads it), writes TRACK.METHOD.pred.csv next to it and prints
// the mean wall time of predict() per track [us] (one thread; file I/O not timed).
// Usage: foresight_predictor_windows --method M --horizon S [--config FILE.json] TRACK.csv...
#include "foresight/common/config.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

using namespace foresight::predictor;

int main(int argc, char** argv) {
  std::string method = "gp-indirect", config;
  double horizon = 0.0;
  std::vector<std::string> tracks;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--method" && i + 1 < argc) {
      method = argv[++i];
    } else if (a == "--horizon" && i + 1 < argc) {
      horizon = std::atof(argv[++i]);
    } else if (a == "--config" && i + 1 < argc) {
      config = argv[++i];
    } else {
      tracks.push_back(a);
    }
  }
  if (tracks.empty() || !(horizon > 0.0)) {
    std::fprintf(stderr, "usage: foresight_predictor_windows --method M --horizon S [--config FILE.json] TRACK.csv...\n");
    return 1;
  }
  try {
    PredictorOptions options;
    if (!config.empty()) {
      std::ifstream in(config);
      const nlohmann::json cfg = nlohmann::json::parse(in);
      options = read_predictor_options(foresight::ConfigSection(&cfg, config));
    }
    auto predictor = make_kinematic_predictor(method, options);
    double seconds = 0.0;
    for (const std::string& path : tracks) {
      const Track track = read_track_csv(path);
      const std::vector<double> times = horizon_times(track, horizon);
      const auto start = std::chrono::steady_clock::now();
      const Track prediction = predictor->predict(track, times);
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      write_track_csv(path.substr(0, path.size() - 4) + "." + method + ".pred.csv", prediction);
    }
    std::printf("%.3f us per track (%zu tracks, %s)\n", seconds / static_cast<double>(tracks.size()) * 1e6,
                tracks.size(), method.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "foresight_predictor_windows: %s\n", e.what());
    return 1;
  }
  return 0;
}
