#include "foresight/learner/a2c_trainer.hpp"

#include "a2c_loss.hpp"
#include "foresight/common/log.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/weights.hpp"
#include "optimizer_state.hpp"
#include "foresight/nets/vfn.hpp"

#include <torch/nn/functional/activation.h>
#include <torch/optim/adam.h>
#include <torch/utils.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace foresight::learner {

A2cLossTerms a2c_loss(const torch::Tensor& logits, const torch::Tensor& values, const torch::Tensor& actions,
                      const torch::Tensor& returns, double value_coef, double entropy_coef) {
  const torch::Tensor log_pi = torch::log_softmax(logits, 1);
  const torch::Tensor log_pi_a = log_pi.gather(1, actions.unsqueeze(1)).squeeze(1);
  const torch::Tensor advantage = (returns - values).detach();
  A2cLossTerms t;
  t.policy = -(log_pi_a * advantage).mean();
  t.value = (returns - values).pow(2).mean();
  t.entropy = -(log_pi.exp() * log_pi).sum(1).mean();
  t.total = t.policy + value_coef * t.value - entropy_coef * t.entropy;
  return t;
}

struct A2cTrainer::Impl {
  Impl(const nets::NetworkShape& s, const A2cConfig& c, const std::string& dev, uint64_t seed)
      : shape(s), config(c), device(nets::parse_device(dev)) {
    if (s.head != nets::Head::kActorCritic)
      throw std::invalid_argument("A2cTrainer: needs an actor-critic network, got " + nets::network_name(s));
    if (c.batch_size < 1 || !(c.learning_rate > 0.0) || c.gamma < 0.0 || c.gamma > 1.0 || c.value_coef < 0.0 ||
        c.entropy_coef < 0.0 || c.max_grad_norm < 0.0)
      throw std::invalid_argument("A2cTrainer: invalid config");
    torch::manual_seed(seed);
    net = nets::make_vfn(shape, &parameters);
    net->to(device);
    adam = make_optimizer();
  }

  std::unique_ptr<torch::optim::Adam> make_optimizer() {
    return std::make_unique<torch::optim::Adam>(
        net->parameters(), torch::optim::AdamOptions(config.learning_rate).eps(config.adam_epsilon));
  }

  nets::NetworkShape shape;
  A2cConfig config;
  torch::Device device;
  int64_t parameters = 0;
  nets::Vfn net{nullptr};
  std::unique_ptr<torch::optim::Adam> adam;
  int64_t updates = 0;
  int64_t skipped = 0;
  A2cUpdateStats last;
};

A2cTrainer::A2cTrainer(const nets::NetworkShape& shape, const A2cConfig& config, const std::string& device,
                       uint64_t seed)
    : impl_(std::make_unique<Impl>(shape, config, device, seed)) {}
A2cTrainer::~A2cTrainer() = default;
A2cTrainer::A2cTrainer(A2cTrainer&&) noexcept = default;
A2cTrainer& A2cTrainer::operator=(A2cTrainer&&) noexcept = default;

double A2cTrainer::update(const A2cBatch& batch) {
  Impl& m = *impl_;
  check_batch("A2cTrainer", m.shape, batch.shape, batch.size, {batch.states.size(), batch.bootstrap_states.size()},
              {batch.actions.size(), batch.partial_returns.size(), batch.bootstrap_discounts.size()}, batch.actions);
  const int64_t n = batch.size;
  const torch::Tensor s = nets::stacks_to_input(batch.states.data(), batch.size, m.shape, m.device);
  const torch::Tensor a = vector_to_device(batch.actions.data(), n, torch::kInt64, m.device);
  const torch::Tensor partial = vector_to_device(batch.partial_returns.data(), n, torch::kFloat32, m.device);
  const torch::Tensor discount = vector_to_device(batch.bootstrap_discounts.data(), n, torch::kFloat32, m.device);
  torch::Tensor g;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor s_boot = nets::stacks_to_input(batch.bootstrap_states.data(), batch.size, m.shape, m.device);
    const torch::Tensor v_boot = m.net->forward_actor_critic(s_boot).second;
    // where(): a terminal row's bootstrap value is not used at all (not even 0 * NaN)
    g = partial + torch::where(discount > 0, discount * v_boot, torch::zeros_like(v_boot));
  }
  const auto [logits, values] = m.net->forward_actor_critic(s);
  const A2cLossTerms terms = a2c_loss(logits, values, a, g, m.config.value_coef, m.config.entropy_coef);
  const double loss_value = terms.total.item<double>();
  const double grad_norm = guarded_step(terms.total, loss_value, *m.adam, m.net->parameters(), m.config.max_grad_norm,
                                        "A2cTrainer", m.updates, &m.skipped);
  ++m.updates;
  m.last.loss = loss_value;
  m.last.policy_loss = terms.policy.item<double>();
  m.last.value_loss = terms.value.item<double>();
  m.last.entropy = terms.entropy.item<double>();
  m.last.grad_norm = grad_norm;
  m.last.mean_value = values.detach().mean().item<double>();
  m.last.mean_return = g.mean().item<double>();
  return loss_value;
}

const A2cUpdateStats& A2cTrainer::last_update() const { return impl_->last; }

void A2cTrainer::evaluate(const float* stacks, int batch, float* logits, float* values) {
  if (batch < 1 || stacks == nullptr || logits == nullptr || values == nullptr)
    throw std::invalid_argument("A2cTrainer::evaluate: empty batch");
  torch::NoGradGuard no_grad;
  const auto [l, v] =
      impl_->net->forward_actor_critic(nets::stacks_to_input(stacks, batch, impl_->shape, impl_->device));
  const torch::Tensor lc = l.to(torch::kCPU).contiguous(), vc = v.to(torch::kCPU).contiguous();
  std::memcpy(logits, lc.data_ptr<float>(), sizeof(float) * static_cast<size_t>(batch) * impl_->shape.actions);
  std::memcpy(values, vc.data_ptr<float>(), sizeof(float) * static_cast<size_t>(batch));
}

std::vector<uint8_t> A2cTrainer::online_weights() const { return nets::serialize_weights(impl_->net, impl_->updates); }
std::vector<uint8_t> A2cTrainer::target_weights() const { return online_weights(); }

void A2cTrainer::set_weights(const std::vector<uint8_t>& blob) {
  nets::apply_weights(impl_->net, nets::stage_weights(impl_->net, blob));
}

int64_t A2cTrainer::updates() const { return impl_->updates; }
int64_t A2cTrainer::skipped_updates() const { return impl_->skipped; }
int64_t A2cTrainer::parameter_count() const { return impl_->parameters; }
const nets::NetworkShape& A2cTrainer::shape() const { return impl_->shape; }
const A2cConfig& A2cTrainer::config() const { return impl_->config; }
std::string A2cTrainer::device() const { return impl_->device.str(); }

std::string A2cTrainer::save_checkpoint(const std::string& dir, const nlohmann::json& metadata) {
  Impl& m = *impl_;
  nets::CheckpointContents contents;
  contents.online = online_weights();
  contents.target = contents.online;
  contents.optimizer = save_optimizer_state(*m.adam);
  return write_trainer_checkpoint(dir, trainer_record("a2c", m.updates, m.updates, m.skipped, m.shape, m.config),
                                  contents, metadata);
}

bool A2cTrainer::load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) {
  Impl& m = *impl_;
  return resume_newest_checkpoint(dir, m.shape, [&](const nets::Checkpoint& ck) {
    const nets::StagedWeights staged = nets::stage_weights(m.net, ck.contents.online);
    std::unique_ptr<torch::optim::Adam> adam = m.make_optimizer();
    load_optimizer_state(*adam, ck.contents.optimizer, m.device);
    nets::apply_weights(m.net, staged);
    m.adam = std::move(adam);
    m.updates = ck.meta.at("updates").get<int64_t>();
    m.skipped = ck.meta.value("skipped_updates", int64_t{0});
    log_resumed(ck, config_hash(m.config, m.shape), "A2C", "A2C trainer", m.updates);
  }, metadata);
}

}  // namespace foresight::learner
