// The semi-sequential schedule (paper Algorithm 4): phases, training slot, w- dissemination at a
// phase change, broadcast cadence and epsilon.
#include "foresight/learner/schedule.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

using foresight::learner::ScheduleConfig;
using foresight::learner::ScheduleStep;
using foresight::learner::SemiSequentialSchedule;

namespace {
ScheduleConfig three_slots() {
  return ScheduleConfig{/*slots*/ 3, /*phase_updates*/ 10, /*publish_every*/ 4, /*epsilon_start*/ 1.0, /*epsilon_end*/ 0.1,
                        /*epsilon_decay_steps*/ 100};
}
}  // namespace

TEST(SemiSequentialSchedule, changesPhaseEveryPhaseUpdatesAndCyclesTheSlots) {
  SemiSequentialSchedule s(three_slots());
  std::vector<uint32_t> slots;
  std::vector<int64_t> changes;
  for (int64_t u = 1; u <= 40; ++u) {
    const ScheduleStep step = s.after_update(u);
    if (step.phase_changed) changes.push_back(u);
    slots.push_back(s.training_slot());
  }
  EXPECT_EQ(changes, (std::vector<int64_t>{10, 20, 30, 40}));
  EXPECT_EQ(s.phase(), 4u);
  EXPECT_EQ(slots[8], 0u);   // update 9: phase 0
  EXPECT_EQ(slots[9], 1u);   // update 10: phase 1
  EXPECT_EQ(slots[19], 2u);  // update 20: phase 2
  EXPECT_EQ(slots[29], 0u);  // update 30: phase 3 -> slot 0 again
}

TEST(SemiSequentialSchedule, disseminatesFrozenWeightsOnlyAtAPhaseChange) {
  SemiSequentialSchedule s(three_slots());
  int online = 0, frozen = 0;
  for (int64_t u = 1; u <= 20; ++u) {
    const ScheduleStep step = s.after_update(u);
    online += step.publish_online;
    frozen += step.publish_frozen;
    // w- = w+ goes out together with w+ (the same version), never alone
    if (step.publish_frozen) {
      EXPECT_TRUE(step.publish_online && step.phase_changed) << u;
    }
    if (step.phase_changed) {
      EXPECT_TRUE(step.publish_frozen) << u;
    }
  }
  EXPECT_EQ(frozen, 2);  // updates 10 and 20
  // w+ every 4 updates (4, 8, 12, 16, 20) and at the phase change of update 10
  EXPECT_EQ(online, 6);
}

TEST(SemiSequentialSchedule, resumesAtTheCheckpointsPhase) {
  SemiSequentialSchedule s(three_slots(), /*phase=*/5, /*updates=*/1000);
  EXPECT_EQ(s.training_slot(), 2u);
  for (int64_t u = 1001; u < 1010; ++u) EXPECT_FALSE(s.after_update(u).phase_changed);
  EXPECT_TRUE(s.after_update(1010).phase_changed);
  EXPECT_EQ(s.phase(), 6u);
  EXPECT_EQ(s.training_slot(), 0u);
}

TEST(SemiSequentialSchedule, epsilonFallsLinearlyWithEnvironmentStepsThenStays) {
  const SemiSequentialSchedule s(three_slots());
  EXPECT_DOUBLE_EQ(s.epsilon(0), 1.0);
  EXPECT_NEAR(s.epsilon(50), 0.55, 1e-12);
  EXPECT_DOUBLE_EQ(s.epsilon(100), 0.1);
  EXPECT_DOUBLE_EQ(s.epsilon(100000), 0.1);
}

// Algorithm 4: no AV acts with weights older than one phase. w- (the frozen model) is published at
// the start (w_ini) and at every phase change, so at any update the frozen weights the non-training
// slots act with were made at most phase_updates updates before; and every slot gets its turn.
TEST(SemiSequentialSchedule, frozenWeightsAreNeverOlderThanOnePhase) {
  for (const int64_t phase : {1, 7, 100}) {
    ScheduleConfig c = three_slots();
    c.phase_updates = phase;
    SemiSequentialSchedule s(c);
    int64_t frozen_made_at = 0;  // w_ini, published before the first update
    int64_t max_age = 0;
    std::vector<int> turns(3, 0);
    for (int64_t u = 1; u <= 30 * phase; ++u) {
      const ScheduleStep step = s.after_update(u);
      if (step.publish_frozen) frozen_made_at = u;
      max_age = std::max(max_age, u - frozen_made_at);
      if (step.phase_changed) ++turns[s.training_slot()];
    }
    EXPECT_LE(max_age, phase - 1) << phase;  // a phase of `phase` updates ends with w- = w+
    EXPECT_EQ(s.phase(), 30u) << phase;
    EXPECT_EQ(turns, (std::vector<int>{10, 10, 10})) << phase;
  }
}

TEST(SemiSequentialSchedule, rejectsAnInvalidConfig) {
  ScheduleConfig c = three_slots();
  c.slots = 0;
  EXPECT_THROW(SemiSequentialSchedule{c}, std::invalid_argument);
  c = three_slots();
  c.phase_updates = 0;
  EXPECT_THROW(SemiSequentialSchedule{c}, std::invalid_argument);
  c = three_slots();
  c.epsilon_decay_steps = 0;
  EXPECT_THROW(SemiSequentialSchedule{c}, std::invalid_argument);
}
