// foresight-predict eval: the paper's prediction comparison on held-out data.
//  * Kinematics: position error PE [m] at every whole second of the horizon for the eight methods
//    (GP D/I, LSTM D/I, CS, CA, AE D/I) on the test split of each dataset (one per scenario),
//    windows of `history` samples at the dataset's kinematic rate; pe.csv, pe.md, pe.png. Each
//    error is also split into its longitudinal and lateral parts (along and across the last
//    observed heading; the signed longitudinal mean too: > 0 is ahead of the truth). Two diagnostic variants of GP-indirect, on request (--methods), isolate
//    its two regressions: gp-indirect-hold-psi (GP speed, heading held at the last observed) and
//    gp-indirect-hold-v (speed held, GP heading), integrated as GP-indirect integrates.
//  * VelocityMaps: the HPN's VM prediction error PRE (mean squared error per pixel) with a history
//    window against the current observation only, one step and along the prediction chain; the
//    persistence baseline (next = current) and a blank (all-zero) prediction beside them, and the
//    error per VM channel (layer) at every chain step; pre.csv, pre.md.
#include "foresight/common/atomic_file.hpp"
#include "foresight/common/config.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/predictor_config.hpp"
#include "foresight/predictor/sequence_predictors.hpp"

#include "commands.hpp"
#include "foresight/common/plot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace foresight::predictor {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct MethodResult {
  std::string method;
  std::string skipped;          ///< why the method was not evaluated ("" = evaluated)
  int windows = 0;
  std::vector<double> pe;       ///< per whole second of the horizon [m]
  std::vector<double> lon, lat; ///< mean |longitudinal| and |lateral| error per second [m]
  std::vector<double> lon_bias; ///< mean signed longitudinal error per second [m] (> 0: ahead of the truth)
  double us_per_window = 0;     ///< prediction time per window [µs]
};

struct ScenarioResult {
  std::string scenario, dir;
  int tracks = 0;
  std::vector<MethodResult> methods;
};

std::string model_path_for(const std::string& models, const std::string& scenario, const std::string& method) {
  if (models.empty()) return "";
  for (const fs::path& p : {fs::path(models) / scenario / method, fs::path(models) / method}) {
    if (fs::exists(p) && fs::exists(p.string() + ".json")) return p.string();
  }
  return "";
}

const std::vector<std::string>& diagnostic_method_names() {
  static const std::vector<std::string> names{"gp-indirect-hold-psi", "gp-indirect-hold-v"};
  return names;
}

/// A diagnostic variant of GP-indirect: one of its two series replaced by the last observed value,
/// positions integrated again from the last observation (forward Euler, as GP-indirect does).
class HoldOneSeries : public KinematicPredictor {
 public:
  HoldOneSeries(std::unique_ptr<KinematicPredictor> gp_indirect, bool hold_heading, std::string name)
      : gp_(std::move(gp_indirect)), hold_heading_(hold_heading), name_(std::move(name)) {}
  const char* name() const override { return name_.c_str(); }
  Track predict(const Track& track, const std::vector<double>& times) override {
    const Track p = gp_->predict(track, times);
    std::vector<double> v(p.size()), psi(p.size());
    for (size_t k = 0; k < p.size(); ++k) {
      v[k] = hold_heading_ ? p[k].v : track.back().v;
      psi[k] = hold_heading_ ? track.back().psi : p[k].psi;
    }
    return integrate_forward_euler(track.back(), times, v.data(), psi.data());
  }

 private:
  std::unique_ptr<KinematicPredictor> gp_;
  bool hold_heading_;
  std::string name_;
};

std::unique_ptr<KinematicPredictor> make_eval_predictor(const std::string& method, const PredictorOptions& options,
                                                        const std::string& model) {
  if (method == "gp-indirect-hold-psi" || method == "gp-indirect-hold-v") {
    return std::make_unique<HoldOneSeries>(make_kinematic_predictor("gp-indirect", options),
                                           method == "gp-indirect-hold-psi", method);
  }
  return make_any_kinematic_predictor(method, options, model);
}

