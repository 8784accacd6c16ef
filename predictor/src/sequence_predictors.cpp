#include "foresight/predictor/sequence_predictors.hpp"

#include "foresight/common/config.hpp"
#include "foresight/common/random.hpp"

#include "model_file.hpp"
#include "predict_common.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>

namespace foresight::predictor {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMinStd = 1e-6;         ///< a channel with a smaller std keeps std 1 (constant feature)
constexpr int64_t kForwardChunk = 4096;  ///< windows per batched forward in evaluation
constexpr const char* kFormat = "foresight-kinematic-net";
constexpr int kVersion = 1;

const std::vector<std::string>& sequence_methods() {
  static const std::vector<std::string> names{"lstm-direct", "lstm-indirect", "ae-direct", "ae-indirect"};
  return names;
}

/// Angle difference wrapped to [-pi, pi] [rad].
double wrap(double d) { return d - 2.0 * kPi * std::round(d / (2.0 * kPi)); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

/// The network: LSTM encoder + FC head, or the MLP autoencoder; x is B x H x C (standardised),
/// the result B x F*2 (standardised).
struct SequenceNet : torch::nn::Module {
  SequenceNet(const SequenceNetOptions& o, int64_t in_channels, bool use_lstm) : lstm_arch(use_lstm) {
    const int64_t out = 2LL * o.future;
    if (lstm_arch) {
      lstm = register_module(
          "lstm", torch::nn::LSTM(torch::nn::LSTMOptions(in_channels, o.lstm_hidden).num_layers(1).batch_first(true)));
      fc1 = register_module("fc1", torch::nn::Linear(o.lstm_hidden, o.fc_hidden));
      fc2 = register_module("fc2", torch::nn::Linear(o.fc_hidden, out));
    } else {
      enc1 = register_module("enc1", torch::nn::Linear(in_channels * o.history, o.ae_hidden));
      enc2 = register_module("enc2", torch::nn::Linear(o.ae_hidden, o.ae_latent));
      dec1 = register_module("dec1", torch::nn::Linear(o.ae_latent, o.ae_hidden));
      dec2 = register_module("dec2", torch::nn::Linear(o.ae_hidden, out));
    }
  }

  torch::Tensor forward(const torch::Tensor& x) {
    if (lstm_arch) {
      auto result = lstm->forward(x);
      torch::Tensor h = std::get<0>(std::get<1>(result)).squeeze(0);  // final hidden state, B x hidden
      return fc2->forward(torch::relu(fc1->forward(h)));
    }
    auto z = torch::relu(enc1->forward(x.flatten(1)));
    z = torch::relu(enc2->forward(z));
    z = torch::relu(dec1->forward(z));
    return dec2->forward(z);
  }

  bool lstm_arch;
  torch::nn::LSTM lstm{nullptr};
  torch::nn::Linear fc1{nullptr}, fc2{nullptr}, enc1{nullptr}, enc2{nullptr}, dec1{nullptr}, dec2{nullptr};
};

void check_options(const SequenceNetOptions& o) {
  if (!is_sequence_method(o.method)) {
    throw std::invalid_argument("sequence predictor: unknown method '" + o.method +
                                "' (known: lstm-direct, lstm-indirect, ae-direct, ae-indirect)");
  }
  if (o.history < 2 || o.future < 1 || o.lstm_hidden < 1 || o.fc_hidden < 1 || o.ae_hidden < 1 || o.ae_latent < 1) {
    throw std::invalid_argument(o.method +
                                ": needs history >= 2 and future, hidden and latent sizes >= 1 (got history " +
                                std::to_string(o.history) + ", future " + std::to_string(o.future) + ")");
  }
  if (!(o.dt >= 0.0) || !std::isfinite(o.dt)) {
    throw std::invalid_argument(o.method + ": dt must be a positive number of seconds (or 0: from the data), got " +
                                num(o.dt));
  }
  if (o.speed_input && o.method.find("indirect") != std::string::npos) {
    throw std::invalid_argument(o.method + ": speed_input is for the direct methods (indirect inputs are v and psi)");
  }
}

}  // namespace

bool is_sequence_method(const std::string& method) {
  const auto& m = sequence_methods();
  return std::find(m.begin(), m.end(), method) != m.end();
}

DisplacementErrors displacement_errors(const std::vector<TrackWindow>& windows, const std::vector<Track>& predicted) {
  if (windows.size() != predicted.size()) {
    throw std::invalid_argument("displacement_errors: " + std::to_string(predicted.size()) + " predictions for " +
                                std::to_string(windows.size()) + " windows");
  }
  DisplacementErrors e;
  if (windows.empty()) return {kNaN, kNaN};
  size_t steps = 0;
  for (size_t i = 0; i < windows.size(); ++i) {
    const Track& p = predicted[i];
    const Track& f = windows[i].future;
    if (p.empty() || f.size() < p.size()) {
      throw std::invalid_argument("displacement_errors: window " + std::to_string(i) + " has " +
                                  std::to_string(f.size()) + " future samples for " + std::to_string(p.size()) +
                                  " predicted ones");
    }
    for (size_t k = 0; k < p.size(); ++k) {
      const double d = std::hypot(p[k].x - f[k].x, p[k].y - f[k].y);
      e.mean_error += d;
      if (k + 1 == p.size()) e.final_error += d;
    }
    steps += p.size();
  }
  e.final_error /= static_cast<double>(windows.size());
  e.mean_error /= static_cast<double>(steps);
  return e;
}

struct SequencePredictor::Impl {
  Impl(const SequenceNetOptions& o, std::optional<uint64_t> seed) : options(o) {
    check_options(o);
    direct = o.method.find("indirect") == std::string::npos;
    use_lstm = o.method.rfind("lstm", 0) == 0;
    in_channels = (direct && o.speed_input) ? 3 : 2;
    if (seed) torch::manual_seed(*seed);
    net = std::make_shared<SequenceNet>(o, in_channels, use_lstm);
  }

