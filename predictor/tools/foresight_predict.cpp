// foresight-predict: kinematic prediction of one vehicle's track from a CSV file with any of the
// paper's kinematic predictors; record/train/eval are placeholders for later parts.
#include "foresight/common/config.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/predictor/track.hpp"

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <vector>

using namespace foresight;
using namespace foresight::predictor;

namespace {

const char* kUsage = R"(usage:
  foresight-predict kinematics --method METHOD --in TRACK.csv --horizon SECONDS --out PRED.csv
                               [--config FILE.json]
      Predicts one vehicle's future from TRACK.csv (header t,x,y,v,psi; one row per sample,
      uniformly sampled, at least 3 rows, SI units: s, m, m, m/s, rad) and writes PRED.csv with the
      same columns at the track's sampling interval after its last row, up to SECONDS.
      METHOD: gp-indirect | gp-direct | cs | ca | lstm-direct | lstm-indirect | ae-direct | ae-indirect
      (the lstm and ae methods need the libtorch predictor and are not implemented yet).
      FILE.json overrides the GP defaults: {"gp": {...}, "fit": {...}, "history": N, "fixed": {...}}
      (keys in predictor/README.md).
  foresight-predict record | train | eval
      Not implemented yet.
  foresight-predict --help
Exit codes: 0 success, 1 bad input, 2 not implemented yet.
)";

int kinematics(int argc, char** argv) {
  std::map<std::string, std::string> opt;
  const std::vector<std::string> known{"--method", "--in", "--horizon", "--out", "--config"};
  for (int i = 2; i < argc; ++i) {
    const std::string s = argv[i];
    bool ok = false;
    for (const auto& k : known) ok |= (k == s);
    if (!ok) throw std::invalid_argument("unknown argument '" + s + "' (see --help)");
    if (i + 1 >= argc) throw std::invalid_argument("option " + s + " needs a value");
    opt[s] = argv[++i];
  }
  for (const char* required : {"--method", "--in", "--horizon", "--out"}) {
    if (!opt.count(required)) throw std::invalid_argument(std::string("missing ") + required + " (see --help)");
  }
  const std::string& h = opt["--horizon"];
  char* end = nullptr;
  const double horizon = std::strtod(h.c_str(), &end);
  if (h.empty() || end != h.c_str() + h.size() || !std::isfinite(horizon) || horizon <= 0.0) {
    throw std::invalid_argument("--horizon must be a positive number of seconds, got '" + h + "'");
  }
  PredictorOptions options;
  if (opt.count("--config")) {
    const nlohmann::json cfg = load_json_file(opt["--config"]);
    options = read_predictor_options(ConfigSection(&cfg, opt["--config"]));
  }
  // Build the predictor first: an unimplemented method fails before any file is touched.
  std::unique_ptr<KinematicPredictor> predictor = make_kinematic_predictor(opt["--method"], options);
  const Track track = read_track_csv(opt["--in"]);
  std::vector<double> times;
  try {
    times = horizon_times(track, horizon);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(opt["--in"] + ": " + e.what());
  }
  const Track prediction = predictor->predict(track, times);
  write_track_csv(opt["--out"], prediction);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << kUsage;
    return 1;
  }
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kUsage;
    return 0;
  }
  try {
    if (cmd == "kinematics") {
      for (int i = 2; i < argc; ++i) {
        if (std::string(argv[i]) == "--help") {
          std::cout << kUsage;
          return 0;
        }
      }
      return kinematics(argc, argv);
    }
    if (cmd == "record" || cmd == "train" || cmd == "eval") {
      std::cerr << "foresight-predict " << cmd << ": not implemented yet\n";
      return 2;
    }
    std::cerr << "foresight-predict: unknown command '" << cmd << "'\n" << kUsage;
    return 1;
  } catch (const NotImplementedError& e) {
    std::cerr << "foresight-predict: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "foresight-predict: " << e.what() << "\n";
    return 1;
  }
}
