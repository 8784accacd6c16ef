// foresight-predict: kinematic prediction of one vehicle's track from a CSV file with any of the
// paper's kinematic predictors; `record` writes prediction datasets from the environment, `train`
// fits the HPN on them; eval is a placeholder for a later part.
#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/predictor/track.hpp"

#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <numeric>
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
  foresight-predict record --scenario NAME --episodes E --seed S --out DIR [--config FILE.json]
                           [--policy idle|random] [--max-steps N]
      Runs E MultiAgentEnv episodes (seeds S..S+E-1) with idle or random AV actions and writes
      per AV the VelocityMap frames (uint8) and K matrices, plus every vehicle's track, as .npy
      files under DIR/{train,validation,test}/episode_SEED/ (split by seed % 10: 0-7, 8, 9) with
      DIR/index.json (layout in predictor/README.md). FILE.json: as foresight-sim's --config.
  foresight-predict train --data DIR --epochs N --out MODEL [--window W] [--batch B] [--lr LR]
                          [--seed S] [--max-samples N]
      Trains the HPN on DIR's train split (window W frames, default 3; 1 = current observation
      only) with Adam on MSE(VM) + MSE(K), printing train and validation loss per epoch; writes
      MODEL (torch archive) and MODEL.json (shape).
  foresight-predict eval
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

std::map<std::string, std::string> parse_options(int argc, char** argv, const std::vector<std::string>& known,
                                                 const std::vector<std::string>& required) {
  std::map<std::string, std::string> opt;
  for (int i = 2; i < argc; ++i) {
    const std::string s = argv[i];
    if (std::find(known.begin(), known.end(), s) == known.end()) {
      throw std::invalid_argument("unknown argument '" + s + "' (see --help)");
    }
    if (i + 1 >= argc) throw std::invalid_argument("option " + s + " needs a value");
    opt[s] = argv[++i];
  }
  for (const auto& r : required) {
    if (!opt.count(r)) throw std::invalid_argument("missing " + r + " (see --help)");
  }
  return opt;
}

long long parse_int(const std::map<std::string, std::string>& opt, const std::string& key, long long def,
                    long long lo, long long hi) {
  auto it = opt.find(key);
  if (it == opt.end()) return def;
  char* end = nullptr;
  const long long v = std::strtoll(it->second.c_str(), &end, 10);
  if (it->second.empty() || *end != '\0' || v < lo || v > hi) {
    throw std::invalid_argument(key + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "], got '" + it->second + "'");
  }
  return v;
}

double parse_double(const std::map<std::string, std::string>& opt, const std::string& key, double def) {
  auto it = opt.find(key);
  if (it == opt.end()) return def;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (it->second.empty() || *end != '\0' || !std::isfinite(v) || v <= 0) {
    throw std::invalid_argument(key + " must be a positive number, got '" + it->second + "'");
  }
  return v;
}

int record(int argc, char** argv) {
  auto opt = parse_options(argc, argv, {"--scenario", "--episodes", "--seed", "--out", "--config", "--policy", "--max-steps"},
                           {"--scenario", "--episodes", "--seed", "--out"});
  RecordOptions ro;
  ro.scenario = opt["--scenario"];
  ro.episodes = static_cast<int>(parse_int(opt, "--episodes", 1, 1, 1000000));
  ro.seed = static_cast<uint64_t>(parse_int(opt, "--seed", 0, 0, (1LL << 62)));
  ro.max_steps = static_cast<int>(parse_int(opt, "--max-steps", 0, 0, 1000000));
  if (opt.count("--policy")) ro.policy = opt["--policy"];
  if (ro.policy != "idle" && ro.policy != "random") {
    throw std::invalid_argument("--policy must be idle or random, got '" + ro.policy + "'");
  }
  const sim::ScenarioKind kind = sim::scenario_kind(ro.scenario);
  const env::EnvConfig ec = opt.count("--config")
                                ? env::read_env_config(load_json_file(opt["--config"]), opt["--config"], kind)
                                : env::default_env_config(kind);
  if (ec.observation.summed) ro.vm_max = 4.0;  // the summed VM is not clipped to 1
  const nlohmann::json index = record_dataset(ec, ro, opt["--out"]);
  size_t frames = 0;
  for (const auto& ep : index["episodes"]) {
    for (const auto& ag : ep["agents"]) frames += ag["frames"].get<size_t>();
  }
  std::cout << "recorded " << index["episodes"].size() << " episodes, " << frames << " AV frames into " << opt["--out"]
            << "\n";
  return 0;
}

HpnBatch batch_of(const Dataset& data, int window, const std::vector<SampleRef>& refs, const std::vector<int>& order,
                  size_t begin, size_t end, SampleSet* buf) {
  std::vector<SampleRef> picked;
  for (size_t i = begin; i < end; ++i) picked.push_back(refs[static_cast<size_t>(order[i])]);
  gather_samples(data, window, picked.data(), static_cast<int>(picked.size()), buf);
  return HpnBatch{buf->count, buf->vm_in.data(), buf->k_in.data(), buf->vm_out.data(), buf->k_out.data()};
}

