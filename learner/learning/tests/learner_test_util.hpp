// Small builders shared by the learner tests.
#pragma once

#include "foresight/common/random.hpp"
#include "foresight/nets/network_shape.hpp"
#include "foresight/learner/replay_buffer.hpp"

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

namespace foresight::learner::testing {

/// The smallest shape every layer can be planned for: conv1 spans 8x8, all later layers clamp.
inline nets::NetworkShape tiny_shape(int frames = 2) { return nets::NetworkShape{1, frames, 8, 8, 5}; }

inline std::vector<float> random_floats(size_t n, RandomStream& rng) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.uniform());
  return v;
}

/// A batch of random stacks in [0, 1] with random actions, rewards and dones.
inline Batch random_batch(const nets::NetworkShape& shape, int size, uint64_t seed) {
  RandomStream rng(seed, 1);
  Batch b;
  b.shape = shape;
  b.size = size;
  b.states = random_floats(static_cast<size_t>(size * shape.stack_floats()), rng);
  b.next_states = random_floats(static_cast<size_t>(size * shape.stack_floats()), rng);
  for (int i = 0; i < size; ++i) {
    b.actions.push_back(rng.integer(shape.actions));
    b.rewards.push_back(static_cast<float>(rng.uniform(-1.0, 1.0)));
    b.dones.push_back(rng.uniform() < 0.2 ? 1.0f : 0.0f);
  }
  return b;
}

/// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() /
            ("foresight_learner_" + tag + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  const std::filesystem::path& path() const { return path_; }
  std::vector<std::string> names() const {
    std::vector<std::string> n;
    for (const auto& e : std::filesystem::directory_iterator(path_)) n.push_back(e.path().filename().string());
    return n;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace foresight::learner::testing
