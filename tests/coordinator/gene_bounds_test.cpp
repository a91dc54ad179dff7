#include "coordinator/optimizers/gene_bounds.hpp"

#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

const Bounds kBounds{{-1.0, 0.0}, {1.0, 10.0}};

TEST(GeneBounds, MalformedBoundsAreRejected) {
  EXPECT_THROW(check_bounds(Bounds{}), std::invalid_argument);
  EXPECT_THROW(check_bounds(Bounds{{0.0}, {1.0, 2.0}}), std::invalid_argument);
  EXPECT_THROW(check_bounds(Bounds{{2.0}, {1.0}}), std::invalid_argument);
  EXPECT_THROW(check_bounds(Bounds{{0.0}, {std::numeric_limits<double>::infinity()}}),
               std::invalid_argument);
  EXPECT_NO_THROW(check_bounds(Bounds{{1.0}, {1.0}}));
}

TEST(GeneBounds, WithoutAnInitRangeTheFirstPopulationSpansTheBounds) {
  const Bounds range = initial_range(GaOptions{}, kBounds);
  EXPECT_EQ(range.lower, kBounds.lower);
  EXPECT_EQ(range.upper, kBounds.upper);
}

TEST(GeneBounds, AnInitRangeReachingOutsideTheBoundsIsClippedToThem) {
  GaOptions o;
  o.init_lower = {-5.0, 2.0};
  o.init_upper = {0.5, 50.0};
  const Bounds range = initial_range(o, kBounds);
  EXPECT_EQ(range.lower, (GeneVector{-1.0, 2.0}));
  EXPECT_EQ(range.upper, (GeneVector{0.5, 10.0}));
}

TEST(GeneBounds, AnInitRangeEntirelyOutsideTheBoundsOrOfTheWrongLengthIsRejected) {
  GaOptions o;
  o.init_lower = {2.0, 0.0};
  o.init_upper = {3.0, 1.0};
  EXPECT_THROW(initial_range(o, kBounds), std::invalid_argument);
  o.init_lower = {0.0};
  o.init_upper = {0.5};
  EXPECT_THROW(initial_range(o, kBounds), std::invalid_argument);
}

TEST(GeneBounds, RandomPointsLieInsideTheirRange) {
  Engine engine(9);
  for (int k = 0; k < 1000; ++k) {
    const GeneVector x = random_point(kBounds, engine);
    EXPECT_GE(x[0], -1.0);
    EXPECT_LT(x[0], 1.0);
    EXPECT_GE(x[1], 0.0);
    EXPECT_LT(x[1], 10.0);
  }
}

TEST(GeneBounds, ClippingMovesGenesOntoTheNearestBound) {
  GeneVector x{-3.0, 4.0};
  clip_into(x, kBounds);
  EXPECT_EQ(x, (GeneVector{-1.0, 4.0}));
}

TEST(GeneBounds, ReflectionMirrorsAtTheCrossedBoundHoweverFarOut) {
  GeneVector x{1.25, -2.0};
  reflect_into(x, kBounds);
  EXPECT_DOUBLE_EQ(x[0], 0.75);
  EXPECT_DOUBLE_EQ(x[1], 2.0);
  GeneVector far{7.5, 1e6 + 3.0};  // 7.5 → −5.5 → 3.5 → −1.5 → −0.5
  reflect_into(far, kBounds);
  EXPECT_DOUBLE_EQ(far[0], -0.5);
  EXPECT_NEAR(far[1], 3.0, 1e-6);
}

}  // namespace
}  // namespace gripfarm
