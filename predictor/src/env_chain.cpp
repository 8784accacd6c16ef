#include "foresight/predictor/env_chain.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace foresight::predictor {

HpnShape hpn_shape_for(const env::ObservationConfig& oc, int window, int latent, int maps) {
  HpnShape s;
  s.channels = oc.channels();
  s.height = oc.height;
  s.width = oc.width;
  s.k_rows = oc.k_rows();
  s.window = window;
  s.latent = latent;
  s.maps = maps;
  return s;
}

void write_vfn_input(const env::MultiAgentEnv& env, int agent, const ChainPrediction& p, float* out) {
  const size_t ff = env.config().observation.frame_floats();
  if (p.vm.size() != ff * static_cast<size_t>(p.steps)) {
    throw std::invalid_argument("VFN+P input: the chain holds " + std::to_string(p.vm.size()) + " floats, expected " +
                                std::to_string(p.steps) + " frames of " + std::to_string(ff));
  }
  env.copy_vm_stack(agent, out);
  std::copy(p.vm.begin(), p.vm.end(), out + ff * static_cast<size_t>(env.history_length()));
}

void write_network_input(const env::MultiAgentEnv& env, int agent, int frames, int k_floats,
                         const ChainPrediction* prediction, float* out) {
  const size_t ff = env.config().observation.frame_floats();
  const size_t kf = static_cast<size_t>(env.config().observation.k_rows()) * env::ObservationConfig::kColumns;
  const int history = prediction != nullptr ? env.history_length() : frames;
  if (prediction != nullptr) {
    write_vfn_input(env, agent, *prediction, out);
  } else {
    env.copy_vm_stack(agent, out, frames);
  }
  if (k_floats == 0) return;
  const int predicted = prediction != nullptr ? prediction->steps : 0;
  if (static_cast<size_t>(k_floats) != kf * static_cast<size_t>(history + predicted) ||
      (prediction != nullptr && prediction->k.size() != kf * static_cast<size_t>(predicted))) {
    throw std::invalid_argument("network input: " + std::to_string(k_floats) + " K floats for " +
                                std::to_string(history + predicted) + " frames of " + std::to_string(kf));
  }
  float* ko = out + ff * static_cast<size_t>(history + predicted);
  for (int age = history - 1; age >= 0; --age, ko += kf) std::memcpy(ko, env.k_frame(agent, age), kf * sizeof(float));
  if (prediction != nullptr) std::copy(prediction->k.begin(), prediction->k.end(), ko);
}

EnvChain::EnvChain(int steps, double interval, const PredictorOptions& gp) : steps_(steps), interval_(interval) {
  if (steps < 1) throw std::invalid_argument("prediction chain: steps must be at least 1");
  if (!(interval > 0) || !std::isfinite(interval)) throw std::invalid_argument("prediction chain: interval must be > 0 s");
  gp_ = make_kinematic_predictor("gp-indirect", gp);
}

EnvChain::~EnvChain() = default;

void EnvChain::run(const env::MultiAgentEnv& env, HybridPredictiveNetwork* hpn, int64_t hpn_version) {
  driving_.clear();
  for (int k = 0; k < env.agent_count(); ++k)
    if (!env.agent(k).done) driving_.push_back(k);
  run(env, hpn, driving_, hpn_version);
}

void EnvChain::run(const env::MultiAgentEnv& env, HybridPredictiveNetwork* hpn, const std::vector<int>& agents,
                   int64_t hpn_version) {
  const env::ObservationConfig& oc = env.config().observation;
  const int window = env.history_length();
  const size_t ff = oc.frame_floats(), kf = static_cast<size_t>(oc.k_rows()) * env::ObservationConfig::kColumns;
  if (hpn != nullptr) {
    const HpnShape& s = hpn->shape();
    if (s.channels != oc.channels() || s.height != oc.height || s.width != oc.width || s.k_rows != oc.k_rows() ||
        s.window != window) {
      throw std::invalid_argument("prediction chain: the HPN is " + std::to_string(s.channels) + "x" + std::to_string(s.height) +
                                  "x" + std::to_string(s.width) + ", K " + std::to_string(s.k_rows) + " rows, window " +
                                  std::to_string(s.window) + "; the environment's observation is " +
                                  std::to_string(oc.channels()) + "x" + std::to_string(oc.height) + "x" +
                                  std::to_string(oc.width) + ", K " + std::to_string(oc.k_rows()) + " rows, history " +
                                  std::to_string(window));
    }
  }
  predictions_.resize(static_cast<size_t>(env.agent_count()));
  const size_t n = agents.size();
  if (n == 0) return;
  const double now = env.simulation().time();
  corrections_.resize(n);
  correction_ptrs_.resize(n);
  vm_windows_.resize(ff * window * n);
  k_windows_.resize(kf * window * n);
  for (size_t j = 0; j < n; ++j) {
    const int a = agents[j];
    ChainPrediction& p = predictions_[static_cast<size_t>(a)];
    corrections_[j] = k_correction_from_env(env, a, steps_, interval_, gp_.get(), &p.rows);
    correction_ptrs_[j] = &corrections_[j];
    env.copy_vm_stack(a, vm_windows_.data() + ff * window * j);
    for (int w = 0; w < window; ++w) {  // oldest first
      const float* k = env.k_frame(a, window - 1 - w);
      std::copy(k, k + kf, k_windows_.data() + kf * (window * j + w));
    }
  }
  if (hpn != nullptr) {
    hpn->predict_chain_batch(vm_windows_.data(), k_windows_.data(), static_cast<int>(n), steps_, correction_ptrs_.data(),
                             &results_);
  }
  for (size_t j = 0; j < n; ++j) {
    ChainPrediction& p = predictions_[static_cast<size_t>(agents[j])];
    p.time = now;
    p.steps = steps_;
    p.interval = interval_;
    p.hpn_version = hpn != nullptr ? hpn_version : -1;
    if (hpn != nullptr) {
      p.vm.swap(results_[j].vm);
      p.k.swap(results_[j].k);
      continue;
    }
    // persistence: every predicted frame is the current one; K' = the correction over the current K
    const float* current = vm_windows_.data() + ff * (window * j + window - 1);
    const float* k_now = k_windows_.data() + kf * (window * j + window - 1);
    p.vm.resize(ff * steps_);
    p.k.resize(kf * steps_);
    const KCorrection& c = corrections_[j];
    for (int m = 0; m < steps_; ++m) {
      std::copy(current, current + ff, p.vm.data() + ff * m);
      std::copy(k_now, k_now + kf, p.k.data() + kf * m);
      apply_correction(c, m, p.k.data() + kf * m);
    }
  }
}

}  // namespace foresight::predictor
