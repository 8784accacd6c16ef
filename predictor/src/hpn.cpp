#include "foresight/predictor/hpn.hpp"

#include "model_file.hpp"

#include "foresight/common/config.hpp"

#include <torch/torch.h>

#include <c10/core/InferenceMode.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace foresight::predictor {

namespace {

int conv_out(int n) { return (n + 2 - 3) / 2 + 1; }  // kernel 3, stride 2, padding 1

struct HpnNet : torch::nn::Module {
  HpnNet(const HpnShape& s, VmHead vm_head, double vehicle_floor)
      : shape(s),
        head(s.channels == 1 && vm_head == VmHead::kResidualVehicles ? VmHead::kSigmoid : vm_head),
        floor(vehicle_floor) {
    h1 = s.height;
    w1 = s.width;
    h2 = conv_out(h1), w2 = conv_out(w1);
    h3 = conv_out(h2), w3 = conv_out(w2);
    h4 = conv_out(h3), w4 = conv_out(w3);
    const int64_t m1 = s.maps, m2 = 2LL * s.maps;  // the paper: 32, 64, 64 (maps = 32)
    flat = m2 * h4 * w4;
    const int64_t in_c = static_cast<int64_t>(s.channels) * s.window;
    const int64_t k_in = static_cast<int64_t>(s.k_floats()) * s.window;
    auto conv = [](int64_t i, int64_t o) { return torch::nn::Conv2dOptions(i, o, 3).stride(2).padding(1); };
    auto deconv = [](int64_t i, int64_t o) {
      return torch::nn::ConvTranspose2dOptions(i, o, 3).stride(2).padding(1);
    };
    c1 = register_module("c1", torch::nn::Conv2d(conv(in_c, m1)));
    c2 = register_module("c2", torch::nn::Conv2d(conv(m1, m2)));
    c3 = register_module("c3", torch::nn::Conv2d(conv(m2, m2)));
    k1 = register_module("k1", torch::nn::Linear(k_in, 128));
    k2 = register_module("k2", torch::nn::Linear(128, 128));
    k3 = register_module("k3", torch::nn::Linear(128, flat));
    enc = register_module("enc", torch::nn::Linear(flat, s.latent));
    dec = register_module("dec", torch::nn::Linear(s.latent, flat));
    d3 = register_module("d3", torch::nn::ConvTranspose2d(deconv(m2, m2)));
    d2 = register_module("d2", torch::nn::ConvTranspose2d(deconv(m2, m1)));
    d1 = register_module("d1", torch::nn::ConvTranspose2d(deconv(m1, s.channels)));
    kd1 = register_module("kd1", torch::nn::Linear(s.latent, 128));
    kd2 = register_module("kd2", torch::nn::Linear(128, 128));
    kd3 = register_module("kd3", torch::nn::Linear(128, static_cast<int64_t>(s.k_floats())));
    if (head != VmHead::kSigmoid) {
      // The change D starts at exactly 0 on the residual layers: the untrained HPN is the
      // persistence baseline there (ConvTranspose2d's weight is in x out x 3 x 3).
      const int64_t first = head == VmHead::kResidual ? 0 : 1;
      torch::NoGradGuard ng;
      d1->weight.slice(1, first).zero_();
      d1->bias.slice(0, first).zero_();
    }
  }

