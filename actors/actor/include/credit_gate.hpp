// The actor's side of the learner's rate limiter (learner/learning/include/foresight/learner/rate_limiter.hpp):
// the Schedule message grants each actor process a number of AV steps it may have sent to the
// learner instance it follows; the actor steps an environment only while what it has sent plus
// the environment's AV steps stays within the grant, and waits (counting the time) otherwise.
// An actor not yet listed (it joined late, or was quiet) may send the schedule's newcomer share
// beyond what it had sent when it first found itself missing. Pure: actor_main feeds it.
#pragma once

#include "foresightPubSubTypes.h"

#include <cstdint>
#include <limits>

namespace foresight::actor {

class CreditGate {
 public:
  /// `limited_at_start`: the fleet config turns the rate limiter on, so nothing is stepped before
  /// the learner's first grant (else the actor runs free until a schedule says otherwise).
  CreditGate(uint64_t instance, bool limited_at_start)
      : instance_(instance), limited_at_start_(limited_at_start), limited_(limited_at_start), allowed_(limited_at_start ? 0 : kAll) {}
  /// A new schedule of the learner followed; `sent` is what this actor has sent to it so far.
  void update(const foresight::msg::Schedule& s, uint64_t sent);
  /// A new learner instance: nothing sent to it yet, no grant until its schedule comes (as at the
  /// start). `resending`: AV steps this actor holds for it (batches the old learner did not
  /// acknowledge): until the new learner lists this actor, it may send those but step no further
  /// (no newcomer share): the learner grants others from its budget before those steps arrive, and
  /// the resumed learner of fleet_rate_limiter overshot its budget by them (1,048 for 1,000).
  void learner_replaced(uint64_t resending = 0);
  /// Whether `needed` more AV steps fit the grant after `sent`. Always true with the limiter off.
  bool allows(uint64_t sent, uint64_t needed) const { return !limited_ || sent + needed <= allowed_; }
  bool limited() const { return limited_; }
  uint64_t allowed() const { return allowed_; }

 private:
  static constexpr uint64_t kAll = std::numeric_limits<uint64_t>::max();
  uint64_t instance_;
  bool limited_at_start_;
  bool limited_;
  uint64_t allowed_;
  bool missing_ = false;
  uint64_t missing_base_ = 0;  ///< what had been sent when this actor first found itself unlisted
  bool resending_ = false;     ///< learner_replaced with steps to send again: no newcomer share until listed
};

}  // namespace foresight::actor
