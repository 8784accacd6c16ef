#include "algorithm.hpp"

#include "on_policy_trainee.hpp"

#include "foresight/common/log.hpp"
#include "foresight/learner/algorithm_family.hpp"
#include "foresight/learner/dqn_trainer.hpp"

namespace foresight::learner_app {

namespace {

/// Double DQN from the replay: the re-balanced, frame-once replay the Trainee holds.
class DqnAlgorithm : public Algorithm {
 public:
  DqnAlgorithm(const fleet::FleetConfig& c, const nets::NetworkShape& shape, const std::string& device,
               learner::ReplayBuffer& replay, bool with_extras)
      : dqn_(shape, c.learner.dqn, device, 12345 + static_cast<uint64_t>(c.fleet.seed)),
        replay_(replay),
        with_extras_(with_extras),
        batch_size_(c.learner.dqn.batch_size),
        rng_(777 + static_cast<uint64_t>(c.fleet.seed), 1) {}

  learner::Trainer& trainer() override { return dqn_; }
  bool replays() const override { return true; }

  void store(const msg::AgentStep& s) override {
    const learner::FrameExtras extras{s.k().data(),         s.k().size(),         s.predicted().data(),
                                      s.predicted().size(), s.predicted_k().data(), s.predicted_k().size()};
    if (s.final_observation()) {
      replay_.push_final_observation(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(),
                                     with_extras_ ? &extras : nullptr);
      return;
    }
    const bool terminal = s.done() && !s.truncated();  // the time limit is bootstrapped, not terminal
    if (with_extras_) {
      replay_.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), extras, s.action(),
                           s.reward(), terminal, s.unsafe(), s.crashed());
    } else {
      replay_.push_encoded(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), s.action(), s.reward(),
                           terminal, s.unsafe(), s.crashed());
    }
  }

  bool update(int64_t, double* loss) override {
    if (!replay_.sample(batch_size_, rng_, &batch_)) return false;
    try {
      *loss = dqn_.update(batch_);
    } catch (const learner::NonFiniteLossError& e) {
      log::warn("learner: skipped an update: ", e.what());
    }
    return true;
  }

  size_t held() const override { return replay_.size(); }
  size_t held_capacity() const override { return static_cast<size_t>(replay_.capacity()); }
  uint64_t rejected() const override { return replay_.rejected(); }
  std::string describe(const fleet::FleetConfig&) const override { return ""; }

 private:
  learner::DqnTrainer dqn_;
  learner::ReplayBuffer& replay_;
  bool with_extras_;
  int batch_size_;
  RandomStream rng_;
  learner::Batch batch_;
};

/// A2C on fresh n-step samples (OnPolicyTrainee); the replay is not used.
class A2cAlgorithm : public Algorithm {
 public:
  A2cAlgorithm(const fleet::FleetConfig& c, const nets::NetworkShape& shape, const std::string& device)
      : a2c_(c, shape, device) {}

  learner::Trainer& trainer() override { return a2c_.trainer; }
  bool replays() const override { return false; }
  void store(const msg::AgentStep& s) override {
    if (!s.final_observation()) a2c_.push(s);  // A2C's n-step returns treat the time limit as before
  }
  bool update(int64_t policy_version, double* loss) override { return a2c_.train_once(policy_version, loss); }
  size_t held() const override {
    const learner::OnPolicyStats s = a2c_.buffer.stats();
    return s.ready + s.waiting;
  }
  size_t held_capacity() const override { return static_cast<size_t>(a2c_.buffer_capacity()); }
  uint64_t rejected() const override { return a2c_.rejected(); }
  nlohmann::json stats() const override { return a2c_.stats(); }
  std::string summary() const override { return a2c_.summary(); }
  std::string describe(const fleet::FleetConfig& c) const override {
    return "A2C, n-step " + std::to_string(c.learner.a2c.n_steps) + ", batch " + std::to_string(c.learner.a2c.batch_size) +
           " fresh samples per update, data at most " + std::to_string(c.learner.a2c.max_policy_lag) +
           " policy version(s) old";
  }

 private:
  OnPolicyTrainee a2c_;
};

}  // namespace

bool algorithm_replays(const fleet::FleetConfig& c) { return learner::algorithm_family(c.learner.algorithm).replays; }

std::unique_ptr<Algorithm> make_algorithm(const fleet::FleetConfig& c, const nets::NetworkShape& shape,
                                          const std::string& device, learner::ReplayBuffer& replay, bool with_extras) {
  switch (learner::algorithm_family(c.learner.algorithm).family) {
    case learner::Family::kA2c:
      return std::make_unique<A2cAlgorithm>(c, shape, device);
    case learner::Family::kDqn:
      break;
  }
  return std::make_unique<DqnAlgorithm>(c, shape, device, replay, with_extras);
}

}  // namespace foresight::learner_app
