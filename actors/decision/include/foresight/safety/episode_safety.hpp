// Per-episode counts of what the safety prioritizer did, over an environment's AVs: actions it
// masked as unsafe and steps where no action was safe (the fallback). The actor and the evaluator
// add each policy step's choices and write the totals into the episode's metrics.
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/safety/prioritizer.hpp"

#include <vector>

namespace foresight::safety {

struct EpisodeSafety {
  int masked = 0, fallbacks = 0;
  void add(const SafeChoice& c) {
    masked += static_cast<int>(c.masked.size());
    fallbacks += c.fallback ? 1 : 0;
  }
  void add(const std::vector<SafeChoice>& choices) {
    for (const SafeChoice& c : choices) add(c);
  }
  /// Writes the totals into `m` and starts the next episode at zero.
  void finish(env::EpisodeMetrics* m) {
    m->masked = masked;
    m->fallbacks = fallbacks;
    masked = fallbacks = 0;
  }
};

}  // namespace foresight::safety
