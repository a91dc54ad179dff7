#include "coordinator/optimizers/stall.hpp"

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

std::vector<GenerationRecord> curve(std::initializer_list<double> best_so_far) {
  std::vector<GenerationRecord> h;
  for (double b : best_so_far) {
    GenerationRecord r;
    r.generation = static_cast<int>(h.size());
    r.best_so_far = b;
    h.push_back(r);
  }
  return h;
}

TEST(Stall, NeedsMoreGenerationsThanTheWindow) {
  EXPECT_FALSE(stalled(curve({5, 5, 5}), 3, 0.1, 1.0));
  EXPECT_TRUE(stalled(curve({5, 5, 5, 5}), 3, 0.1, 1.0));
}

TEST(Stall, MatlabFloorMakesTheToleranceAbsoluteNearZero) {
  EXPECT_TRUE(stalled(curve({1e-3, 5e-4, 2e-4}), 2, 1e-3, 1.0));   // improved 8e-4 < 1e-3 · 1
  EXPECT_FALSE(stalled(curve({1e-3, 5e-4, 2e-4}), 2, 1e-3, 0.0));  // relatively, 80 %
  EXPECT_FALSE(stalled(curve({100, 99, 98}), 2, 1e-3, 1.0));       // 2 % of 100
  EXPECT_TRUE(stalled(curve({100, 99.99, 99.95}), 2, 1e-3, 1.0));  // 0.05 %
}

TEST(Stall, ABestOfExactlyZeroStallsOnceItStopsImproving) {
  EXPECT_TRUE(stalled(curve({0, 0, 0}), 2, 1e-3, 0.0));
  EXPECT_FALSE(stalled(curve({0, -1, -2}), 2, 1e-3, 0.0));
}

TEST(Stall, ZeroToleranceNeverStalls) {
  EXPECT_FALSE(stalled(curve({1, 1, 1, 1}), 2, 0.0, 1.0));
}

}  // namespace
}  // namespace gripfarm
