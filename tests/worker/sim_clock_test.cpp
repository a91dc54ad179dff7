// The simulated clock (worker/trace.hpp): steps and time advance together, the time summed from
// the run's start, and the pull-out's stage summed from its own start.

#include <gtest/gtest.h>

#include "worker/trace.hpp"

namespace gripfarm {
namespace {

TEST(SimClock, EachTickCountsAStepAndAddsItsTimeToTheStartTime) {
  SimClock clock(1.5);
  EXPECT_EQ(clock.steps(), 0);
  EXPECT_EQ(clock.time_s(), 1.5);
  // Quarters are exact in binary: n ticks of dt are exactly n × dt later.
  for (int k = 0; k < 8; ++k) clock.tick(0.25);
  EXPECT_EQ(clock.steps(), 8);
  EXPECT_EQ(clock.stage_steps(), 8);
  EXPECT_EQ(clock.time_s(), 1.5 + 8 * 0.25);
}

TEST(SimClock, TheFirstStageSumsItsTicksOntoTheStartTimeOneByOne) {
  SimClock clock(0.1);
  clock.tick(0.2);
  clock.tick(0.3);
  // (0.1 + 0.2) + 0.3 differs from 0.1 + (0.2 + 0.3) in the last bit.
  ASSERT_NE((0.1 + 0.2) + 0.3, 0.1 + (0.2 + 0.3));
  EXPECT_EQ(clock.time_s(), (0.1 + 0.2) + 0.3);
}

TEST(SimClock, ANewStageKeepsTheTimeAndSumsItsOwnTicksFromZero) {
  SimClock clock(0.05);
  clock.tick(0.05);
  const double stage_start = clock.time_s();
  clock.start_stage();
  EXPECT_EQ(clock.time_s(), stage_start);
  EXPECT_EQ(clock.stage_steps(), 0);
  EXPECT_EQ(clock.steps(), 1);
  clock.tick(0.2);
  clock.tick(0.3);
  EXPECT_EQ(clock.stage_steps(), 2);
  EXPECT_EQ(clock.steps(), 3);
  EXPECT_EQ(clock.time_s(), stage_start + (0.2 + 0.3));
}

}  // namespace
}  // namespace gripfarm