ScenarioResult evaluate_kinematics(const std::string& dir, const std::vector<std::string>& methods,
                                   const PredictorOptions& options, const std::string& models, int history,
                                   double horizon, int stride, const std::string& vehicles, long long max_windows) {
  ScenarioResult r;
  r.dir = dir;
  r.scenario = load_json_file((fs::path(dir) / "index.json").string()).at("scenario").get<std::string>();
  const double rate = dataset_kinematic_rate(dir);
  const int future = static_cast<int>(std::lround(horizon * rate));
  const int seconds = static_cast<int>(std::floor(horizon + 1e-9));
  std::vector<Track> tracks;
  for (VehicleTrack& v : load_kinematic_tracks(dir, "test")) {
    if (!vehicle_selected(vehicles, v.is_av)) continue;
    tracks.push_back(std::move(v.track));
  }
  r.tracks = static_cast<int>(tracks.size());
  std::vector<TrackWindow> windows = make_track_windows(tracks, history, future, stride);
  if (max_windows > 0 && static_cast<long long>(windows.size()) > max_windows) {
    windows.resize(static_cast<size_t>(max_windows));
  }
  if (windows.empty()) {
    throw std::invalid_argument(dir + ": no test windows of " + std::to_string(history + future) +
                                " samples (record more or longer test episodes: seeds with seed % 10 == 9)");
  }
  std::printf("%s (%s): %d test tracks, %zu windows of %d + %d samples at %.3g Hz\n", r.scenario.c_str(), dir.c_str(),
              r.tracks, windows.size(), history, future, rate);
  for (const std::string& method : methods) {
    MethodResult m;
    m.method = method;
    m.pe.assign(static_cast<size_t>(seconds), 0.0);
    m.lon = m.lat = m.lon_bias = m.pe;
    std::unique_ptr<KinematicPredictor> predictor;
    const std::string model = model_path_for(models, r.scenario, method);
    if (is_sequence_method(method) && model.empty()) {
      m.skipped = "no trained model under --models (" + (models.empty() ? std::string("not given") : models) + ")";
      std::printf("  %-20s skipped: %s\n", method.c_str(), m.skipped.c_str());
      r.methods.push_back(m);
      continue;
    }
    predictor = make_eval_predictor(method, options, model);
    std::vector<double> times(static_cast<size_t>(future));
    const auto t0 = Clock::now();
    for (const TrackWindow& w : windows) {
      for (int k = 0; k < future; ++k) times[static_cast<size_t>(k)] = w.future[static_cast<size_t>(k)].t;
      const Track p = predictor->predict(w.history, times);
      const double c = std::cos(w.history.back().psi), sn = std::sin(w.history.back().psi);
      for (int s = 1; s <= seconds; ++s) {
        const size_t k = static_cast<size_t>(std::lround(s * rate)) - 1;
        const double ex = p[k].x - w.future[k].x, ey = p[k].y - w.future[k].y;
        m.pe[static_cast<size_t>(s - 1)] += std::hypot(ex, ey);
        m.lon[static_cast<size_t>(s - 1)] += std::abs(ex * c + ey * sn);
        m.lon_bias[static_cast<size_t>(s - 1)] += ex * c + ey * sn;
        m.lat[static_cast<size_t>(s - 1)] += std::abs(-ex * sn + ey * c);
      }
    }
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    m.windows = static_cast<int>(windows.size());
    for (std::vector<double>* v : {&m.pe, &m.lon, &m.lat, &m.lon_bias}) {
      for (double& e : *v) e /= m.windows;
    }
    m.us_per_window = secs * 1e6 / m.windows;
    std::printf("  %-20s PE", method.c_str());
    for (int s = 1; s <= seconds; ++s) std::printf("  %d s %.3f", s, m.pe[static_cast<size_t>(s - 1)]);
    std::printf(" m (at %d s: lon %.3f, lat %.3f, lon bias %+.3f)   (%.1f us/window)\n", seconds, m.lon.back(),
                m.lat.back(), m.lon_bias.back(), m.us_per_window);
    std::fflush(stdout);
    r.methods.push_back(m);
  }
  return r;
}