  bool ready() const { return options.dt > 0.0 && !in_mean.empty(); }

  void require_ready() const {
    if (!ready()) {
      throw std::logic_error(options.method +
                             ": the model has no sampling interval or normalisation yet: train() or load() it first");
    }
  }

  /// Throws unless the n samples from s are at interval dt (1e-6 relative). `what` names the
  /// samples in the message ("the track", "window 12").
  void check_interval(const KinematicState* s, size_t n, const std::string& what) const {
    for (size_t i = 1; i < n; ++i) {
      const double d = s[i].t - s[i - 1].t;
      if (!(std::abs(d - options.dt) <= kUniformTolerance * options.dt)) {
        throw std::invalid_argument(options.method + ": " + what + "'s sampling interval " + num(d) +
                                    " s differs from the model's dt " + num(options.dt) +
                                    " s (relative tolerance 1e-6); use data sampled at the model's interval or a "
                                    "model trained at this one");
      }
    }
  }

  /// The last `history` samples of h (checked: count and interval).
  const KinematicState* history_of(const Track& h, const std::string& what) const {
    const size_t hn = static_cast<size_t>(options.history);
    if (h.size() < hn) {
      throw std::invalid_argument(options.method + ": " + what + " has " + std::to_string(h.size()) +
                                  " samples, the model needs at least history = " + std::to_string(hn));
    }
    const KinematicState* s = h.data() + (h.size() - hn);
    check_interval(s, hn, what);
    return s;
  }

  /// Raw (not standardised) input features of the H samples from s into out (H x C, row-major).
  void raw_inputs(const KinematicState* s, double* out) const {
    const int hn = options.history;
    const KinematicState& last = s[hn - 1];
    const double c = std::cos(last.psi), sn = std::sin(last.psi);
    if (direct) {
      for (int i = 0; i < hn; ++i) {
        const double ex = s[i].x - last.x, ey = s[i].y - last.y;
        double* r = out + i * in_channels;
        r[0] = c * ex + sn * ey;
        r[1] = -sn * ex + c * ey;
        if (in_channels == 3) r[2] = s[i].v;
      }
    } else {
      // Heading offsets unwrapped backwards from the last sample (offset 0).
      double offset = 0.0;
      for (int i = hn - 1; i >= 0; --i) {
        if (i < hn - 1) offset += wrap(s[i].psi - s[i + 1].psi);
        out[i * 2] = s[i].v;
        out[i * 2 + 1] = offset;
      }
    }
  }

