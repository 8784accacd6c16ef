#include "foresight/fleet/seeds.hpp"

namespace foresight::fleet {

namespace {
constexpr uint64_t kActorStride = 1000003ULL;
constexpr uint64_t kFleetStride = 1000000007ULL;
constexpr uint64_t kEnvStride = 7919ULL;
constexpr uint64_t kEpisodeStride = 104729ULL;
}  // namespace

uint64_t first_training_seed(int actor, int fleet_seed) {
  return static_cast<uint64_t>(actor) * kActorStride + static_cast<uint64_t>(fleet_seed) * kFleetStride;
}

uint64_t training_episode_seed(uint64_t first, int env, uint64_t episode) {
  return first + static_cast<uint64_t>(env) * kEnvStride + episode * kEpisodeStride;
}

uint64_t training_seed_overlap(uint64_t lo, uint64_t n, int actors, int envs, int fleet_seed, uint64_t episodes) {
  if (n == 0 || episodes == 0) return 0;
  const uint64_t hi = lo + n;  // exclusive
  uint64_t count = 0;
  for (int a = 0; a < actors; ++a) {
    for (int e = 0; e < envs; ++e) {
      const uint64_t base = training_episode_seed(first_training_seed(a, fleet_seed), e, 0);
      if (base >= hi) continue;
      // episodes k in [k0, k1] with lo <= base + k x stride < hi
      const uint64_t k0 = base >= lo ? 0 : (lo - base + kEpisodeStride - 1) / kEpisodeStride;
      const uint64_t k1 = (hi - 1 - base) / kEpisodeStride;
      const uint64_t last = k1 < episodes - 1 ? k1 : episodes - 1;
      if (last >= k0) count += last - k0 + 1;
    }
  }
  return count;
}

}  // namespace foresight::fleet
