// The fleet's episode seeds, in one place: which seeds a fleet trains on, which ones an evaluation
// may use as held out, and how many of an evaluation's seeds a given fleet could have trained on.
#pragma once

#include <cstdint>

namespace foresight::fleet {

/// The first evaluation seed by default (foresight-eval --seed): seeds 990,000,000 on are held out
/// from every fleet of fewer than 64 actors with fewer than 16 environments each that ran fewer than
/// 8,800 episodes per environment, whatever its fleet.seed (see training_seed_overlap).
constexpr uint64_t kHeldOutSeed = 990000000ULL;

/// Actor `actor`'s first episode seed in a fleet of seed `fleet_seed`: 1000003 x actor +
/// 1000000007 x fleet_seed.
uint64_t first_training_seed(int actor, int fleet_seed);

/// The seed of episode `episode` (0: the first) of environment `env` of an actor whose first
/// seed is `first`: first + 7919 x env + 104729 x episode.
uint64_t training_episode_seed(uint64_t first, int env, uint64_t episode);

/// How many of the consecutive seeds [lo, lo + n) are training seeds of a fleet with `actors`
/// actors of `envs` environments each, seed `fleet_seed`, that ran at most `episodes` episodes per
/// environment. Exact, in O(actors x envs).
uint64_t training_seed_overlap(uint64_t lo, uint64_t n, int actors, int envs, int fleet_seed, uint64_t episodes);

}  // namespace foresight::fleet