  // vm: B x (window*C) x H x W, k: B x (window*rows*5). Returns VM_{t+1} in [0, 1] and K_{t+1}.
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& vm, const torch::Tensor& k) {
    const int64_t b = vm.size(0);
    auto x = torch::relu(c1->forward(vm));
    x = torch::relu(c2->forward(x));
    x = torch::relu(c3->forward(x)).reshape({b, flat});
    auto y = torch::relu(k1->forward(k));
    y = torch::relu(k2->forward(y));
    y = k3->forward(y);
    // The GP-indirect correction of K (DESIGN.md "Prediction") is not applied here but on the
    // output K_{t+1}, in predict_chain: the paper corrects the predicted K' and that K' is what
    // the next chain step reads, so the fusion always sees observed or already-corrected K.
    auto z = torch::relu(enc->forward(x + y));
    auto v = torch::relu(dec->forward(z)).reshape({b, 2LL * shape.maps, h4, w4});
    v = torch::relu(d3->forward(v, std::vector<int64_t>{h3, w3}));
    v = torch::relu(d2->forward(v, std::vector<int64_t>{h2, w2}));
    v = d1->forward(v, std::vector<int64_t>{h1, w1});
    // Residual layers: VM_{t+1} = clamp(VM_t + D, 0, 1), VM_t the window's newest frame. The
    // clamp's gradient is passed through unchanged (straight-through): a cell whose unclamped
    // value went below 0 can still learn to draw a vehicle that appears there.
    const int64_t c = shape.channels;
    auto residual = [&](const torch::Tensor& d, int64_t first) {
      const auto sum = vm.slice(1, (shape.window - 1) * c + first, shape.window * c) + d;
      return sum + (sum.clamp(0.0, 1.0) - sum).detach();
    };
    switch (head) {
      case VmHead::kSigmoid:
        v = torch::sigmoid(v);
        break;
      case VmHead::kResidual:
        v = residual(v, 0);
        break;
      case VmHead::kResidualVehicles:
        v = torch::cat({torch::sigmoid(v.slice(1, 0, 1)), residual(v.slice(1, 1), 1)}, 1);
        break;
    }
    if (floor > 0 && !is_training() && c > 1) {
      auto veh = v.slice(1, 1);
      v = torch::cat({v.slice(1, 0, 1), veh.masked_fill(veh < floor, 0.0)}, 1);
    }
    auto kk = torch::relu(kd1->forward(z));
    kk = torch::relu(kd2->forward(kk));
    kk = kd3->forward(kk);
    return {v, kk};
  }

  HpnShape shape;
  VmHead head = VmHead::kSigmoid;
  double floor = 0;
  int64_t h1, w1, h2, w2, h3, w3, h4, w4, flat;
  torch::nn::Conv2d c1{nullptr}, c2{nullptr}, c3{nullptr};
  torch::nn::Linear k1{nullptr}, k2{nullptr}, k3{nullptr}, enc{nullptr}, dec{nullptr};
  torch::nn::ConvTranspose2d d3{nullptr}, d2{nullptr}, d1{nullptr};
  torch::nn::Linear kd1{nullptr}, kd2{nullptr}, kd3{nullptr};
};

void check_shape(const HpnShape& s, const HpnOptions& o) {
  if (s.channels < 1 || s.height < 1 || s.width < 1 || s.k_rows < 1 || s.window < 1 || s.latent < 1 || s.maps < 1) {
    throw std::invalid_argument("HPN shape: every size must be at least 1");
  }
  if (!std::isfinite(o.vehicle_weight) || !(o.vehicle_weight > 0)) {
    throw std::invalid_argument("HPN options: vehicle_weight must be finite and > 0, got " +
                                std::to_string(o.vehicle_weight));
  }
  if (!(o.vehicle_floor >= 0 && o.vehicle_floor < 1)) {
    throw std::invalid_argument("HPN options: vehicle_floor must be in [0, 1), got " + std::to_string(o.vehicle_floor));
  }
}

/// Per-pixel loss weights (HpnOptions::vehicle_weight): `weight` on layers >= 1 where the target
/// or the last input frame is nonzero, 1 elsewhere. target and last: B x C x H x W.
torch::Tensor vehicle_weights(const torch::Tensor& target, const torch::Tensor& last, double weight) {
  auto w = torch::ones_like(target);
  if (target.size(1) > 1) {
    const auto vehicle = (target.slice(1, 1) > 0).logical_or(last.slice(1, 1) > 0);
    w.slice(1, 1).masked_fill_(vehicle, weight);
  }
  return w;
}

}  // namespace

const char* vm_head_name(VmHead head) {
  switch (head) {
    case VmHead::kSigmoid:
      return "sigmoid";
    case VmHead::kResidual:
      return "residual";
    case VmHead::kResidualVehicles:
      return "residual-vehicles";
  }
  return "?";
}

VmHead vm_head_from_name(const std::string& name) {
  for (VmHead h : {VmHead::kSigmoid, VmHead::kResidual, VmHead::kResidualVehicles}) {
    if (name == vm_head_name(h)) return h;
  }
  throw std::invalid_argument("unknown VM head '" + name + "' (sigmoid, residual, residual-vehicles)");
}

struct HybridPredictiveNetwork::Impl {
  Impl(const HpnShape& s, double lr, uint64_t init_seed, const HpnOptions& o)
      : shape(s), options(o), learning_rate(lr), seed(init_seed) {
    check_shape(s, o);
    torch::manual_seed(seed);
    net = std::make_shared<HpnNet>(s, o.vm_head, o.vehicle_floor);
    optimizer = std::make_unique<torch::optim::Adam>(net->parameters(), torch::optim::AdamOptions(lr));
  }

