// The environment's hot loop does not allocate: operator new is counted while stepping several
// environments after a warm-up episode.
#include "foresight/env/env.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

static std::atomic<long> g_allocations{0};

static std::atomic<bool> g_trap{false};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (g_trap) std::abort();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace foresight::env;
using namespace foresight::sim;

TEST(HotLoop, steppingEnvironmentsDoesNotAllocate) {
  for (auto kind : {ScenarioKind::kHighway, ScenarioKind::kMerge, ScenarioKind::kExit, ScenarioKind::kRoundabout}) {
    std::vector<MultiAgentEnv> envs;
    envs.reserve(2);
    envs.emplace_back(default_env_config(kind));
    envs.emplace_back(default_env_config(kind));
    std::vector<MetaAction> actions(envs[0].agent_count(), MetaAction::kFaster);
    for (auto& e : envs) {  // warm-up: buffers reach their size
      e.reset(1);
      while (!e.episode_done()) e.step(actions.data());
      e.reset(1);
    }
    const long before = g_allocations.load();
    g_trap = std::getenv("FORESIGHT_TRAP_ALLOC") != nullptr;
    for (int k = 0; k < 8; ++k) {
      for (auto& e : envs) {
        if (!e.episode_done()) e.step(actions.data());
      }
    }
    g_trap = false;
    EXPECT_EQ(g_allocations.load() - before, 0) << scenario_names()[static_cast<int>(kind)];
  }
}