void write_kinematic_reports(const std::string& out, const std::vector<ScenarioResult>& results, int history,
                             double horizon, int stride, const std::string& vehicles) {
  const int seconds = static_cast<int>(std::floor(horizon + 1e-9));
  AtomicOutput csv_file((fs::path(out) / "pe.csv").string()), md_file((fs::path(out) / "pe.md").string());
  std::ostream& csv = csv_file.stream();
  std::ostream& md = md_file.stream();
  csv << "scenario,method,windows";
  for (int s = 1; s <= seconds; ++s) csv << ",pe_" << s << "s";
  for (int s = 1; s <= seconds; ++s) csv << ",lon_" << s << "s";
  for (int s = 1; s <= seconds; ++s) csv << ",lat_" << s << "s";
  for (int s = 1; s <= seconds; ++s) csv << ",lon_bias_" << s << "s";
  csv << ",us_per_window\n";
  md << "Position error PE [m] (mean over test windows; " << vehicles << " vehicles; " << history
     << " observed samples, stride " << stride << ")\n\n| scenario | method | windows |";
  for (int s = 1; s <= seconds; ++s) md << " " << s << " s |";
  md << " lon " << seconds << " s | lat " << seconds << " s | lon bias " << seconds << " s | µs/window |\n|---|---|---|";
  for (int s = 1; s <= seconds; ++s) md << "---|";
  md << "---|---|---|---|\n";
  std::vector<plot::Panel> panels;
  for (const ScenarioResult& r : results) {
    plot::Panel p;
    p.title = r.scenario + " (" + std::to_string(r.methods.empty() ? 0 : r.methods[0].windows) + " windows)";
    p.x_label = "horizon [s]";
    p.y_label = "PE [m]";
    double best_last = INFINITY;
    for (const MethodResult& m : r.methods) {
      if (m.skipped.empty()) best_last = std::min(best_last, m.pe.back());
    }
    for (size_t k = 0; k < r.methods.size(); ++k) {
      const MethodResult& m = r.methods[k];
      if (!m.skipped.empty()) {
        md << "| " << r.scenario << " | " << m.method << " | – | not evaluated: " << m.skipped << " |\n";
        continue;
      }
      char buf[64];
      csv << r.scenario << "," << m.method << "," << m.windows;
      md << "| " << r.scenario << " | " << m.method << " | " << m.windows << " |";
      plot::Series s;
      s.label = m.method;
      s.colour = static_cast<int>(k);
      s.dashed = m.method.find("direct") != std::string::npos && m.method.find("indirect") == std::string::npos;
      for (int t = 1; t <= seconds; ++t) {
        const double e = m.pe[static_cast<size_t>(t - 1)];
        std::snprintf(buf, sizeof buf, "%.4f", e);
        csv << "," << buf;
        md << (t == seconds && e == best_last ? " **" + std::string(buf) + "** |" : " " + std::string(buf) + " |");
        s.x.push_back(t);
        s.y.push_back(e);
      }
      for (const std::vector<double>* v : {&m.lon, &m.lat, &m.lon_bias}) {
        for (double e : *v) {
          std::snprintf(buf, sizeof buf, "%.4f", e);
          csv << "," << buf;
        }
        std::snprintf(buf, sizeof buf, "%.4f", v->back());
        md << " " << buf << " |";
      }
      std::snprintf(buf, sizeof buf, "%.1f", m.us_per_window);
      csv << "," << buf << "\n";
      md << " " << buf << " |\n";
      p.series.push_back(s);
    }
    panels.push_back(p);
  }
  plot::write_png((fs::path(out) / "pe.png").string(), panels, 3);
  csv_file.commit();
  md_file.commit();
}

struct PreRow {
  std::string scenario, model;
  int samples = 0;
  std::vector<double> vm_mse;       ///< per chain step
  std::vector<double> channel_mse;  ///< steps x channels: per chain step and VM channel (their mean is vm_mse[step])
  double k_mse = 0;                 ///< first step
  bool persistence = false;         ///< the persistence baseline's row
};