  /// Raw targets of the F future samples f after the last history sample `last` (F x 2).
  void raw_targets(const KinematicState& last, const KinematicState* f, double* out) const {
    const double c = std::cos(last.psi), sn = std::sin(last.psi);
    double offset = 0.0, prev_psi = last.psi;
    for (int k = 0; k < options.future; ++k) {
      if (direct) {
        const double ex = f[k].x - last.x, ey = f[k].y - last.y;
        out[2 * k] = c * ex + sn * ey;
        out[2 * k + 1] = -sn * ex + c * ey;
      } else {
        offset += wrap(f[k].psi - prev_psi);
        prev_psi = f[k].psi;
        out[2 * k] = f[k].v;
        out[2 * k + 1] = offset;
      }
    }
  }

  /// Standardised inputs of `histories` (pointers to their H used samples): B x H x C.
  torch::Tensor inputs(const std::vector<const KinematicState*>& histories) const {
    const int64_t b = static_cast<int64_t>(histories.size());
    const int64_t per = static_cast<int64_t>(options.history) * in_channels;
    torch::Tensor x = torch::empty({b, options.history, in_channels}, torch::kFloat32);
    float* p = x.data_ptr<float>();
    std::vector<double> raw(static_cast<size_t>(per));
    for (int64_t i = 0; i < b; ++i) {
      raw_inputs(histories[static_cast<size_t>(i)], raw.data());
      for (int64_t j = 0; j < per; ++j) {
        const size_t ch = static_cast<size_t>(j % in_channels);
        p[i * per + j] = static_cast<float>((raw[static_cast<size_t>(j)] - in_mean[ch]) / in_std[ch]);
      }
    }
    return x;
  }

  /// Standardised targets of the windows: B x F*2.
  torch::Tensor targets(const std::vector<TrackWindow>& windows) const {
    const int64_t per = 2LL * options.future;
    torch::Tensor y = torch::empty({static_cast<int64_t>(windows.size()), per}, torch::kFloat32);
    float* p = y.data_ptr<float>();
    std::vector<double> raw(static_cast<size_t>(per));
    for (size_t i = 0; i < windows.size(); ++i) {
      raw_targets(windows[i].history.back(), windows[i].future.data(), raw.data());
      for (int64_t j = 0; j < per; ++j) {
        const size_t ch = static_cast<size_t>(j % 2);
        p[static_cast<int64_t>(i) * per + j] =
            static_cast<float>((raw[static_cast<size_t>(j)] - out_mean[ch]) / out_std[ch]);
      }
    }
    return y;
  }

  /// Checks a training/validation window (history and future long enough, all at dt) and returns
  /// its H used history samples.
  const KinematicState* check_window(const TrackWindow& w, size_t index, const char* set) const {
    const std::string what = std::string(set) + " window " + std::to_string(index);
    const KinematicState* s = history_of(w.history, what);
    if (w.future.size() < static_cast<size_t>(options.future)) {
      throw std::invalid_argument(options.method + ": " + what + " has " + std::to_string(w.future.size()) +
                                  " future samples, the model predicts future = " + std::to_string(options.future));
    }
    const KinematicState pair[2] = {w.history.back(), w.future.front()};
    check_interval(pair, 2, what);
    check_interval(w.future.data(), static_cast<size_t>(options.future), what);
    return s;
  }

  std::vector<const KinematicState*> checked_windows(const std::vector<TrackWindow>& windows, const char* set) const {
    std::vector<const KinematicState*> h;
    h.reserve(windows.size());
    for (size_t i = 0; i < windows.size(); ++i) h.push_back(check_window(windows[i], i, set));
    return h;
  }