  torch::Tensor vm_window(const float* p, int b) const {
    return torch::from_blob(const_cast<float*>(p),
                            {b, static_cast<int64_t>(shape.window) * shape.channels, shape.height, shape.width},
                            torch::kFloat32);
  }
  torch::Tensor k_window(const float* p, int b) const {
    return torch::from_blob(const_cast<float*>(p), {b, static_cast<int64_t>(shape.window * shape.k_floats())},
                            torch::kFloat32);
  }

  HpnLoss loss(const HpnBatch& batch, bool train) {
    if (batch.size < 1 || !batch.vm_in || !batch.k_in || !batch.vm_out || !batch.k_out) {
      throw std::invalid_argument("HPN batch: empty or missing arrays");
    }
    const int b = batch.size;
    auto vm_t = torch::from_blob(const_cast<float*>(batch.vm_out), {b, shape.channels, shape.height, shape.width},
                                 torch::kFloat32);
    auto k_t = torch::from_blob(const_cast<float*>(batch.k_out), {b, static_cast<int64_t>(shape.k_floats())},
                                torch::kFloat32);
    const auto vm_in = vm_window(batch.vm_in, b);
    // The VM loss: mean over pixels of weight x squared error (the plain MSE for weight 1).
    auto vm_loss = [&](const torch::Tensor& pred, torch::Tensor* mse) {
      const auto se = (pred - vm_t).square();
      *mse = se.mean();
      if (options.vehicle_weight == 1.0) return *mse;
      const int64_t c = shape.channels;
      const auto last = vm_in.slice(1, (shape.window - 1) * c, shape.window * c);
      return (se * vehicle_weights(vm_t, last, options.vehicle_weight)).mean();
    };
    HpnLoss out;
    torch::Tensor mse;
    if (train) {
      net->train();
      optimizer->zero_grad();
      auto [vm_p, k_p] = net->forward(vm_in, k_window(batch.k_in, b));
      auto lv = vm_loss(vm_p, &mse);
      auto lk = torch::mse_loss(k_p, k_t);
      auto total = lv + lk;
      const double value = total.item<double>();
      if (!std::isfinite(value)) {
        optimizer->zero_grad();
        throw HpnNonFiniteLoss("HPN loss is " + std::to_string(value) + "; no step taken");
      }
      total.backward();
      for (const auto& p : net->parameters()) {
        if (p.grad().defined() && !torch::isfinite(p.grad()).all().item<bool>()) {
          optimizer->zero_grad();
          throw HpnNonFiniteLoss("HPN gradient is not finite; no step taken");
        }
      }
      optimizer->step();
      out.vm = lv.item<double>();
      out.k = lk.item<double>();
    } else {
      torch::NoGradGuard ng;
      net->eval();
      auto [vm_p, k_p] = net->forward(vm_in, k_window(batch.k_in, b));
      out.vm = vm_loss(vm_p, &mse).item<double>();
      out.k = torch::mse_loss(k_p, k_t).item<double>();
    }
    out.vm_mse = mse.item<double>();
    out.total = out.vm + out.k;
    return out;
  }

  HpnShape shape;
  HpnOptions options;
  double learning_rate;
  uint64_t seed;
  std::shared_ptr<HpnNet> net;
  std::unique_ptr<torch::optim::Adam> optimizer;
};

HybridPredictiveNetwork::HybridPredictiveNetwork(const HpnShape& shape, double learning_rate, uint64_t seed,
                                                 const HpnOptions& options)
    : impl_(std::make_unique<Impl>(shape, learning_rate, seed, options)) {}
HybridPredictiveNetwork::~HybridPredictiveNetwork() = default;

const HpnShape& HybridPredictiveNetwork::shape() const { return impl_->shape; }
const HpnOptions& HybridPredictiveNetwork::options() const { return impl_->options; }

int64_t HybridPredictiveNetwork::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : impl_->net->parameters()) n += p.numel();
  return n;
}

int64_t HybridPredictiveNetwork::flat_features() const { return impl_->net->flat; }

HpnLoss HybridPredictiveNetwork::train_step(const HpnBatch& batch) { return impl_->loss(batch, true); }
HpnLoss HybridPredictiveNetwork::evaluate(const HpnBatch& batch) { return impl_->loss(batch, false); }

void HybridPredictiveNetwork::predict(const float* vm_window, const float* k_window, int batch, float* vm_next,
                                      float* k_next) {
  if (batch < 1) throw std::invalid_argument("HPN predict: batch must be at least 1");
  c10::InferenceMode guard;
  impl_->net->eval();
  auto [v, k] = impl_->net->forward(impl_->vm_window(vm_window, batch), impl_->k_window(k_window, batch));
  v = v.contiguous();
  k = k.contiguous();
  std::copy(v.data_ptr<float>(), v.data_ptr<float>() + v.numel(), vm_next);
  std::copy(k.data_ptr<float>(), k.data_ptr<float>() + k.numel(), k_next);
}

namespace {

void check_correction(const KCorrection& c, int steps, int rows) {
  const std::string where = "prediction chain correction: ";
  if (c.steps != steps) {
    throw std::invalid_argument(where + "covers " + std::to_string(c.steps) + " steps, the chain has " +
                                std::to_string(steps));
  }
  if (c.rows != rows) {
    throw std::invalid_argument(where + std::to_string(c.rows) + " rows, the HPN's K has " + std::to_string(rows));
  }
  const size_t cells = static_cast<size_t>(steps) * rows;
  if (c.k.size() != cells * 5) {
    throw std::invalid_argument(where + "k has " + std::to_string(c.k.size()) + " floats, expected steps x rows x 5 = " +
                                std::to_string(cells * 5));
  }
  if (c.mask.size() != cells) {
    throw std::invalid_argument(where + "mask has " + std::to_string(c.mask.size()) +
                                " entries, expected steps x rows = " + std::to_string(cells));
  }
}

}  // namespace

void apply_correction(const KCorrection& c, int step, float* k) {
  for (int row = 0; row < c.rows; ++row) {
    const size_t cell = static_cast<size_t>(step) * c.rows + row;
    if (c.mask[cell])
      std::copy(c.k.begin() + static_cast<std::ptrdiff_t>(cell * 5), c.k.begin() + static_cast<std::ptrdiff_t>(cell * 5 + 5),
                k + static_cast<size_t>(row) * 5);
  }
}

ChainResult HybridPredictiveNetwork::predict_chain(const float* vm_window, const float* k_window, int steps,
                                                   const KCorrection* correction) {
  std::vector<ChainResult> out;
  predict_chain_batch(vm_window, k_window, 1, steps, &correction, &out);
  return std::move(out[0]);
}

void HybridPredictiveNetwork::save(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  impl_->net->save(archive);
  const nlohmann::json sums = save_archive(archive, path);
  const HpnShape& s = impl_->shape;
  const HpnOptions& o = impl_->options;
  nlohmann::json meta{{"format", "foresight-hpn"}, {"version", 2}, {"channels", s.channels}, {"height", s.height},
                      {"width", s.width}, {"k_rows", s.k_rows}, {"window", s.window}, {"latent", s.latent},
                      {"maps", s.maps}, {"vehicle_weight", o.vehicle_weight}, {"vm_head", vm_head_name(o.vm_head)},
                      {"vehicle_floor", o.vehicle_floor}};
  meta.update(sums);
  save_model_meta(meta, path);
}

std::unique_ptr<HybridPredictiveNetwork> HybridPredictiveNetwork::load(const std::string& path) {
  const nlohmann::json meta = load_json_file(path + ".json");
  HpnShape s;
  HpnOptions o = HpnOptions::legacy();  // a file from before the options: the original HPN
  try {
    s.channels = meta.at("channels").get<int>();
    s.height = meta.at("height").get<int>();
    s.width = meta.at("width").get<int>();
    s.k_rows = meta.at("k_rows").get<int>();
    s.window = meta.at("window").get<int>();
    s.latent = meta.at("latent").get<int>();
    if (meta.contains("maps")) s.maps = meta.at("maps").get<int>();  // older files: the paper's 32
    if (meta.contains("vehicle_weight")) o.vehicle_weight = meta.at("vehicle_weight").get<double>();
    if (meta.contains("vm_head")) {
      o.vm_head = vm_head_from_name(meta.at("vm_head").get<std::string>());
    } else if (meta.contains("residual")) {
      // Files of the first options version (a bool): residual on all layers or the sigmoid.
      o.vm_head = meta.at("residual").get<bool>() ? VmHead::kResidual : VmHead::kSigmoid;
    }
    if (meta.contains("vehicle_floor")) o.vehicle_floor = meta.at("vehicle_floor").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ".json: " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ".json: " + e.what());
  }
  std::unique_ptr<HybridPredictiveNetwork> model;
  try {
    model = std::make_unique<HybridPredictiveNetwork>(s, 1e-3, 0, o);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ".json: " + e.what());
  }
  check_archive(meta, path);
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    model->impl_->net->load(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": cannot load HPN weights: " + e.what_without_backtrace());
  }
  return model;
}

