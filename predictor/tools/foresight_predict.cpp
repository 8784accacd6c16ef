// foresight-predict: kinematic prediction of one vehicle's track from a CSV file with any of the
// paper's kinematic predictors; `record` writes prediction datasets (one HDF5 file per split) from
// the environment, `train` fits the HPN on them, `train-kinematic` the LSTM/AE baselines,
// `fit-gp` shared GP hyperparameters, `eval` reports PE and PRE, `chain-strip` and `plot-losses`
// draw pictures.
#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/predictor/sequence_predictors.hpp"
#include "foresight/predictor/track.hpp"
#include "commands.hpp"
#include "foresight/common/plot.hpp"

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

namespace {

namespace fs = std::filesystem;

struct KinematicsArgs {
  std::string method, in, out, config, model;
  double horizon = 0;
};

int kinematics(const KinematicsArgs& a) {
  PredictorOptions options;
  if (!a.config.empty()) {
    const nlohmann::json cfg = cli::load_config(a.config);
    options = read_predictor_options(ConfigSection(&cfg, a.config));
  }
  // Build the predictor first: an unimplemented method fails before any file is touched.
  std::unique_ptr<KinematicPredictor> predictor = make_any_kinematic_predictor(a.method, options, a.model);
  const Track track = read_track_csv(a.in);
  std::vector<double> times;
  try {
    times = horizon_times(track, a.horizon);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(a.in + ": " + e.what());
  }
  const Track prediction = predictor->predict(track, times);
  write_track_csv(a.out, prediction);
  return 0;
}

CommandRun add_kinematics(CLI::App& app) {
  auto a = std::make_shared<KinematicsArgs>();
  auto* c = app.add_subcommand("kinematics", "predict one vehicle's track with a kinematic predictor");
  c->footer(
      "Predicts one vehicle's future from TRACK.csv (header t,x,y,v,psi; one row per sample, uniformly\n"
      "sampled, at least 3 rows, SI units: s, m, m, m/s, rad) and writes PRED.csv with the same columns at\n"
      "the track's sampling interval after its last row, up to SECONDS. lstm and ae methods need MODEL,\n"
      "written by train-kinematic, at the track's sampling interval. The config overrides the GP\n"
      "defaults: {\"gp\": {...}, \"fit\": {...}, \"history\": N, \"fixed\": {...}} (keys in predictor/README.md).");
  c->add_option("--method", a->method, "predictor")
      ->required()
      ->type_name("METHOD")
      ->check(cli::one_of(kinematic_method_names()));
  c->add_option("--in", a->in, "observed track")->required()->type_name("TRACK.csv");
  cli::add_number_opt(*c, "--horizon", a->horizon, 0.01, 3600, "prediction horizon [s]")->required()->type_name("SECONDS");
  c->add_option("--out", a->out, "predicted track")->required()->type_name("PRED.csv");
  cli::add_config(*c, a->config, false, "GP options (JSON)");
  c->add_option("--model", a->model, "trained lstm/ae model")->type_name("MODEL");
  return [a] { return kinematics(*a); };
}

struct RecordArgs {
  RecordOptions ro;
  long long seed = 0;
  std::string out, config;
};

int record(const RecordArgs& a) {
  RecordOptions ro = a.ro;
  ro.seed = static_cast<uint64_t>(a.seed);
  const sim::ScenarioKind kind = sim::scenario_kind(ro.scenario);
  const env::EnvConfig ec = !a.config.empty() ? env::read_env_config(cli::load_config(a.config), a.config, kind)
                                              : env::default_env_config(kind);
  ro.vm_max = ec.observation.frame_value_max();  // the observation's frame code (4 for summed layers)
  const nlohmann::json index = record_dataset(ec, ro, a.out);
  size_t frames = 0;
  for (const auto& ep : index["episodes"]) {
    for (const auto& ag : ep["agents"]) frames += ag["frames"].get<size_t>();
  }
  std::cout << "recorded " << index["episodes"].size() << " episodes, " << frames << " AV frames into " << a.out
            << "\n";
  return 0;
}

CommandRun add_record(CLI::App& app) {
  auto a = std::make_shared<RecordArgs>();
  auto* c = app.add_subcommand("record", "record prediction datasets from the environment");
  c->footer(
      "Runs E MultiAgentEnv episodes (seeds S..S+E-1) with idle or random AV actions and writes per AV the\n"
      "VelocityMap frames (uint8) and K matrices, plus every vehicle's track per policy step and at the\n"
      "kinematic rate, in one HDF5 file per split, DIR/{train,validation,test}.h5 (split by seed % 10:\n"
      "0-7, 8, 9), with DIR/index.json (layout in predictor/README.md). The config is as foresight-sim's\n"
      "--config (e.g. {\"highway\": {\"behaviour\": \"mixed\"}}).");
  c->add_option("--scenario", a->ro.scenario, "scenario")
      ->required()
      ->type_name("NAME")
      ->check(cli::one_of(sim::scenario_names()));
  cli::add_integer_opt(*c, "--episodes", a->ro.episodes, 1, 1000000, "episodes")->required();
  cli::add_integer_opt(*c, "--seed", a->seed, 0, cli::kMaxSeed, "seed of the first episode")->required();
  c->add_option("--out", a->out, "dataset folder")->required()->type_name("DIR");
  cli::add_config(*c, a->config, false, "environment overrides (JSON)");
  cli::add_choice(*c, "--policy", a->ro.policy, {"idle", "random"}, "AV actions");
  cli::add_integer(*c, "--max-steps", a->ro.max_steps, 0, 1000000, "policy steps per episode, 0: to the end");
  return [a] { return record(*a); };
}

HpnBatch batch_of(const Dataset& data, int window, const std::vector<SampleRef>& refs, const std::vector<int>& order,
                  size_t begin, size_t end, SampleSet* buf) {
  std::vector<SampleRef> picked;
  for (size_t i = begin; i < end; ++i) picked.push_back(refs[static_cast<size_t>(order[i])]);
  gather_samples(data, window, picked.data(), static_cast<int>(picked.size()), buf);
  return HpnBatch{buf->count, buf->vm_in.data(), buf->k_in.data(), buf->vm_out.data(), buf->k_out.data()};
}

struct TrainArgs {
  std::string data, out, keep = "best";
  int epochs = 1, window = 3, batch = 32;
  long long max_samples = 0, seed = 0;
  double lr = 1e-3;
  int latent = HpnShape{}.latent, maps = HpnShape{}.maps;
  HpnOptions options;  // the defaults for new HPNs
  std::string vm_head = vm_head_name(HpnOptions{}.vm_head);
};

/// Persistence on the validation split (VM_{t+1} = VM_t, K_{t+1} = K_t): the loss to beat.
void print_persistence_baseline(const Dataset& val_data, const std::vector<SampleRef>& val_refs, const HpnShape& shape) {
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

/// Losses summed over samples (weighted by batch size): total, VM, K, VM MSE.
struct LossSums {
  double total = 0, vm = 0, k = 0, vm_mse = 0;
  void add(const HpnLoss& l, double w) { total += l.total * w, vm += l.vm * w, k += l.k * w, vm_mse += l.vm_mse * w; }
};

/// One epoch's printed line and losses.csv row; `val_n` 0: no validation samples.
void report_epoch(int epoch, const LossSums& tr, double nt, const LossSums& va, size_t val_n, double secs,
                  std::ofstream& losses, const std::string& loss_path) {
  const double nv = std::max<double>(1, static_cast<double>(val_n));
  std::printf("epoch %d: train loss %.6f (vm %.6f, k %.6f)  ", epoch, tr.total / nt, tr.vm / nt, tr.k / nt);
  if (val_n == 0) {
    std::printf("validation: no samples  %.1f s\n", secs);
  } else {
    std::printf("validation loss %.6f (vm %.6f, k %.6f; vm mse %.6f)  %.1f s\n", va.total / nv, va.vm / nv, va.k / nv,
                va.vm_mse / nv, secs);
  }
  std::fflush(stdout);
  char row[320];
  std::snprintf(row, sizeof row, "%d,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.3f,%.8g,%.8g\n", epoch, tr.total / nt, tr.vm / nt,
                tr.k / nt, val_n == 0 ? NAN : va.total / nv, val_n == 0 ? NAN : va.vm / nv, val_n == 0 ? NAN : va.k / nv,
                secs, tr.vm_mse / nt, val_n == 0 ? NAN : va.vm_mse / nv);
  losses << row << std::flush;
  if (!losses) throw std::runtime_error("cannot write " + loss_path + " (is the disk full?)");
}

HpnShape train_shape(const Dataset& train_data, const TrainArgs& a) {
  HpnShape shape;
  shape.channels = train_data.shape.channels;
  shape.height = train_data.shape.height;
  shape.width = train_data.shape.width;
  shape.k_rows = train_data.shape.k_rows;
  shape.window = a.window;
  shape.latent = a.latent;
  shape.maps = a.maps;
  return shape;
}

int train(const TrainArgs& a) {
  const int window = a.window;
  const size_t batch = static_cast<size_t>(a.batch);
  const uint64_t seed = static_cast<uint64_t>(a.seed);
  const Dataset train_data = load_dataset(a.data, "train");
  const Dataset val_data = load_dataset(a.data, "validation");
  const std::vector<SampleRef> train_refs = sample_refs(train_data), val_refs = sample_refs(val_data);
  if (train_refs.empty()) throw std::invalid_argument(a.data + ": no training samples (train split empty)");
  const HpnShape shape = train_shape(train_data, a);
  HpnOptions options = a.options;
  options.vm_head = vm_head_from_name(a.vm_head);
  HybridPredictiveNetwork net(shape, a.lr, seed, options);
  std::cout << "HPN: window " << window << ", latent " << shape.latent << ", vehicle weight " << options.vehicle_weight
            << ", VM head " << a.vm_head << ", " << net.parameter_count() << " parameters, flat " << net.flat_features()
            << "; " << train_refs.size() << " train / " << val_refs.size() << " validation samples\n";
  SampleSet buf;
  print_persistence_baseline(val_data, val_refs, shape);
  RandomStream rng(seed, 3);
  std::vector<int> order(train_refs.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> val_order(val_refs.size());
  std::iota(val_order.begin(), val_order.end(), 0);
  // Per-epoch losses beside the model, written as they come (foresight-predict plot-losses draws them).
  const std::string loss_path = a.out + ".losses.csv";
  std::ofstream losses(loss_path);
  if (!losses) throw std::invalid_argument(loss_path + ": cannot open for writing");
  losses << "epoch,train,train_vm,train_k,validation,validation_vm,validation_k,seconds,train_vm_mse,validation_vm_mse\n";
  // --keep best (with validation samples): the model files hold the epoch of lowest validation loss.
  const bool keep_best = a.keep == "best" && !val_refs.empty();
  double best_validation = INFINITY;
  int best_epoch = 0;
  for (int epoch = 1; epoch <= a.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[static_cast<size_t>(rng.integer(static_cast<int>(i)))]);
    const size_t n = a.max_samples > 0 ? std::min(order.size(), static_cast<size_t>(a.max_samples)) : order.size();
    LossSums tr, va;
    for (size_t b = 0; b < n; b += batch) {
      const size_t e = std::min(n, b + batch);
      tr.add(net.train_step(batch_of(train_data, window, train_refs, order, b, e, &buf)), static_cast<double>(e - b));
    }
    for (size_t b = 0; b < val_order.size(); b += 256) {
      const size_t e = std::min(val_order.size(), b + 256);
      va.add(net.evaluate(batch_of(val_data, window, val_refs, val_order, b, e, &buf)), static_cast<double>(e - b));
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report_epoch(epoch, tr, static_cast<double>(n), va, val_order.size(), secs, losses, loss_path);
    const double nv = std::max<double>(1, static_cast<double>(val_order.size()));
    if (keep_best && va.total / nv < best_validation) {
      best_validation = va.total / nv;
      best_epoch = epoch;
      net.save(a.out);
    }
  }
  if (!keep_best) net.save(a.out);
  std::cout << "wrote " << a.out << ", " << a.out << ".json ("
            << (keep_best ? "epoch " + std::to_string(best_epoch) + " of lowest validation loss"
                          : "epoch " + std::to_string(a.epochs))
            << ") and " << loss_path << "\n";
  return 0;
}

CommandRun add_train(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  auto* c = app.add_subcommand("train", "train the HPN on a recorded dataset");
  c->footer(
      "Trains the HPN on DIR's train split (window W frames; 1 = current observation only) with Adam on\n"
      "the VM loss (MSE with vehicle pixels weighted by --vehicle-weight) + MSE(K), printing train and\n"
      "validation loss per epoch; writes MODEL (torch archive), MODEL.json (shape and options) and\n"
      "MODEL.losses.csv (losses per epoch). MODEL holds the epoch of lowest validation loss (--keep best;\n"
      "the last epoch without validation samples) or the last epoch (--keep last). --vm-head residual: the\n"
      "VM head predicts the change from the last input frame (residual-vehicles: on the vehicle layers,\n"
      "sigmoid on the road layer); --vehicle-floor: outside training, vehicle cells below it are 0.\n"
      "--vehicle-weight 1 --vm-head sigmoid --vehicle-floor 0 is the original HPN.");
  add_data_option(*c, a->data, false);
  cli::add_integer_opt(*c, "--epochs", a->epochs, 1, 1000000, "epochs")->required();
  c->add_option("--out", a->out, "model file")->required()->type_name("MODEL");
  cli::add_integer(*c, "--window", a->window, 1, 64, "frames per input window");
  cli::add_integer(*c, "--batch", a->batch, 1, 65536, "batch size");
  cli::add_number(*c, "--lr", a->lr, 0.000001, 1, "Adam learning rate");
  cli::add_integer(*c, "--seed", a->seed, 0, cli::kMaxSeed, "random seed");
  cli::add_integer(*c, "--max-samples", a->max_samples, 0, 1000000000, "train samples per epoch, 0: all");
  cli::add_choice(*c, "--keep", a->keep, {"best", "last"}, "which epoch the model holds");
  cli::add_integer(*c, "--latent", a->latent, 1, 1000000, "latent width");
  cli::add_integer(*c, "--maps", a->maps, 1, 4096, "feature maps of the first conv layer (then 2x; the paper: 32)");
  cli::add_number(*c, "--vehicle-weight", a->options.vehicle_weight, 1e-6, 1e6,
                  "VM loss weight of vehicle pixels (layers >= 1, nonzero in the target or last frame)");
  cli::add_number(*c, "--vehicle-floor", a->options.vehicle_floor, 0, 0.999,
                  "vehicle-layer cells predicted below this are 0 outside training (0: off)");
  cli::add_choice(*c, "--vm-head", a->vm_head, {"sigmoid", "residual", "residual-vehicles"},
                  "VM output: sigmoid, last frame + change, or the change on the vehicle layers only");
  return [a] { return train(*a); };
}

/// plot-losses --in A.losses.csv[:LABEL],B.losses.csv[:LABEL] --out PNG: train and validation
/// loss per epoch (two panels: total loss, VM part) of one or more `train` runs.
struct PlotLossesArgs {
  std::string in, out;
};

int plot_losses(const PlotLossesArgs& a) {
  plot::Panel total{"HPN loss (MSE VM + MSE K)", "epoch", "loss", {}, false};
  plot::Panel vm{"VM part (validation = PRE, 1 step)", "epoch", "MSE per pixel", {}, false};
  int colour = 0;
  for (const std::string& item : cli::split_list(a.in)) {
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
      for (const std::string& c : cli::split_list(line)) v.push_back(std::strtod(c.c_str(), nullptr));
      // 8 columns (files from before the vehicle weight) or 10: the VM panel shows the unweighted MSE.
      if (v.size() != 8 && v.size() != 10) {
        throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": expected 8 or 10 columns");
      }
      const bool mse = v.size() == 10;
      tr.x.push_back(v[0]), tr.y.push_back(v[1]), va.x.push_back(v[0]), va.y.push_back(v[4]);
      trv.x.push_back(v[0]), trv.y.push_back(mse ? v[8] : v[2]), vav.x.push_back(v[0]), vav.y.push_back(mse ? v[9] : v[5]);
    }
    if (tr.x.empty()) throw std::invalid_argument(path + ": no epochs");
    total.series.push_back(tr), total.series.push_back(va);
    vm.series.push_back(trv), vm.series.push_back(vav);
    ++colour;
  }
  plot::write_png(a.out, {total, vm}, 2);
  std::cout << "wrote " << a.out << "\n";
  return 0;
}

CommandRun add_plot_losses(CLI::App& app) {
  auto a = std::make_shared<PlotLossesArgs>();
  auto* c = app.add_subcommand("plot-losses", "draw train and validation losses per epoch of train runs");
  c->add_option("--in", a->in, "losses files written by train, each with an optional label")
      ->required()
      ->type_name("A.losses.csv[:LABEL][,B.losses.csv[:LABEL]...]");
  c->add_option("--out", a->out, "plot")->required()->type_name("PLOT.png");
  return [a] { return plot_losses(*a); };
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Kinematic prediction of vehicle tracks; records prediction datasets, trains and evaluates the\n"
               "HPN and the kinematic predictors.",
               "foresight-predict"};
  app.require_subcommand(1);
  const std::map<std::string, CommandRun> commands{
      {"kinematics", add_kinematics(app)},          {"record", add_record(app)},
      {"train", add_train(app)},                    {"train-kinematic", add_train_kinematic(app)},
      {"eval", add_eval(app)},                      {"fit-gp", add_fit_gp(app)},
      {"chain-strip", add_chain_strip(app)},        {"plot-losses", add_plot_losses(app)}};
  return cli::run_cli("foresight-predict", app, argc, argv,
                      [&] { return commands.at(app.get_subcommands().at(0)->get_name())(); });
}
