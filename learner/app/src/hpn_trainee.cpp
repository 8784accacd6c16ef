#include "hpn_trainee.hpp"

#include "foresight/common/log.hpp"
#include "foresight/nets/hpn_weights.hpp"
#include "foresight/predictor/env_chain.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace foresight::learner_app {

bool held_out_stream(uint64_t stream, double share) {
  uint64_t z = stream + 0x9e3779b97f4a7c15ULL;  // splitmix64's finaliser: streams of one actor spread out
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z % 1000000ULL) < share * 1e6;
}

HpnTrainee::HpnTrainee(const fleet::FleetConfig& c) : cfg_(c.prediction) {
  const predictor::HpnShape shape = fleet::hpn_shape(c);
  hpn_ = std::make_unique<predictor::HybridPredictiveNetwork>(shape, cfg_.learning_rate, 2024 + static_cast<uint64_t>(c.fleet.seed));
  rng_ = RandomStream(4242 + static_cast<uint64_t>(c.fleet.seed), 3);
  if (!cfg_.init_model.empty()) {
    auto init = predictor::HybridPredictiveNetwork::load(cfg_.init_model);
    const predictor::HpnShape& s = init->shape();
    if (s.channels != shape.channels || s.height != shape.height || s.width != shape.width || s.k_rows != shape.k_rows ||
        s.window != shape.window || s.latent != shape.latent || s.maps != shape.maps) {
      throw std::runtime_error("prediction.init_model " + cfg_.init_model + ": an HPN of " + std::to_string(s.channels) +
                               "x" + std::to_string(s.height) + "x" + std::to_string(s.width) + ", K " +
                               std::to_string(s.k_rows) + " rows, window " + std::to_string(s.window) + ", latent " +
                               std::to_string(s.latent) + ", maps " + std::to_string(s.maps) + "; the fleet needs " + std::to_string(shape.channels) + "x" +
                               std::to_string(shape.height) + "x" + std::to_string(shape.width) + ", K " +
                               std::to_string(shape.k_rows) + " rows, window " + std::to_string(shape.window) +
                               ", latent " + std::to_string(shape.latent) + ", maps " + std::to_string(shape.maps) +
                               " (prediction.latent, prediction.maps)");
    }
    nets::load_hpn_weights(*hpn_, nets::hpn_weights(*init, 0));  // the weights; the optimizer starts afresh
    log::info("learner: HPN starts from ", cfg_.init_model);
  }
}

HpnTrainee::~HpnTrainee() = default;

int HpnTrainee::after_vfn_update(const learner::ReplayBuffer& replay) {
  credit_ += cfg_.updates_per_vfn_update;
  int n = 0;
  while (credit_ >= 1.0) {
    credit_ -= 1.0;
    if (!train_once(replay)) break;
    ++n;
    if (updates_ % cfg_.validation_every == 0) validation_loss_ = validate(replay);
  }
  if (credit_ > 1.0) credit_ = 1.0;  // pairs were short: do not pile up a debt
  return n;
}

namespace {

predictor::HpnBatch as_hpn_batch(const learner::PredictionBatch& b) {
  return predictor::HpnBatch{b.size, b.vm_in.data(), b.k_in.data(), b.vm_out.data(), b.k_out.data()};
}

}  // namespace

bool HpnTrainee::train_once(const learner::ReplayBuffer& replay) {
  const double share = cfg_.validation_share;
  if (!replay.sample_prediction(cfg_.batch_size, hpn_->shape().window, rng_, [share](uint64_t s) { return !held_out_stream(s, share); },
                                &batch_))
    return false;
  try {
    loss_ = hpn_->train_step(as_hpn_batch(batch_)).total;
    ++updates_;
  } catch (const predictor::HpnNonFiniteLoss& e) {
    ++skipped_;
    log::warn("learner: skipped an HPN update: ", e.what());
  }
  return true;
}

double HpnTrainee::validate(const learner::ReplayBuffer& replay) {
  if (cfg_.validation_share <= 0) return -1;
  const double share = cfg_.validation_share;
  double sum = 0;
  int n = 0;
  for (int b = 0; b < cfg_.validation_batches; ++b) {
    if (!replay.sample_prediction(cfg_.batch_size, hpn_->shape().window, rng_, [share](uint64_t s) { return held_out_stream(s, share); },
                                  &batch_))
      break;
    sum += hpn_->evaluate(as_hpn_batch(batch_)).total;
    ++n;
  }
  return n > 0 ? sum / n : -1;
}

std::pair<double, double> HpnTrainee::vm_loss_against_persistence(const learner::ReplayBuffer& replay) {
  const double share = cfg_.validation_share;
  const bool held = share > 0;
  predictor::HybridPredictiveNetwork persistence(hpn_->shape(), cfg_.learning_rate, 1);  // untrained: D = 0
  double hpn = 0, base = 0;
  int n = 0;
  for (int b = 0; b < std::max(4, cfg_.validation_batches); ++b) {
    if (!replay.sample_prediction(cfg_.batch_size, hpn_->shape().window, rng_,
                                  [share, held](uint64_t s) { return held_out_stream(s, share) == held; }, &batch_))
      break;
    hpn += hpn_->evaluate(as_hpn_batch(batch_)).vm;
    base += persistence.evaluate(as_hpn_batch(batch_)).vm;
    ++n;
  }
  if (n == 0) return {-1.0, -1.0};
  return {hpn / n, base / n};
}

bool HpnTrainee::publish_due() {
  if (last_published_ >= 0 && updates_ - last_published_ < cfg_.publish_every) return false;
  last_published_ = updates_;
  return true;
}

std::vector<uint8_t> HpnTrainee::weights() { return nets::hpn_weights(*hpn_, updates_); }

nets::CheckpointContents HpnTrainee::checkpoint_blocks() const {
  nets::CheckpointContents c;
  c.hpn = nets::hpn_weights(*hpn_, updates_);
  c.hpn_state = hpn_->save_state();
  return c;
}

void HpnTrainee::stage(const nets::CheckpointContents& c) {
  if (c.hpn.empty() || c.hpn_state.empty())
    throw std::runtime_error("no HPN in it (written without prediction enabled)");
  // a scratch network checks that both blocks load, touching nothing of the live one
  predictor::HybridPredictiveNetwork scratch(hpn_->shape(), cfg_.learning_rate, 1);
  scratch.load_state(c.hpn_state);
  const int64_t updates = nets::load_hpn_weights(scratch, c.hpn);
  if (updates < 0) throw std::runtime_error("HPN weights carry a negative version");
  staged_state_ = c.hpn_state;
  staged_updates_ = updates;
}

void HpnTrainee::apply_staged() {
  if (staged_updates_ < 0) return;
  hpn_->load_state(staged_state_);
  updates_ = staged_updates_;
  staged_state_.clear();
  staged_updates_ = -1;
  log::info("learner: resumed the HPN at ", updates_, " HPN updates");
}

}  // namespace foresight::learner_app
