// foresight-predict: kinematic prediction of one vehicle's track from a CSV file with any of the
// paper's kinematic predictors; `record` writes prediction datasets from the environment, `train`
// fits the HPN on them; eval is a placeholder for a later part.
#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/predictor/sequence_predictors.hpp"
#include "foresight/predictor/track.hpp"
#include "cli_options.hpp"
#include "commands.hpp"
#include "plot.hpp"

#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <map>
#include <string>
#include <vector>

using namespace foresight;
using namespace foresight::predictor;
using namespace foresight::predictor::cli;

namespace {

namespace fs = std::filesystem;

const char* kUsage = R"(usage:
  foresight-predict kinematics --method METHOD --in TRACK.csv --horizon SECONDS --out PRED.csv
                               [--config FILE.json] [--model MODEL]
      Predicts one vehicle's future from TRACK.csv (header t,x,y,v,psi; one row per sample,
      uniformly sampled, at least 3 rows, SI units: s, m, m, m/s, rad) and writes PRED.csv with the
      same columns at the track's sampling interval after its last row, up to SECONDS.
      METHOD: gp-indirect | gp-direct | cs | ca | lstm-direct | lstm-indirect | ae-direct | ae-indirect
      (lstm and ae need MODEL, written by train-kinematic, at the track's sampling interval).
      FILE.json overrides the GP defaults: {"gp": {...}, "fit": {...}, "history": N, "fixed": {...}}
      (keys in predictor/README.md).
  foresight-predict record --scenario NAME --episodes E --seed S --out DIR [--config FILE.json]
                           [--policy idle|random] [--max-steps N]
      Runs E MultiAgentEnv episodes (seeds S..S+E-1) with idle or random AV actions and writes
      per AV the VelocityMap frames (uint8) and K matrices, plus every vehicle's track per policy
      step and at the kinematic rate, as .npy files under DIR/{train,validation,test}/episode_SEED/
      (split by seed % 10: 0-7, 8, 9) with DIR/index.json (layout in predictor/README.md).
      FILE.json: as foresight-sim's --config (e.g. {"highway": {"behaviour": "mixed"}}).
  foresight-predict train --data DIR --epochs N --out MODEL [--window W] [--batch B] [--lr LR]
                          [--seed S] [--max-samples N] [--keep best|last]
      Trains the HPN on DIR's train split (window W frames, default 3; 1 = current observation
      only) with Adam on MSE(VM) + MSE(K), printing train and validation loss per epoch; writes
      MODEL (torch archive), MODEL.json (shape) and MODEL.losses.csv (losses per epoch). MODEL
      holds the epoch of lowest validation loss (--keep best, the default; the last epoch without
      validation samples) or the last epoch (--keep last).
  foresight-predict train-kinematic --data DIR[,DIR...] --method lstm-direct|lstm-indirect|ae-direct|ae-indirect
                          --out MODEL [--epochs N] [--history H] [--future F] [--stride S] [--seed S]
                          [--max-windows N]
      Trains an LSTM or AE kinematic predictor on the kinematic tracks of the datasets' train
      splits (H observed and F predicted samples at the datasets' kinematic rate; defaults 11, 20,
      20 epochs), validating on their validation splits; writes MODEL and MODEL.json.
  foresight-predict eval --data DIR[,DIR...] --out OUTDIR [--models MODELS] [--methods M1,M2,...]
                         [--history H] [--horizon SECONDS] [--stride S] [--vehicles hv|av|all]
                         [--max-windows N] [--config FILE.json]
                         [--hpn MODEL --hpn-current MODEL] [--chain-steps M]
      Position error PE [m] at each whole second up to SECONDS (default 4) of the eight kinematic
      methods on each dataset's test split (windows of H = 11 samples every S = 5, human drivers by
      default), with its longitudinal and lateral parts: OUTDIR/pe.csv, pe.md, pe.png. Diagnostic
      methods (only when named): gp-indirect-hold-psi, gp-indirect-hold-v. lstm/ae models are looked up as MODELS/SCENARIO/METHOD,
      then MODELS/METHOD (skipped when absent). With --hpn (a window > 1 model) and --hpn-current
      (window 1): the VM prediction error PRE along a chain of M (default 4) steps against the
      persistence and blank (all-zero) baselines, with the first step's error per VM layer:
      OUTDIR/pre.csv, pre.md.
  foresight-predict fit-gp --data DIR[,DIR...] --out GP.json [--history H] [--stride S] [--max-windows N]
                          [--restarts R] [--backend dense|cholmod] [--vehicles hv|av|all]
      Fits one shared GP hyperparameter set per series (speed, heading, x, y) over windows of H
      (default 11) samples of the train splits' tracks (at most N, default 2000, evenly spread;
      R + 1 starts, default 5) and writes {"history": H, "fixed": {...}}: the --config of
      kinematics and eval for online conditioning (no per-vehicle fit).
  foresight-predict chain-strip --data DIR --model MODEL --out STRIP.png [--split S] [--sample N] [--steps M]
      Runs the prediction chain on one recorded window and draws the true and predicted VMs.
  foresight-predict plot-losses --in A.losses.csv[:LABEL][,B.losses.csv[:LABEL]...] --out PLOT.png
      Train and validation losses per epoch of `train` runs.
  foresight-predict --help
Exit codes: 0 success, 1 bad input.
)";

int kinematics(int argc, char** argv) {
  auto opt = parse_options(argc, argv, {"--method", "--in", "--horizon", "--out", "--config", "--model"},
                           {"--method", "--in", "--horizon", "--out"});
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
  std::unique_ptr<KinematicPredictor> predictor =
      make_any_kinematic_predictor(opt["--method"], options, opt.count("--model") ? opt["--model"] : "");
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
                           {"--data", "--epochs", "--out", "--window", "--batch", "--lr", "--seed", "--max-samples",
                            "--keep"},
                           {"--data", "--epochs", "--out"});
  const std::string keep = opt.count("--keep") ? opt["--keep"] : "best";
  if (keep != "best" && keep != "last") throw std::invalid_argument("--keep must be best or last, got '" + keep + "'");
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
  // Per-epoch losses beside the model, written as they come (foresight-predict plot-losses draws them).
  const std::string loss_path = opt["--out"] + ".losses.csv";
  std::ofstream losses(loss_path);
  if (!losses) throw std::invalid_argument(loss_path + ": cannot open for writing");
  losses << "epoch,train,train_vm,train_k,validation,validation_vm,validation_k,seconds\n";
  // --keep best (with validation samples): the model files hold the epoch of lowest validation loss.
  const bool keep_best = keep == "best" && !val_refs.empty();
  double best_validation = INFINITY;
  int best_epoch = 0;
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
    const double nt = static_cast<double>(n);
    char row[256];
    std::snprintf(row, sizeof row, "%d,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.3f\n", epoch, tr / nt, tr_vm / nt, tr_k / nt,
                  val_order.empty() ? NAN : va / nv, val_order.empty() ? NAN : va_vm / nv,
                  val_order.empty() ? NAN : va_k / nv, secs);
    losses << row << std::flush;
    if (keep_best && va / nv < best_validation) {
      best_validation = va / nv;
      best_epoch = epoch;
      net.save(opt["--out"]);
    }
  }
  if (!keep_best) net.save(opt["--out"]);
  std::cout << "wrote " << opt["--out"] << ", " << opt["--out"] << ".json ("
            << (keep_best ? "epoch " + std::to_string(best_epoch) + " of lowest validation loss"
                          : "epoch " + std::to_string(epochs))
            << ") and " << loss_path << "\n";
  return 0;
}

/// plot-losses --in A.losses.csv[:LABEL],B.losses.csv[:LABEL] --out PNG: train and validation
/// loss per epoch (two panels: total loss, VM part) of one or more `train` runs.
int plot_losses(int argc, char** argv) {
  auto opt = parse_options(argc, argv, {"--in", "--out"}, {"--in", "--out"});
  plot::Panel total{"HPN loss (MSE VM + MSE K)", "epoch", "loss", {}, false};
  plot::Panel vm{"VM part (validation = PRE, 1 step)", "epoch", "MSE per pixel", {}, false};
  int colour = 0;
  for (const std::string& item : split_list(opt["--in"])) {
    const size_t colon = item.rfind(':');
    const std::string path = colon == std::string::npos ? item : item.substr(0, colon);
    const std::string label = colon == std::string::npos ? fs::path(path).stem().string() : item.substr(colon + 1);
    std::ifstream in(path);
    if (!in) throw std::invalid_argument(path + ": cannot open");
    std::string line;
    std::getline(in, line);
    if (line.rfind("epoch,train,train_vm,train_k,validation,validation_vm", 0) != 0) {
      throw std::invalid_argument(path + ":1: not a losses file written by foresight-predict train");
    }
    plot::Series tr{label + " train", {}, {}, true, colour}, va{label + " validation", {}, {}, false, colour};
    plot::Series trv = tr, vav = va;
    int line_no = 1;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty()) continue;
      std::vector<double> v;
      for (const std::string& c : split_list(line)) v.push_back(std::strtod(c.c_str(), nullptr));
      if (v.size() != 8) throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": expected 8 columns");
      tr.x.push_back(v[0]), tr.y.push_back(v[1]), va.x.push_back(v[0]), va.y.push_back(v[4]);
      trv.x.push_back(v[0]), trv.y.push_back(v[2]), vav.x.push_back(v[0]), vav.y.push_back(v[5]);
    }
    if (tr.x.empty()) throw std::invalid_argument(path + ": no epochs");
    total.series.push_back(tr), total.series.push_back(va);
    vm.series.push_back(trv), vm.series.push_back(vav);
    ++colour;
  }
  plot::write_png(opt["--out"], {total, vm}, 2);
  std::cout << "wrote " << opt["--out"] << "\n";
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
  const std::map<std::string, int (*)(int, char**)> commands{
      {"kinematics", kinematics},       {"record", record},
      {"train", train},                 {"train-kinematic", train_kinematic_main},
      {"eval", eval_main},              {"chain-strip", chain_strip_main},
      {"plot-losses", plot_losses},     {"fit-gp", fit_gp_main}};
  try {
    const auto it = commands.find(cmd);
    if (it == commands.end()) {
      std::cerr << "foresight-predict: unknown command '" << cmd << "'\n" << kUsage;
      return 1;
    }
    for (int i = 2; i < argc; ++i) {
      if (std::string(argv[i]) == "--help") {
        std::cout << kUsage;
        return 0;
      }
    }
    return it->second(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "foresight-predict: " << e.what() << "\n";
    return 1;
  }
}