  void fit_normalization(const std::vector<TrackWindow>& windows) {
    if (windows.empty()) throw std::invalid_argument(options.method + ": no windows to fit the normalisation on");
    if (options.dt <= 0.0) {
      const Track& h = windows.front().history;
      const size_t hn = static_cast<size_t>(options.history);
      if (h.size() < hn) {
        throw std::invalid_argument(options.method + ": training window 0 has " + std::to_string(h.size()) +
                                    " samples, the model needs at least history = " + std::to_string(hn));
      }
      options.dt = (h.back().t - h[h.size() - hn].t) / static_cast<double>(hn - 1);
      if (!(options.dt > 0.0))
        throw std::invalid_argument(options.method + ": training window 0: times do not increase");
    }
    const std::vector<const KinematicState*> hist = checked_windows(windows, "training");
    const size_t ci = static_cast<size_t>(in_channels);
    std::vector<double> sum_in(ci, 0.0), sq_in(ci, 0.0), sum_out(2, 0.0), sq_out(2, 0.0);
    std::vector<double> raw_in(static_cast<size_t>(options.history) * ci),
        raw_out(2 * static_cast<size_t>(options.future));
    for (size_t i = 0; i < windows.size(); ++i) {
      raw_inputs(hist[i], raw_in.data());
      raw_targets(windows[i].history.back(), windows[i].future.data(), raw_out.data());
      for (size_t j = 0; j < raw_in.size(); ++j) {
        sum_in[j % ci] += raw_in[j];
        sq_in[j % ci] += raw_in[j] * raw_in[j];
      }
      for (size_t j = 0; j < raw_out.size(); ++j) {
        sum_out[j % 2] += raw_out[j];
        sq_out[j % 2] += raw_out[j] * raw_out[j];
      }
    }
    auto finish = [](const std::vector<double>& sum, const std::vector<double>& sq, double n, std::vector<double>* mean,
                     std::vector<double>* sd) {
      mean->resize(sum.size());
      sd->resize(sum.size());
      for (size_t c = 0; c < sum.size(); ++c) {
        (*mean)[c] = sum[c] / n;
        const double var = std::max(0.0, sq[c] / n - (*mean)[c] * (*mean)[c]);
        (*sd)[c] = std::sqrt(var) < kMinStd ? 1.0 : std::sqrt(var);
      }
    };
    const double n = static_cast<double>(windows.size());
    finish(sum_in, sq_in, n * options.history, &in_mean, &in_std);
    finish(sum_out, sq_out, n * options.future, &out_mean, &out_std);
  }

  /// Standardised outputs for the histories, in chunks, without gradient: B x F*2.
  torch::Tensor forward_all(const std::vector<const KinematicState*>& hist) {
    torch::NoGradGuard ng;
    net->eval();
    const int64_t b = static_cast<int64_t>(hist.size());
    torch::Tensor y = torch::empty({b, 2LL * options.future}, torch::kFloat32);
    for (int64_t begin = 0; begin < b; begin += kForwardChunk) {
      const int64_t end = std::min(b, begin + kForwardChunk);
      std::vector<const KinematicState*> part(hist.begin() + begin, hist.begin() + end);
      y.slice(0, begin, end).copy_(net->forward(inputs(part)));
    }
    return y;
  }

  /// The F grid states after the history ending at `last` from one row of standardised outputs.
  Track decode(const KinematicState& last, const float* y) const {
    const size_t f = static_cast<size_t>(options.future);
    std::vector<double> times(f), a(f), b(f);
    const double c = std::cos(last.psi), sn = std::sin(last.psi);
    for (size_t k = 0; k < f; ++k) {
      times[k] = last.t + static_cast<double>(k + 1) * options.dt;
      const double u = y[2 * k] * out_std[0] + out_mean[0];
      const double w = y[2 * k + 1] * out_std[1] + out_mean[1];
      if (direct) {
        a[k] = last.x + c * u - sn * w;  // back to world coordinates
        b[k] = last.y + sn * u + c * w;
      } else {
        a[k] = u;             // v [m/s]
        b[k] = last.psi + w;  // psi [rad], on the last observation's branch
      }
    }
    return direct ? rows_from_positions(last, times, a.data(), b.data())
                  : integrate_forward_euler(last, times, a.data(), b.data());
  }

  std::vector<Track> decode_all(const std::vector<const KinematicState*>& hist, const torch::Tensor& y) const {
    std::vector<Track> out;
    out.reserve(hist.size());
    const torch::Tensor yc = y.contiguous();
    const float* p = yc.data_ptr<float>();
    for (size_t i = 0; i < hist.size(); ++i) {
      out.push_back(decode(hist[i][options.history - 1], p + static_cast<int64_t>(i) * 2 * options.future));
    }
    return out;
  }