/// The VM layers' names for the 4-layer observation (DESIGN.md "Observations"), else "channel N".
std::string layer_name(size_t c, size_t channels) {
  static const char* const names[] = {"road", "AVs", "HVs", "mission"};
  return channels == 4 ? names[c] : "channel " + std::to_string(c);
}

double mean_squared_error(const float* a, const float* b, size_t n) {
  double e = 0;
  for (size_t i = 0; i < n; ++i) e += (static_cast<double>(a[i]) - b[i]) * (static_cast<double>(a[i]) - b[i]);
  return e / static_cast<double>(n);
}

/// What a PRE row scores for one sample: the predicted VM of each chain step and the first step's K.
struct PrePrediction {
  std::vector<const float*> vm;  ///< `steps` frames
  const float* k = nullptr;
};
using PrePredictor = std::function<PrePrediction(const SampleRef&, const AgentSequence&)>;

/// PRE of `predict` on every sample of `data` that has `steps` recorded frames after it: VM MSE
/// per chain step against frames t+1..t+steps, per step and VM channel, and the first step's K MSE.
PreRow score_pre(const Dataset& data, int steps, const PrePredictor& predict) {
  PreRow row;
  const size_t ff = data.shape.frame_floats(), kf = data.shape.k_floats();
  const size_t channels = static_cast<size_t>(data.shape.channels), per = ff / channels;
  row.vm_mse.assign(static_cast<size_t>(steps), 0.0);
  row.channel_mse.assign(static_cast<size_t>(steps) * channels, 0.0);
  for (const SampleRef& ref : sample_refs(data)) {
    const AgentSequence& q = data.sequences[static_cast<size_t>(ref.sequence)];
    if (ref.t + steps >= q.frames) continue;
    const PrePrediction p = predict(ref, q);
    for (int m = 0; m < steps; ++m) {
      const size_t sm = static_cast<size_t>(m);
      const float* truth = q.vm.data() + static_cast<size_t>(ref.t + 1 + m) * ff;
      row.vm_mse[sm] += mean_squared_error(p.vm[sm], truth, ff);
      for (size_t c = 0; c < channels; ++c) {
        row.channel_mse[sm * channels + c] += mean_squared_error(p.vm[sm] + c * per, truth + c * per, per);
      }
    }
    row.k_mse += mean_squared_error(p.k, q.k.data() + static_cast<size_t>(ref.t + 1) * kf, kf);
    ++row.samples;
  }
  for (std::vector<double>* v : {&row.vm_mse, &row.channel_mse}) {
    for (double& e : *v) e /= std::max(1, row.samples);
  }
  row.k_mse /= std::max(1, row.samples);
  return row;
}

/// The HPN's chain of `steps` steps from each sample's window, gathered from the dataset as in
/// training.
PreRow evaluate_pre(const Dataset& data, HybridPredictiveNetwork* net, int steps) {
  const size_t ff = data.shape.frame_floats();
  SampleSet buf;
  ChainResult chain;
  return score_pre(data, steps, [&](const SampleRef& ref, const AgentSequence&) {
    gather_samples(data, net->shape().window, &ref, 1, &buf);
    chain = net->predict_chain(buf.vm_in.data(), buf.k_in.data(), steps);
    PrePrediction p;
    for (int m = 0; m < steps; ++m) p.vm.push_back(chain.vm.data() + static_cast<size_t>(m) * ff);
    p.k = chain.k.data();
    return p;
  });
}

