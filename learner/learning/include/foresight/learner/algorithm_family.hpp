// The learning algorithms' families (the fleet config's `learner.algorithm`), one table: each
// family's name, the network head it trains and whether it learns from the replay. The fleet
// config validates the key against it and takes the network head from it; the learner's
// algorithm factory (learner/app/src/algorithm.cpp, make_algorithm) builds the algorithm of a
// family. Torch-free.
#pragma once

#include "foresight/nets/network_shape.hpp"

#include <string>
#include <vector>

namespace foresight::learner {

enum class Family { kDqn, kA2c };

struct FamilyTraits {
  Family family;
  const char* name;  ///< the value of learner.algorithm
  nets::Head head;   ///< the network it trains: Q-values (DQN) or an actor-critic's logits and value
  bool replays;      ///< learns from the experience replay (off-policy); false: from fresh samples only
};

/// Every family, in the order `learner.algorithm` lists them.
const std::vector<FamilyTraits>& algorithm_families();
/// Their names ({"dqn", "a2c"}), for the config reader's choice.
std::vector<std::string> algorithm_names();
/// The family named `name`; throws std::invalid_argument on an unknown one (the config reader has
/// refused it before).
const FamilyTraits& algorithm_family(const std::string& name);

}  // namespace foresight::learner