  SequenceNetOptions options;
  bool direct = true, use_lstm = true;
  int64_t in_channels = 2;
  std::vector<double> in_mean, in_std, out_mean, out_std;  ///< per channel
  std::shared_ptr<SequenceNet> net;
  std::unique_ptr<torch::optim::Adam> optimizer;
  double optimizer_lr = 0.0;
};

SequencePredictor::SequencePredictor(const SequenceNetOptions& options, uint64_t seed)
    : impl_(std::make_unique<Impl>(options, seed)) {}
SequencePredictor::SequencePredictor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SequencePredictor::~SequencePredictor() = default;

const char* SequencePredictor::name() const { return impl_->options.method.c_str(); }
const SequenceNetOptions& SequencePredictor::options() const { return impl_->options; }
bool SequencePredictor::ready() const { return impl_->ready(); }
double SequencePredictor::horizon() const { return impl_->options.future * impl_->options.dt; }

int64_t SequencePredictor::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : impl_->net->parameters()) n += p.numel();
  return n;
}

void SequencePredictor::fit_normalization(const std::vector<TrackWindow>& windows) {
  impl_->fit_normalization(windows);
}

double SequencePredictor::evaluate_loss(const std::vector<TrackWindow>& windows) {
  impl_->require_ready();
  if (windows.empty()) return kNaN;
  const auto hist = impl_->checked_windows(windows, "evaluation");
  return torch::mse_loss(impl_->forward_all(hist), impl_->targets(windows)).item<double>();
}

std::vector<SequenceEpochRecord> SequencePredictor::train(
    const std::vector<TrackWindow>& train, const std::vector<TrackWindow>& validation,
    const SequenceTrainOptions& options, const std::function<void(const SequenceEpochRecord&)>& on_epoch) {
  Impl& m = *impl_;
  if (options.epochs < 0 || options.batch < 1 || !(options.learning_rate > 0.0)) {
    throw std::invalid_argument(m.options.method +
                                ": training needs epochs >= 0, batch >= 1 and a positive learning rate");
  }
  if (train.empty()) throw std::invalid_argument(m.options.method + ": no training windows");
  if (!m.ready()) m.fit_normalization(train);
  const auto train_hist = m.checked_windows(train, "training");
  const auto val_hist = m.checked_windows(validation, "validation");
  // Features once: N x H x C inputs and N x F*2 targets, both standardised.
  const torch::Tensor x = m.inputs(train_hist), y = m.targets(train);
  const torch::Tensor xv = validation.empty() ? torch::Tensor() : m.inputs(val_hist);
  const torch::Tensor yv = validation.empty() ? torch::Tensor() : m.targets(validation);
  if (!m.optimizer || m.optimizer_lr != options.learning_rate) {
    m.optimizer =
        std::make_unique<torch::optim::Adam>(m.net->parameters(), torch::optim::AdamOptions(options.learning_rate));
    m.optimizer_lr = options.learning_rate;
  }
  RandomStream rng(options.seed, 5);
  std::vector<int64_t> order(train.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<SequenceEpochRecord> records;
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = order.size(); i > 1; --i) {
      std::swap(order[i - 1], order[static_cast<size_t>(rng.integer(static_cast<int>(i)))]);
    }
    m.net->train();
    double sum = 0.0;
    for (size_t b = 0; b < order.size(); b += static_cast<size_t>(options.batch)) {
      const size_t e = std::min(order.size(), b + static_cast<size_t>(options.batch));
      const torch::Tensor idx = torch::from_blob(order.data() + b, {static_cast<int64_t>(e - b)}, torch::kInt64);
      m.optimizer->zero_grad();
      const torch::Tensor loss = torch::mse_loss(m.net->forward(x.index_select(0, idx)), y.index_select(0, idx));
      loss.backward();
      m.optimizer->step();
      sum += loss.item<double>() * static_cast<double>(e - b);
    }
    SequenceEpochRecord r;
    r.epoch = epoch;
    r.train_loss = sum / static_cast<double>(order.size());
    r.validation_loss = r.validation_final_error = r.validation_mean_error = kNaN;
    if (!validation.empty()) {
      torch::Tensor out;
      {
        torch::NoGradGuard ng;
        m.net->eval();
        out = torch::empty_like(yv);
        for (int64_t begin = 0; begin < xv.size(0); begin += kForwardChunk) {
          const int64_t end = std::min<int64_t>(xv.size(0), begin + kForwardChunk);
          out.slice(0, begin, end).copy_(m.net->forward(xv.slice(0, begin, end)));
        }
      }
      r.validation_loss = torch::mse_loss(out, yv).item<double>();
      const DisplacementErrors d = displacement_errors(validation, m.decode_all(val_hist, out));
      r.validation_final_error = d.final_error;
      r.validation_mean_error = d.mean_error;
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    records.push_back(r);
    if (on_epoch) on_epoch(r);
  }
  return records;
}