/// The baselines on the same samples: persistence (every predicted frame is the current one) or,
/// with `blank`, an empty VM (all zero: how far a prediction that draws nothing is off).
PreRow baseline_pre(const Dataset& data, int steps, bool blank) {
  const size_t ff = data.shape.frame_floats(), kf = data.shape.k_floats();
  const std::vector<float> zeros(std::max(ff, kf), 0.0f);
  PreRow row = score_pre(data, steps, [&](const SampleRef& ref, const AgentSequence& q) {
    PrePrediction p;
    p.vm.assign(static_cast<size_t>(steps), blank ? zeros.data() : q.vm.data() + static_cast<size_t>(ref.t) * ff);
    p.k = blank ? zeros.data() : q.k.data() + static_cast<size_t>(ref.t) * kf;
    return p;
  });
  row.model = blank ? "blank (all-zero VM and K)" : "persistence (next = current)";
  row.persistence = !blank;
  return row;
}

void write_pre_reports(const std::string& out, const std::vector<PreRow>& rows, int steps) {
  AtomicOutput csv_file((fs::path(out) / "pre.csv").string()), md_file((fs::path(out) / "pre.md").string());
  std::ostream& csv = csv_file.stream();
  std::ostream& md = md_file.stream();
  csv << "scenario,model,samples";
  md << "VM prediction error PRE (mean squared error per pixel, test split) along the chain\n\n"
        "| scenario | model | samples |";
  for (int m = 1; m <= steps; ++m) {
    csv << ",vm_mse_step" << m;
    md << " step " << m << " |";
  }
  const size_t channels = rows.empty() ? 0 : rows[0].channel_mse.size() / static_cast<size_t>(steps);
  for (size_t c = 0; c < channels; ++c) md << " step 1 " << layer_name(c, channels) << " |";
  for (int m = 1; m <= steps; ++m) {
    for (size_t c = 0; c < channels; ++c) csv << ",vm_mse_step" << m << "_channel" << c;
  }
  csv << ",k_mse_step1\n";
  md << " K MSE step 1 |\n|---|---|---|";
  for (size_t m = 0; m <= static_cast<size_t>(steps) + channels; ++m) md << "---|";
  md << "\n";
  char buf[64];
  for (const PreRow& r : rows) {
    // the model's label holds commas: quoted (RFC 4180, inner quotes doubled)
    std::string quoted = "\"";
    for (char ch : r.model) quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    csv << r.scenario << "," << quoted << "\"," << r.samples;
    md << "| " << r.scenario << " | " << r.model << " | " << r.samples << " |";
    for (double e : r.vm_mse) {
      std::snprintf(buf, sizeof buf, "%.6f", e);
      csv << "," << buf;
      md << " " << buf << " |";
    }
    for (size_t i = 0; i < r.channel_mse.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.6f", r.channel_mse[i]);
      csv << "," << buf;
      if (i < channels) md << " " << buf << " |";
    }
    std::snprintf(buf, sizeof buf, "%.6f", r.k_mse);
    csv << "," << buf << "\n";
    md << " " << buf << " |\n";
  }
  // Per layer at every chain step; * marks a model's layer error below persistence's (the
  // scenario's persistence row) at that step.
  md << "\nPRE by VM layer at each chain step (* = below persistence at that step and layer)\n\n"
        "| scenario | model | step |";
  for (size_t c = 0; c < channels; ++c) md << " " << layer_name(c, channels) << " |";
  md << " all layers |\n|---|---|---|";
  for (size_t c = 0; c <= channels; ++c) md << "---|";
  md << "\n";
  for (const PreRow& r : rows) {
    const PreRow* base = nullptr;
    for (const PreRow& b : rows) {
      if (b.scenario == r.scenario && b.persistence) base = &b;
    }
    for (int m = 0; m < steps; ++m) {
      const size_t sm = static_cast<size_t>(m);
      md << "| " << r.scenario << " | " << r.model << " | " << m + 1 << " |";
      for (size_t c = 0; c < channels; ++c) {
        const double e = r.channel_mse[sm * channels + c];
        const bool below = base && base != &r && e < base->channel_mse[sm * channels + c];
        std::snprintf(buf, sizeof buf, "%.6f%s", e, below ? "*" : "");
        md << " " << buf << " |";
      }
      const bool below = base && base != &r && r.vm_mse[sm] < base->vm_mse[sm];
      std::snprintf(buf, sizeof buf, "%.6f%s", r.vm_mse[sm], below ? "*" : "");
      md << " " << buf << " |\n";
    }
  }
  csv_file.commit();
  md_file.commit();
}