int train(int argc, char** argv) {
  auto opt = parse_options(argc, argv,
                           {"--data", "--epochs", "--out", "--window", "--batch", "--lr", "--seed", "--max-samples"},
                           {"--data", "--epochs", "--out"});
  const int epochs = static_cast<int>(parse_int(opt, "--epochs", 1, 1, 1000000));
  const int window = static_cast<int>(parse_int(opt, "--window", 3, 1, 64));
  const int batch = static_cast<int>(parse_int(opt, "--batch", 32, 1, 65536));
  const long long max_samples = parse_int(opt, "--max-samples", 0, 0, 1LL << 40);
  const double lr = parse_double(opt, "--lr", 1e-3);
  const uint64_t seed = static_cast<uint64_t>(parse_int(opt, "--seed", 0, 0, 1LL << 62));
  const Dataset train_data = load_dataset(opt["--data"], "train");
  const Dataset val_data = load_dataset(opt["--data"], "validation");
  const std::vector<SampleRef> train_refs = sample_refs(train_data), val_refs = sample_refs(val_data);
  if (train_refs.empty()) throw std::invalid_argument(opt["--data"] + ": no training samples (train split empty)");
  HpnShape shape;
  shape.channels = train_data.shape.channels;
  shape.height = train_data.shape.height;
  shape.width = train_data.shape.width;
  shape.k_rows = train_data.shape.k_rows;
  shape.window = window;
  HybridPredictiveNetwork net(shape, lr, seed);
  std::cout << "HPN: window " << window << ", " << net.parameter_count() << " parameters, flat " << net.flat_features()
            << "; " << train_refs.size() << " train / " << val_refs.size() << " validation samples\n";
  SampleSet buf;
  {
    // Persistence baseline on the validation split: VM_{t+1} = VM_t, K_{t+1} = K_t.
    const size_t ff = shape.frame_floats(), kf = shape.k_floats();
    double sv = 0, sk = 0;
    for (const SampleRef& r : val_refs) {
      const AgentSequence& q = val_data.sequences[static_cast<size_t>(r.sequence)];
      const size_t t = static_cast<size_t>(r.t);
      for (size_t i = 0; i < ff; ++i) {
        const double d = q.vm[t * ff + i] - q.vm[(t + 1) * ff + i];
        sv += d * d;
      }
      for (size_t i = 0; i < kf; ++i) {
        const double d = q.k[t * kf + i] - q.k[(t + 1) * kf + i];
        sk += d * d;
      }
    }
    if (!val_refs.empty()) {
      const double nv = static_cast<double>(val_refs.size());
      std::printf("validation persistence baseline (next = current): loss %.6f (vm %.6f, k %.6f)\n",
                  sv / (nv * static_cast<double>(ff)) + sk / (nv * static_cast<double>(kf)),
                  sv / (nv * static_cast<double>(ff)), sk / (nv * static_cast<double>(kf)));
    }
  }
  RandomStream rng(seed, 3);
  std::vector<int> order(train_refs.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> val_order(val_refs.size());
  std::iota(val_order.begin(), val_order.end(), 0);
  for (int epoch = 1; epoch <= epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[static_cast<size_t>(rng.integer(static_cast<int>(i)))]);
    const size_t n = max_samples > 0 ? std::min(order.size(), static_cast<size_t>(max_samples)) : order.size();
    double tr = 0, tr_vm = 0, tr_k = 0;
    for (size_t b = 0; b < n; b += static_cast<size_t>(batch)) {
      const size_t e = std::min(n, b + static_cast<size_t>(batch));
      const HpnLoss l = net.train_step(batch_of(train_data, window, train_refs, order, b, e, &buf));
      tr += l.total * static_cast<double>(e - b), tr_vm += l.vm * static_cast<double>(e - b), tr_k += l.k * static_cast<double>(e - b);
    }
    double va = 0, va_vm = 0, va_k = 0;
    for (size_t b = 0; b < val_order.size(); b += 256) {
      const size_t e = std::min(val_order.size(), b + 256);
      const HpnLoss l = net.evaluate(batch_of(val_data, window, val_refs, val_order, b, e, &buf));
      va += l.total * static_cast<double>(e - b), va_vm += l.vm * static_cast<double>(e - b), va_k += l.k * static_cast<double>(e - b);
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double nv = std::max<double>(1, static_cast<double>(val_order.size()));
    std::printf("epoch %d: train loss %.6f (vm %.6f, k %.6f)  ", epoch, tr / static_cast<double>(n),
                tr_vm / static_cast<double>(n), tr_k / static_cast<double>(n));
    if (val_order.empty()) {
      std::printf("validation: no samples  %.1f s\n", secs);
    } else {
      std::printf("validation loss %.6f (vm %.6f, k %.6f)  %.1f s\n", va / nv, va_vm / nv, va_k / nv, secs);
    }
    std::fflush(stdout);
  }
  net.save(opt["--out"]);
  std::cout << "wrote " << opt["--out"] << " and " << opt["--out"] << ".json\n";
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
    if (cmd == "record" || cmd == "train") {
      for (int i = 2; i < argc; ++i) {
        if (std::string(argv[i]) == "--help") {
          std::cout << kUsage;
          return 0;
        }
      }
      return cmd == "record" ? record(argc, argv) : train(argc, argv);
    }
    if (cmd == "eval") {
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