Track SequencePredictor::predict(const Track& track, const std::vector<double>& times) {
  Impl& m = *impl_;
  m.require_ready();
  check_predict_inputs(name(), track, times);
  const KinematicState* s = m.history_of(track, "the track");
  const KinematicState& last = track.back();
  const double horizon_s = m.options.future * m.options.dt;
  for (double t : times) {
    if (t - last.t > horizon_s * (1.0 + 1e-9)) {
      throw std::invalid_argument(m.options.method + ": time " + num(t) + " s is " + num(t - last.t) +
                                  " s after the last sample, beyond the model's horizon of " + num(horizon_s) +
                                  " s (future " + std::to_string(m.options.future) + " x dt " + num(m.options.dt) +
                                  " s)");
    }
  }
  torch::Tensor y;
  {
    torch::NoGradGuard ng;
    m.net->eval();
    y = m.net->forward(m.inputs({s})).contiguous();
  }
  const Track grid = m.decode(last, y.data_ptr<float>());
  // Linear interpolation between grid points k and k + 1 (k = 0: the last observation).
  Track out;
  out.reserve(times.size());
  for (double t : times) {
    double u = (t - last.t) / m.options.dt;
    if (std::abs(u - std::round(u)) < 1e-9) u = std::round(u);  // on the grid: that state exactly
    const int k = std::clamp(static_cast<int>(std::floor(u)), 0, m.options.future - 1);
    const double w = std::min(1.0, u - k);
    const KinematicState& a = k == 0 ? last : grid[static_cast<size_t>(k - 1)];
    const KinematicState& b = grid[static_cast<size_t>(k)];
    KinematicState r;
    r.t = t;
    r.x = (1.0 - w) * a.x + w * b.x;
    r.y = (1.0 - w) * a.y + w * b.y;
    r.v = (1.0 - w) * a.v + w * b.v;
    r.psi = w == 1.0 ? b.psi : a.psi + w * wrap(b.psi - a.psi);
    out.push_back(r);
  }
  return out;
}

std::vector<Track> SequencePredictor::predict_windows(const std::vector<TrackWindow>& windows) {
  impl_->require_ready();
  std::vector<const KinematicState*> hist;
  hist.reserve(windows.size());
  for (size_t i = 0; i < windows.size(); ++i)
    hist.push_back(impl_->history_of(windows[i].history, "window " + std::to_string(i)));
  if (hist.empty()) return {};
  return impl_->decode_all(hist, impl_->forward_all(hist));
}

void SequencePredictor::save(const std::string& path) const {
  const Impl& m = *impl_;
  m.require_ready();
  nlohmann::json sums;
  try {
    torch::serialize::OutputArchive archive;
    m.net->save(archive);
    sums = save_archive(archive, path);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": cannot write the model weights: " + e.what_without_backtrace());
  }
  const SequenceNetOptions& o = m.options;
  nlohmann::json meta{{"format", kFormat},
                            {"version", kVersion},
                            {"method", o.method},
                            {"dt", o.dt},
                            {"history", o.history},
                            {"future", o.future},
                            {"speed_input", o.speed_input},
                            {"lstm_hidden", o.lstm_hidden},
                            {"fc_hidden", o.fc_hidden},
                            {"ae_hidden", o.ae_hidden},
                            {"ae_latent", o.ae_latent},
                            {"input_mean", m.in_mean},
                            {"input_std", m.in_std},
                            {"output_mean", m.out_mean},
                            {"output_std", m.out_std}};
  meta.update(sums);
  save_model_meta(meta, path);
}

