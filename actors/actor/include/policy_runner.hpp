// The actor's decision policy (decision::Policy: which AV acts with w+ or w-, epsilon-greedy,
// the HPN chain, the prioritizer's proposals; the evaluator uses the same class) and the weights
// it loads from the learner's broadcasts (WeightsInbox): VFN w+ and w-, the HPN for VFN+P.
#pragma once

#include "weights_inbox.hpp"

#include "foresight/decision/policy.hpp"

#include <cstdint>
#include <vector>

namespace foresight::actor {

using decision::acts_online;

class PolicyRunner : public decision::Policy {
 public:
  PolicyRunner(const nets::NetworkShape& shape, const std::string& device, uint32_t actor_id);
  /// Loads whatever new weights the inbox holds (a bad blob is logged, reported to the inbox and
  /// the old weights kept).
  void load_new_weights(WeightsInbox& inbox);

 private:
  uint32_t actor_id_;
  std::vector<uint8_t> blob_;
};

}  // namespace foresight::actor