void HybridPredictiveNetwork::predict_chain_batch(const float* vm_windows, const float* k_windows, int batch, int steps,
                                                  const KCorrection* const* corrections, std::vector<ChainResult>* out) {
  if (batch < 1) throw std::invalid_argument("prediction chain: batch must be at least 1");
  if (steps < 1) throw std::invalid_argument("prediction chain: steps must be at least 1");
  const HpnShape& s = impl_->shape;
  for (int b = 0; corrections && b < batch; ++b)
    if (corrections[b]) check_correction(*corrections[b], steps, s.k_rows);
  const size_t ff = s.frame_floats(), kf = s.k_floats(), w = static_cast<size_t>(s.window);
  const size_t bn = static_cast<size_t>(batch);
  std::vector<float> vw(vm_windows, vm_windows + ff * w * bn), kw(k_windows, k_windows + kf * w * bn);
  std::vector<float> vo(ff * bn), ko(kf * bn);
  out->resize(bn);
  for (ChainResult& r : *out) {
    r.vm.resize(ff * static_cast<size_t>(steps));
    r.k.resize(kf * static_cast<size_t>(steps));
    r.k_raw.resize(kf * static_cast<size_t>(steps));
  }
  for (int m = 0; m < steps; ++m) {
    predict(vw.data(), kw.data(), batch, vo.data(), ko.data());
    for (size_t b = 0; b < bn; ++b) {
      ChainResult& r = (*out)[b];
      float* v = vo.data() + ff * b;
      float* k = ko.data() + kf * b;
      std::copy(k, k + kf, r.k_raw.data() + kf * m);
      // K' = the HPN's K with the corrected rows replaced (paper: "the GP-corrected K'")
      if (corrections && corrections[b]) apply_correction(*corrections[b], m, k);
      std::copy(v, v + ff, r.vm.data() + ff * m);
      std::copy(k, k + kf, r.k.data() + kf * m);
      // slide window b: drop its oldest frame, append the prediction (VM and K') as the newest
      float* wv = vw.data() + ff * w * b;
      float* wk = kw.data() + kf * w * b;
      std::copy(wv + ff, wv + ff * w, wv);
      std::copy(v, v + ff, wv + ff * (w - 1));
      std::copy(wk + kf, wk + kf * w, wk);
      std::copy(k, k + kf, wk + kf * (w - 1));
    }
  }
}

std::vector<HybridPredictiveNetwork::ParameterView> HybridPredictiveNetwork::parameters() {
  std::vector<ParameterView> views;
  for (auto& item : impl_->net->named_parameters()) {
    torch::Tensor& t = item.value();
    if (!t.is_contiguous() || t.scalar_type() != torch::kFloat32 || !t.device().is_cpu())
      throw std::logic_error("HPN parameter " + item.key() + " is not a contiguous CPU float tensor");
    views.push_back({item.key(), t.sizes().vec(), t.data_ptr<float>(), t.numel()});
  }
  return views;
}

std::string HybridPredictiveNetwork::save_state() const {
  torch::serialize::OutputArchive net_archive, opt_archive, archive;
  impl_->net->save(net_archive);
  impl_->optimizer->save(opt_archive);
  archive.write("net", net_archive);
  archive.write("optimizer", opt_archive);
  std::ostringstream os;
  archive.save_to(os);
  return os.str();
}

void HybridPredictiveNetwork::load_state(const std::string& bytes) {
  auto fresh = std::make_unique<Impl>(impl_->shape, impl_->learning_rate, impl_->seed, impl_->options);
  try {
    torch::serialize::InputArchive archive, net_archive, opt_archive;
    std::istringstream is(bytes);
    archive.load_from(is);
    if (!archive.try_read("net", net_archive) || !archive.try_read("optimizer", opt_archive))
      throw std::runtime_error("not an HPN state (no 'net' and 'optimizer' parts)");
    fresh->net->load(net_archive);
    fresh->optimizer->load(opt_archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(std::string("HPN state does not load: ") + e.what_without_backtrace());
  }
  impl_ = std::move(fresh);
}

}  // namespace foresight::predictor