std::unique_ptr<SequencePredictor> SequencePredictor::load(const std::string& path) {
  const std::string meta_path = path + ".json";
  const nlohmann::json meta = load_json_file(meta_path);  // ConfigError (a runtime_error) naming the file
  SequenceNetOptions o;
  std::vector<double> in_mean, in_std, out_mean, out_std;
  try {
    const std::string format = meta.at("format").get<std::string>();
    if (format != kFormat) {
      throw std::runtime_error(meta_path + ": format '" + format + "' is not '" + kFormat +
                               "' (not a kinematic network model)");
    }
    const int version = meta.at("version").get<int>();
    if (version != kVersion) {
      throw std::runtime_error(meta_path + ": version " + std::to_string(version) + " is not supported (expected " +
                               std::to_string(kVersion) + ")");
    }
    o.method = meta.at("method").get<std::string>();
    o.dt = meta.at("dt").get<double>();
    o.history = meta.at("history").get<int>();
    o.future = meta.at("future").get<int>();
    o.speed_input = meta.at("speed_input").get<bool>();
    o.lstm_hidden = meta.at("lstm_hidden").get<int>();
    o.fc_hidden = meta.at("fc_hidden").get<int>();
    o.ae_hidden = meta.at("ae_hidden").get<int>();
    o.ae_latent = meta.at("ae_latent").get<int>();
    in_mean = meta.at("input_mean").get<std::vector<double>>();
    in_std = meta.at("input_std").get<std::vector<double>>();
    out_mean = meta.at("output_mean").get<std::vector<double>>();
    out_std = meta.at("output_std").get<std::vector<double>>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(meta_path + ": " + e.what());
  }
  std::unique_ptr<Impl> impl;
  try {
    impl = std::make_unique<Impl>(o, std::nullopt);  // no reseeding: the weights come from the file
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(meta_path + ": " + e.what());
  }
  auto positive = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double s) { return std::isfinite(s) && s > 0.0; });
  };
  if (!(o.dt > 0.0) || in_mean.size() != static_cast<size_t>(impl->in_channels) || in_std.size() != in_mean.size() ||
      out_mean.size() != 2 || out_std.size() != 2 || !positive(in_std) || !positive(out_std)) {
    throw std::runtime_error(meta_path + ": dt or normalisation statistics missing or inconsistent (expected " +
                             std::to_string(impl->in_channels) + " input and 2 output channels, positive std)");
  }
  impl->in_mean = in_mean;
  impl->in_std = in_std;
  impl->out_mean = out_mean;
  impl->out_std = out_std;
  // InputArchive replaces a parameter whose stored shape differs instead of failing: compare.
  std::vector<std::vector<int64_t>> expected;
  for (const auto& p : impl->net->parameters()) expected.push_back(p.sizes().vec());
  check_archive(meta, path);
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    impl->net->load(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": cannot load the " + o.method + " weights: " + e.what_without_backtrace());
  }
  size_t i = 0;
  for (const auto& p : impl->net->parameters()) {
    if (p.sizes().vec() != expected[i++]) {
      throw std::runtime_error(path + ": the weights do not match the sizes in " + meta_path);
    }
  }
  return std::unique_ptr<SequencePredictor>(new SequencePredictor(std::move(impl)));
}

std::unique_ptr<KinematicPredictor> make_any_kinematic_predictor(const std::string& method,
                                                                 const PredictorOptions& options,
                                                                 const std::string& model_path) {
  if (!is_sequence_method(method)) return make_kinematic_predictor(method, options);
  if (model_path.empty()) {
    throw std::invalid_argument("method '" + method +
                                "' needs a trained model (--model MODEL); train one with "
                                "'foresight-predict train-kinematic --data DIR --method " +
                                method + " --out MODEL'");
  }
  std::unique_ptr<SequencePredictor> p = SequencePredictor::load(model_path);
  if (p->options().method != method) {
    throw std::invalid_argument(model_path + " is a '" + p->options().method + "' model, not '" + method + "'");
  }
  return p;
}

}  // namespace foresight::predictor