struct EvalArgs {
  std::string data, out, models, methods, vehicles, config, hpn, hpn_current;
  int history = 11, stride = 5, chain_steps = 4;
  double horizon = 4.0;
  long long max_windows = 0;
  bool pre_only = false;
};

/// --methods (default: every kinematic method), each a kinematic or diagnostic method.
std::vector<std::string> methods_of(const EvalArgs& a) {
  std::vector<std::string> methods = !a.methods.empty() ? cli::split_list(a.methods) : kinematic_method_names();
  for (const std::string& m : methods) {
    const auto& k = kinematic_method_names();
    const auto& d = diagnostic_method_names();
    if (std::find(k.begin(), k.end(), m) == k.end() && std::find(d.begin(), d.end(), m) == d.end()) {
      throw cli::UsageError("--methods: unknown method '" + m + "'");
    }
  }
  return methods;
}

/// The PRE rows of one dataset's test split: persistence, blank, then each HPN.
void add_pre_rows(const std::string& dir, const std::string& scenario,
                  const std::vector<std::unique_ptr<HybridPredictiveNetwork>>& hpns, const std::vector<std::string>& hpn_paths,
                  int chain_steps, std::vector<PreRow>* rows) {
  const Dataset test = load_dataset(dir, "test");
  for (const auto& net : hpns) {
    const HpnShape& s = net->shape();
    if (s.channels != test.shape.channels || s.height != test.shape.height || s.width != test.shape.width ||
        s.k_rows != test.shape.k_rows) {
      throw std::invalid_argument(dir + ": VM/K shape does not match the HPN model's");
    }
  }
  PreRow base = baseline_pre(test, chain_steps, false);
  base.scenario = scenario;
  PreRow blank = baseline_pre(test, chain_steps, true);
  blank.scenario = scenario;
  rows->push_back(base);
  rows->push_back(blank);
  std::printf("%s PRE step 1: persistence %.6f, blank %.6f; %d samples\n", scenario.c_str(), base.vm_mse[0],
              blank.vm_mse[0], base.samples);
  for (size_t i = 0; i < hpns.size(); ++i) {
    PreRow row = evaluate_pre(test, hpns[i].get(), chain_steps);
    row.scenario = scenario;
    const HpnOptions& o = hpns[i]->options();
    char what[192];
    std::snprintf(what, sizeof what, "HPN W %d, latent %d, vehicle weight %g, %s head, floor %g (",
                  hpns[i]->shape().window, hpns[i]->shape().latent, o.vehicle_weight, vm_head_name(o.vm_head),
                  o.vehicle_floor);
    row.model = what + hpn_paths[i] + ")";
    std::printf("%s PRE step 1: %.6f, %s\n", scenario.c_str(), row.vm_mse[0], row.model.c_str());
    rows->push_back(row);
  }
}

