// A run's largest strain from its phases' (worker/phases/strain_tracker.hpp): the largest wins,
// and on a tie the earlier phase stays, as one tracker watching every step would keep it.

#include <gtest/gtest.h>

#include "worker/phases/strain_tracker.hpp"

namespace gripfarm {
namespace {

StrainReport strain_in(const char* phase, double strain) {
  StrainReport r;
  r.max_strain = strain;
  r.phase = phase;
  return r;
}

TEST(StrainTracker, ALaterPhaseReplacesTheReportOnlyWithALargerStrain) {
  StrainTracker run;
  run.add(strain_in("descent", 0.01));
  run.add(strain_in("hold", 0.005));
  EXPECT_EQ(run.report.phase, "descent");
  run.add(strain_in("lift", 0.01));
  EXPECT_EQ(run.report.phase, "descent") << "a tie keeps the earlier phase";
  run.add(strain_in("pull", 0.02));
  EXPECT_EQ(run.report.phase, "pull");
  EXPECT_EQ(run.report.max_strain, 0.02);
}

TEST(StrainTracker, TheGradeIsTheViolationOverTheLimitAndZeroWithinIt) {
  EXPECT_EQ(strain_grade(strain_in("hold", 0.01), 0.02), 0.0);
  // Twice the limit: a violation of one limit, graded 1 / (1 + 1).
  EXPECT_DOUBLE_EQ(strain_grade(strain_in("hold", 0.04), 0.02), 0.5);
}

}  // namespace
}  // namespace gripfarm
