// The coordinator's bookkeeping of designs that wait for their cases (coordinator/run/robust_designs.hpp).

#include <gtest/gtest.h>

#include "coordinator/run/robust_designs.hpp"

namespace gripfarm::test {
namespace {

VariantOutcome outcome(double safety_factor) {
  return VariantOutcome{safety_factor, safety_factor >= 1, 1 / safety_factor};
}

TEST(RobustDesigns, ADesignIsCompleteOnceEveryCaseIsInEachCountedOnce) {
  RobustDesigns designs;
  const auto waiters = designs.add("design-a", 7, 3);
  ASSERT_TRUE(waiters);
  ASSERT_EQ(waiters->size(), 3u);
  for (std::uint64_t w : *waiters) EXPECT_TRUE(RobustDesigns::is_case_waiter(w));
  EXPECT_FALSE(RobustDesigns::is_case_waiter(7));
  EXPECT_FALSE(designs.add("design-a", 9, 3)) << "the same design is waited for once";

  EXPECT_FALSE(designs.record((*waiters)[2], outcome(3.0)));
  EXPECT_FALSE(designs.record((*waiters)[2], outcome(99.0))) << "a second answer is ignored";
  EXPECT_FALSE(designs.record((*waiters)[0], outcome(1.0)));
  const auto done = designs.record((*waiters)[1], outcome(2.0));
  ASSERT_TRUE(done);
  EXPECT_EQ(done->key, "design-a");
  EXPECT_EQ(done->individuals, (std::vector<std::uint64_t>{7, 9}));
  ASSERT_EQ(done->outcomes.size(), 3u);
  EXPECT_EQ(done->outcomes[0].safety_factor, 1.0);
  EXPECT_EQ(done->outcomes[1].safety_factor, 2.0);
  EXPECT_EQ(done->outcomes[2].safety_factor, 3.0) << "the first answer counts";
  EXPECT_FALSE(designs.record((*waiters)[1], outcome(2.0))) << "a finished design is forgotten";
  const auto again = designs.add("design-a", 11, 3);
  ASSERT_TRUE(again) << "asked again after it finished: a new wait (the cache answers first)";
  EXPECT_NE((*again)[0], (*waiters)[0]);
}

}  // namespace
}  // namespace gripfarm::test
