#include "foresight/nets/q_policy.hpp"

#include "foresight/nets/vfn.hpp"

#include <torch/cuda.h>
#include <torch/utils.h>
#include <ATen/Parallel.h>

#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <stdexcept>

namespace foresight::nets {

std::string default_device() { return torch::cuda::is_available() ? "cuda" : "cpu"; }

int set_intra_op_threads(int threads) {
  int n = threads;
  if (n <= 0) {
    const char* omp = std::getenv("OMP_NUM_THREADS");
    const int from_env = omp != nullptr ? std::atoi(omp) : 0;
    n = from_env > 0 ? from_env : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  }
  torch::set_num_threads(n);
  return torch::get_num_threads();
}

void seed_initial_weights(uint64_t seed) { torch::manual_seed(seed); }

struct QPolicy::Impl {
  Impl(const NetworkShape& s, const std::string& dev)
      : shape(s), device(parse_device(dev)), net(make_vfn(s, &parameters)) {
    net->to(device);
    net->eval();
    for (auto& p : net->parameters()) p.set_requires_grad(false);
  }
  NetworkShape shape;
  torch::Device device;
  int64_t parameters = 0;
  Vfn net;
  int64_t version = -1;
};

QPolicy::QPolicy(const NetworkShape& shape, const std::string& device)
    : impl_(std::make_unique<Impl>(shape, device)) {}
QPolicy::~QPolicy() = default;
QPolicy::QPolicy(QPolicy&&) noexcept = default;
QPolicy& QPolicy::operator=(QPolicy&&) noexcept = default;

void QPolicy::load_weights(const std::vector<uint8_t>& bytes) {
  StagedWeights staged = stage_weights(impl_->net, bytes);  // throws before touching anything
  apply_weights(impl_->net, staged);
  impl_->version = staged.version;
}

void QPolicy::q_values(const float* stacks, int batch, float* out) {
  if (batch < 1 || stacks == nullptr || out == nullptr) throw std::invalid_argument("QPolicy::q_values: empty batch");
  c10::InferenceMode guard;
  torch::Tensor q = impl_->net->forward(stacks_to_input(stacks, batch, impl_->shape, impl_->device));
  q = q.to(torch::kCPU).contiguous();
  std::memcpy(out, q.data_ptr<float>(), sizeof(float) * static_cast<size_t>(batch) * impl_->shape.actions);
}

int QPolicy::greedy(const float* stack) {
  float q[64];
  std::vector<float> big;
  float* out = q;
  if (impl_->shape.actions > 64) {
    big.resize(impl_->shape.actions);
    out = big.data();
  }
  q_values(stack, 1, out);
  int best = 0;
  for (int a = 1; a < impl_->shape.actions; ++a)
    if (out[a] > out[best]) best = a;
  return best;
}

int64_t QPolicy::version() const { return impl_->version; }
const NetworkShape& QPolicy::shape() const { return impl_->shape; }
std::string QPolicy::device() const { return impl_->device.str(); }
int64_t QPolicy::parameter_count() const { return impl_->parameters; }

}  // namespace foresight::nets