int eval(const EvalArgs& a) {
  const std::vector<std::string> dirs = cli::split_list(a.data);
  if (dirs.empty()) throw cli::UsageError("--data needs at least one dataset directory");
  const std::vector<std::string> methods = methods_of(a);
  const int history = a.history;
  const double horizon = a.horizon;
  const int stride = a.stride;
  const long long max_windows = a.max_windows;
  const int chain_steps = a.chain_steps;
  const std::string& vehicles = a.vehicles;
  if (a.pre_only && a.hpn.empty() && a.hpn_current.empty()) {
    throw cli::UsageError("--pre-only needs --hpn or --hpn-current");
  }
  PredictorOptions options;
  if (!a.config.empty()) {
    const nlohmann::json cfg = cli::load_config(a.config);
    options = read_predictor_options(ConfigSection(&cfg, a.config));
  }
  // Load the HPNs before the long kinematic part: a bad path fails at once.
  // --hpn's models (any number), then --hpn-current's.
  std::vector<std::string> hpn_paths = cli::split_list(a.hpn);
  if (!a.hpn_current.empty()) hpn_paths.push_back(a.hpn_current);
  std::vector<std::unique_ptr<HybridPredictiveNetwork>> hpns;
  for (const std::string& path : hpn_paths) hpns.push_back(HybridPredictiveNetwork::load(path));
  fs::create_directories(a.out);
  const std::string& models = a.models;
  const auto t0 = Clock::now();
  std::vector<std::string> scenarios;
  if (!a.pre_only) {
    std::vector<ScenarioResult> results;
    for (const std::string& dir : dirs) {
      results.push_back(evaluate_kinematics(dir, methods, options, models, history, horizon, stride, vehicles, max_windows));
      scenarios.push_back(results.back().scenario);
    }
    write_kinematic_reports(a.out, results, history, horizon, stride, vehicles);
    std::printf("wrote %s/pe.csv, pe.md, pe.png (%.1f s)\n", a.out.c_str(),
                std::chrono::duration<double>(Clock::now() - t0).count());
  } else {
    for (const std::string& dir : dirs) {
      scenarios.push_back(load_json_file((fs::path(dir) / "index.json").string()).at("scenario").get<std::string>());
    }
  }
  if (!hpns.empty()) {
    std::vector<PreRow> rows;
    for (size_t d = 0; d < dirs.size(); ++d) add_pre_rows(dirs[d], scenarios[d], hpns, hpn_paths, chain_steps, &rows);
    write_pre_reports(a.out, rows, chain_steps);
    std::printf("wrote %s/pre.csv, pre.md\n", a.out.c_str());
  }
  return 0;
}

}  // namespace

CommandRun add_eval(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  auto* c = app.add_subcommand("eval", "position error PE of the kinematic methods, PRE of the HPN chain");
  c->footer(
      "Position error PE [m] at each whole second up to SECONDS of the eight kinematic methods on each\n"
      "dataset's test split (windows of H samples every S), with its longitudinal and lateral parts:\n"
      "OUTDIR/pe.csv, pe.md, pe.png. Diagnostic methods (only when named): gp-indirect-hold-psi,\n"
      "gp-indirect-hold-v. lstm/ae models are looked up as MODELS/SCENARIO/METHOD, then MODELS/METHOD\n"
      "(skipped when absent). With --hpn (one or more models, comma-separated) and/or --hpn-current\n"
      "(one more model, e.g. window 1): the VM prediction error PRE along a chain of M steps against the\n"
      "persistence and blank (all-zero) baselines, in total and per VM layer at every step:\n"
      "OUTDIR/pre.csv, pre.md. --pre-only skips the PE part.");
  add_data_option(*c, a->data, true);
  c->add_option("--out", a->out, "report folder")->required()->type_name("OUTDIR");
  c->add_option("--models", a->models, "folder of lstm/ae models (train-kinematic)")->type_name("MODELS");
  c->add_option("--methods", a->methods, "methods to evaluate, default: the eight kinematic ones")->type_name("M1,M2,...");
  cli::add_integer(*c, "--history", a->history, 2, 10000, "observed samples per window H");
  cli::add_number(*c, "--horizon", a->horizon, 0.1, 60, "prediction horizon [s]");
  cli::add_integer(*c, "--stride", a->stride, 1, 10000, "samples between windows S");
  add_vehicles_option(*c, a->vehicles);
  cli::add_integer(*c, "--max-windows", a->max_windows, 0, 1000000000, "windows per dataset, 0: all");
  cli::add_config(*c, a->config, false, "GP options (JSON), e.g. from fit-gp");
  c->add_option("--hpn", a->hpn, "HPN models (train)")->type_name("MODEL[,MODEL...]");
  c->add_option("--hpn-current", a->hpn_current, "one more HPN, e.g. with window 1 (train)")->type_name("MODEL");
  c->add_flag("--pre-only", a->pre_only, "only PRE of the HPN models (no PE)");
  cli::add_integer(*c, "--chain-steps", a->chain_steps, 1, 64, "PRE chain steps M");
  return [a] { return eval(*a); };
}

}  // namespace foresight::predictor
