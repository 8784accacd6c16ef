#include "on_policy_trainee.hpp"

#include "foresight/common/log.hpp"

#include <sstream>

namespace foresight::learner_app {

OnPolicyTrainee::OnPolicyTrainee(const fleet::FleetConfig& c, const nets::NetworkShape& shape,
                                 const std::string& device)
    : trainer(shape, c.learner.a2c, device, 12345),
      buffer(shape, c.learner.a2c, c.env.observation.frame_value_max()),
      batch_size_(c.learner.a2c.batch_size) {}

void OnPolicyTrainee::push(const msg::AgentStep& s) {
  buffer.push(s.stream(), static_cast<int>(s.t()), s.frame().data(), s.frame().size(), s.action(), s.reward(),
              s.done(), s.unsafe(), s.policy_version());
}

bool OnPolicyTrainee::train_once(int64_t version, double* loss) {
  if (!buffer.take(batch_size_, version, &batch_)) return false;
  try {
    *loss = trainer.update(batch_);
  } catch (const learner::NonFiniteLossError& e) {
    log::warn("learner: skipped an update: ", e.what());
  }
  if (trainer.updates() % 100 == 0) log::info("learner: ", summary());
  return true;
}

uint64_t OnPolicyTrainee::rejected() const {
  const learner::OnPolicyStats s = buffer.stats();
  uint64_t n = 0;
  for (int i = 1; i < learner::kPushResultCount; ++i) n += s.rejected[i];
  return n;
}

nlohmann::json OnPolicyTrainee::stats() const {
  const learner::OnPolicyStats s = buffer.stats();
  const learner::A2cUpdateStats& u = trainer.last_update();
  return {{"a2c_samples", s.samples},
          {"a2c_used", s.used},
          {"a2c_stale_dropped", s.stale_dropped},
          {"a2c_incomplete_dropped", s.incomplete_dropped},
          {"a2c_overflow_dropped", s.overflow_dropped},
          {"a2c_rejected", rejected()},
          {"a2c_ready", s.ready},
          {"a2c_waiting", s.waiting},
          {"a2c_skipped_updates", trainer.skipped_updates()},
          {"a2c_last_entropy", u.entropy},
          {"a2c_last_value_loss", u.value_loss},
          {"a2c_last_policy_loss", u.policy_loss}};
}

std::string OnPolicyTrainee::summary() const {
  const learner::OnPolicyStats s = buffer.stats();
  const learner::A2cUpdateStats& u = trainer.last_update();
  std::ostringstream o;
  o << "a2c: " << trainer.updates() << " updates, samples used " << s.used << ", stale dropped " << s.stale_dropped
    << ", incomplete " << s.incomplete_dropped << ", overflow " << s.overflow_dropped << ", ready " << s.ready
    << "; last loss " << u.loss << " (policy " << u.policy_loss << ", value " << u.value_loss << ", entropy "
    << u.entropy << " nats), mean V " << u.mean_value << ", mean G " << u.mean_return;
  return o.str();
}

}  // namespace foresight::learner_app
