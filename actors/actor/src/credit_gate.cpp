#include "credit_gate.hpp"

namespace foresight::actor {

void CreditGate::update(const msg::Schedule& s, uint64_t sent) {
  limited_ = s.rate_limited();
  if (!limited_) {
    allowed_ = kAll;
    missing_ = false;
    return;
  }
  const auto& ids = s.grant_instances();
  const auto& steps = s.grant_steps();
  for (size_t i = 0; i < ids.size() && i < steps.size(); ++i) {
    if (ids[i] != instance_) continue;
    allowed_ = steps[i];
    missing_ = false;
    resending_ = false;
    return;
  }
  if (!missing_) {
    missing_ = true;
    missing_base_ = sent;
  }
  allowed_ = missing_base_ + (resending_ ? 0 : s.grant_newcomer());
}

void CreditGate::learner_replaced(uint64_t resending) {
  limited_ = limited_at_start_;
  allowed_ = limited_at_start_ ? 0 : kAll;
  missing_ = false;
  missing_base_ = 0;
  resending_ = resending > 0;
}

}  // namespace foresight::actor
