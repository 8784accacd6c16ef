#include "foresight/learner/algorithm_family.hpp"

#include <stdexcept>

namespace foresight::learner {

const std::vector<FamilyTraits>& algorithm_families() {
  static const std::vector<FamilyTraits> families{
      {Family::kDqn, "dqn", nets::Head::kQ, true},
      {Family::kA2c, "a2c", nets::Head::kActorCritic, false},
  };
  return families;
}

std::vector<std::string> algorithm_names() {
  std::vector<std::string> names;
  for (const FamilyTraits& f : algorithm_families()) names.emplace_back(f.name);
  return names;
}

const FamilyTraits& algorithm_family(const std::string& name) {
  for (const FamilyTraits& f : algorithm_families())
    if (name == f.name) return f;
  throw std::invalid_argument("unknown learning algorithm '" + name + "'");
}

}  // namespace foresight::learner
