// penalty_for (common/penalties.hpp): the one rule for scoring a process failure. The scenario's
// two penalties are set to distinct values so a reason scored by the wrong one shows.

#include <gtest/gtest.h>

#include <stdexcept>

#include "common/penalties.hpp"

namespace gripfarm {
namespace {

Scenario with_distinct_penalties() {
  Scenario s;
  s.penalties.timeout = 12.5;
  s.penalties.crashed = 77.0;
  return s;
}

void expect_penalty(const EvalResult& r, Reason reason, double fitness) {
  EXPECT_TRUE(r.penalised);
  EXPECT_EQ(r.reason, reason);
  EXPECT_EQ(r.fitness, fitness);
  EXPECT_EQ(r.thesis_fitness, fitness);
  EXPECT_FALSE(r.lift);
}

TEST(PenaltyFor, ATimeoutScoresTheTimerPenalty) {
  expect_penalty(penalty_for(with_distinct_penalties(), Reason::kTimeout), Reason::kTimeout, 12.5);
}

TEST(PenaltyFor, ALostJobScoresTheTimerPenaltyAsTheCoordinatorDoes) {
  expect_penalty(penalty_for(with_distinct_penalties(), Reason::kLost), Reason::kLost, 12.5);
}

TEST(PenaltyFor, ACrashScoresTheCrashPenalty) {
  expect_penalty(penalty_for(with_distinct_penalties(), Reason::kCrashed), Reason::kCrashed, 77.0);
}

TEST(PenaltyFor, TheDefaultsAreTheThesisFortyForEither) {
  expect_penalty(penalty_for(Scenario{}, Reason::kTimeout), Reason::kTimeout, 40.0);
  expect_penalty(penalty_for(Scenario{}, Reason::kCrashed), Reason::kCrashed, 40.0);
}

TEST(PenaltyFor, RefusesAReasonThatIsNoProcessFailure) {
  EXPECT_THROW(penalty_for(with_distinct_penalties(), Reason::kTipGap), std::invalid_argument);
  EXPECT_THROW(penalty_for(with_distinct_penalties(), Reason::kNone), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm
