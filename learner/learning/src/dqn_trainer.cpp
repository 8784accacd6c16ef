#include "foresight/learner/dqn_trainer.hpp"

#include "foresight/common/log.hpp"
#include "foresight/common/atomic_file.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/weights.hpp"
#include "optimizer_state.hpp"
#include "foresight/nets/vfn.hpp"

#include <torch/nn/functional/loss.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/utils.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <mutex>
#include <sstream>

namespace foresight::learner {
namespace {

/// An update allocates and frees tens of MB of activations and gradients. glibc returns such
/// blocks to the OS on free (mmap threshold, heap trimming), so every update page-faults them
/// back in; on the VMs we run on that was 85% of a fast-shape update (trainer update 245 ms
/// against 27 ms for the same arithmetic, docs/learner.md). Keep freed memory in the heap
/// instead: the learner process then stays at its peak footprint, which it needs anyway.
void keep_freed_memory_in_heap() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest glibc accepts; larger blocks stay mmapped
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
#endif
}

}  // namespace

struct DqnTrainer::Impl {
  Impl(const nets::NetworkShape& s, const DqnConfig& c, const std::string& dev, uint64_t seed)
      : shape(s), config(c), device(nets::parse_device(dev)) {
    if (c.target_update < 1 || c.batch_size < 1 || !(c.learning_rate > 0.0) || c.gamma < 0.0 || c.gamma > 1.0)
      throw std::invalid_argument("DqnTrainer: invalid config");
    if (s.head != nets::Head::kQ)
      throw std::invalid_argument("DqnTrainer: needs a Q network, got " + nets::network_name(s));
    keep_freed_memory_in_heap();
    torch::manual_seed(seed);
    online = nets::make_vfn(shape, &parameters);
    target = nets::make_vfn(shape);
    online->to(device);
    target->to(device);
    nets::copy_weights(online, target);
    target->eval();
    for (auto& p : target->parameters()) p.set_requires_grad(false);
    adam = make_optimizer();
  }

  std::unique_ptr<torch::optim::Adam> make_optimizer() {
    return std::make_unique<torch::optim::Adam>(
        online->parameters(), torch::optim::AdamOptions(config.learning_rate).eps(config.adam_epsilon));
  }

  nets::NetworkShape shape;
  DqnConfig config;
  torch::Device device;
  int64_t parameters = 0;
  nets::Vfn online{nullptr};
  nets::Vfn target{nullptr};
  std::unique_ptr<torch::optim::Adam> adam;
  int64_t updates = 0;
  int64_t skipped = 0;
  int64_t target_version = 0;
  UpdateStats last;
};

DqnTrainer::DqnTrainer(const nets::NetworkShape& shape, const DqnConfig& config, const std::string& device, uint64_t seed)
    : impl_(std::make_unique<Impl>(shape, config, device, seed)) {}
DqnTrainer::~DqnTrainer() = default;
DqnTrainer::DqnTrainer(DqnTrainer&&) noexcept = default;
DqnTrainer& DqnTrainer::operator=(DqnTrainer&&) noexcept = default;

double DqnTrainer::update(const Batch& batch) {
  Impl& m = *impl_;
  check_batch("DqnTrainer", m.shape, batch.shape, batch.size, {batch.states.size(), batch.next_states.size()},
              {batch.actions.size(), batch.rewards.size(), batch.dones.size()}, batch.actions);
  const int64_t n = batch.size;
  const torch::Tensor s = nets::stacks_to_input(batch.states.data(), batch.size, m.shape, m.device);
  const torch::Tensor s_next = nets::stacks_to_input(batch.next_states.data(), batch.size, m.shape, m.device);
  const torch::Tensor a = vector_to_device(batch.actions.data(), n, torch::kInt64, m.device).unsqueeze(1);
  const torch::Tensor r = vector_to_device(batch.rewards.data(), n, torch::kFloat32, m.device);
  const torch::Tensor done = vector_to_device(batch.dones.data(), n, torch::kFloat32, m.device);

  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor q_target_next = m.target->forward(s_next);
    torch::Tensor next_value;
    if (m.config.double_dqn) {
      // Double DQN: the online network picks a*, the target network evaluates it.
      const torch::Tensor a_star = m.online->forward(s_next).argmax(1, /*keepdim=*/true);
      next_value = q_target_next.gather(1, a_star).squeeze(1);
    } else {
      next_value = std::get<0>(q_target_next.max(1));
    }
    y = r + m.config.gamma * (1.0 - done) * next_value;
  }
  const torch::Tensor q = m.online->forward(s).gather(1, a).squeeze(1);
  const torch::Tensor loss = m.config.loss == DqnLoss::kHuber
                                 ? torch::huber_loss(q, y, at::Reduction::Mean, m.config.huber_delta)
                                 : torch::mse_loss(q, y);
  const double loss_value = loss.item<double>();
  const double grad_norm = guarded_step(loss, loss_value, *m.adam, m.online->parameters(), m.config.grad_clip_norm,
                                        "DqnTrainer", m.updates, &m.skipped);
  ++m.updates;
  if (m.updates % m.config.target_update == 0) {
    nets::copy_weights(m.online, m.target);  // hard copy w- = w+
    m.target_version = m.updates;
  }
  m.last.loss = loss_value;
  m.last.grad_norm = grad_norm;
  m.last.mean_q = q.detach().mean().item<double>();
  return loss_value;
}

const UpdateStats& DqnTrainer::last_update() const { return impl_->last; }

void DqnTrainer::q_values(const float* stacks, int batch, float* out) {
  if (batch < 1 || stacks == nullptr || out == nullptr) throw std::invalid_argument("DqnTrainer::q_values: empty batch");
  torch::NoGradGuard no_grad;
  torch::Tensor q = impl_->online->forward(nets::stacks_to_input(stacks, batch, impl_->shape, impl_->device));
  q = q.to(torch::kCPU).contiguous();
  std::memcpy(out, q.data_ptr<float>(), sizeof(float) * static_cast<size_t>(batch) * impl_->shape.actions);
}

std::vector<uint8_t> DqnTrainer::online_weights() const { return nets::serialize_weights(impl_->online, impl_->updates); }
std::vector<uint8_t> DqnTrainer::target_weights() const {
  return nets::serialize_weights(impl_->target, impl_->target_version);
}

void DqnTrainer::set_weights(const std::vector<uint8_t>& online, const std::vector<uint8_t>& target) {
  const nets::StagedWeights so = nets::stage_weights(impl_->online, online);
  const nets::StagedWeights st = nets::stage_weights(impl_->target, target);
  nets::apply_weights(impl_->online, so);
  nets::apply_weights(impl_->target, st);
  impl_->target_version = st.version;
}

int64_t DqnTrainer::updates() const { return impl_->updates; }
int64_t DqnTrainer::skipped_updates() const { return impl_->skipped; }
int64_t DqnTrainer::parameter_count() const { return impl_->parameters; }
const nets::NetworkShape& DqnTrainer::shape() const { return impl_->shape; }
const DqnConfig& DqnTrainer::config() const { return impl_->config; }
std::string DqnTrainer::device() const { return impl_->device.str(); }

std::string DqnTrainer::save_checkpoint(const std::string& dir, const nlohmann::json& metadata) {
  return save_checkpoint(dir, metadata, nets::CheckpointContents{});
}

std::string DqnTrainer::save_checkpoint(const std::string& dir, const nlohmann::json& metadata,
                                        const nets::CheckpointContents& extra) {
  Impl& m = *impl_;
  nets::CheckpointContents contents;
  contents.hpn = extra.hpn;
  contents.hpn_state = extra.hpn_state;
  contents.online = online_weights();
  contents.target = target_weights();
  contents.optimizer = save_optimizer_state(*m.adam);
  return write_trainer_checkpoint(dir, trainer_record("vfn", m.updates, m.target_version, m.skipped, m.shape, m.config),
                                  contents, metadata);
}

bool DqnTrainer::load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) {
  return load_latest_checkpoint(dir, metadata, nullptr);
}

bool DqnTrainer::load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata,
                                        const std::function<void(const nets::CheckpointContents&)>& accept_extra) {
  Impl& m = *impl_;
  return resume_newest_checkpoint(dir, m.shape, [&](const nets::Checkpoint& ck) {
    const nlohmann::json& meta = ck.meta;
    const nets::CheckpointContents& c = ck.contents;
    const nets::StagedWeights online = nets::stage_weights(m.online, c.online);
    const nets::StagedWeights target = nets::stage_weights(m.target, c.target);
    if (accept_extra) accept_extra(c);
    // A fresh optimizer over the same parameter tensors takes the saved moments; it replaces
    // the current one only once the whole checkpoint has loaded.
    std::unique_ptr<torch::optim::Adam> adam = m.make_optimizer();
    load_optimizer_state(*adam, c.optimizer, m.device);
    nets::apply_weights(m.online, online);
    nets::apply_weights(m.target, target);
    m.adam = std::move(adam);
    // read_checkpoint has checked these values (nothing of a bad record is applied)
    m.updates = meta.at("updates").get<int64_t>();
    m.target_version = meta.at("target_version").get<int64_t>();
    m.skipped = meta.value("skipped_updates", int64_t{0});
    log_resumed(ck, config_hash(m.config, m.shape), "DQN", "VFN trainer", m.updates);
  }, metadata);
}

}  // namespace foresight::learner
