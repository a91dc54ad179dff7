#include "coordinator/optimizers/crossover.hpp"

#include <algorithm>
#include <stdexcept>

#include <gtest/gtest.h>

namespace gripfarm {
namespace {

const Bounds kBounds{GeneVector(6, -1.0), GeneVector(6, 1.0)};
const GeneVector kP1{-0.9, -0.5, 0.0, 0.2, 0.7, 1.0};
const GeneVector kP2{0.9, 0.5, 0.0, -0.2, -1.0, 0.8};

TEST(Crossover, ScatteredTakesEachGeneFromOneParentAndMixesBoth) {
  Engine engine(5);
  bool from1 = false, from2 = false;
  for (int k = 0; k < 20; ++k) {
    const GeneVector child = scattered_crossover(kP1, kP2, engine);
    for (std::size_t i = 0; i < child.size(); ++i) {
      EXPECT_TRUE(child[i] == kP1[i] || child[i] == kP2[i]);
      from1 |= child[i] == kP1[i] && kP1[i] != kP2[i];
      from2 |= child[i] == kP2[i] && kP1[i] != kP2[i];
    }
  }
  EXPECT_TRUE(from1 && from2);
}

TEST(Crossover, IntermediateChildrenLieBetweenTheirParentsGeneByGene) {
  Engine engine(5);
  for (int k = 0; k < 100; ++k) {
    const GeneVector child = intermediate_crossover(kP1, kP2, engine);
    for (std::size_t i = 0; i < child.size(); ++i) {
      EXPECT_GE(child[i], std::min(kP1[i], kP2[i]));
      EXPECT_LE(child[i], std::max(kP1[i], kP2[i]));
    }
  }
}

TEST(Crossover, BlendReachesAQuarterBeyondEitherParentButNeverLeavesTheBounds) {
  Engine engine(5);
  const GeneVector p1{-0.2, 0.0};
  const GeneVector p2{0.2, 0.9};
  const Bounds bounds{{-1.0, -1.0}, {1.0, 1.0}};
  double lo = 1, hi = -1;
  for (int k = 0; k < 2000; ++k) {
    const GeneVector child = blend_crossover(p1, p2, bounds, engine);
    lo = std::min(lo, child[0]);
    hi = std::max(hi, child[0]);
    EXPECT_LE(child[1], 1.0);  // 0.9 + 0.25·0.9 would leave the bounds: clipped
    EXPECT_GE(child[1], -0.225 - 1e-12);
  }
  EXPECT_NEAR(lo, -0.3, 0.01);  // −0.2 − 0.25·0.4
  EXPECT_NEAR(hi, 0.3, 0.01);
  EXPECT_GE(lo, -0.3 - 1e-12);
  EXPECT_LE(hi, 0.3 + 1e-12);
}

TEST(Crossover, KindNamesAreParsedAndUnknownNamesRejected) {
  EXPECT_EQ(crossover_kind("scattered"), CrossoverKind::kScattered);
  EXPECT_EQ(crossover_kind("intermediate"), CrossoverKind::kIntermediate);
  EXPECT_EQ(crossover_kind("blend"), CrossoverKind::kBlend);
  EXPECT_THROW(crossover_kind("uniform"), std::invalid_argument);
}

TEST(Crossover, EveryKindKeepsChildrenOfFeasibleParentsFeasible) {
  Engine engine(11);
  for (CrossoverKind kind :
       {CrossoverKind::kScattered, CrossoverKind::kIntermediate, CrossoverKind::kBlend}) {
    for (int k = 0; k < 200; ++k) {
      const GeneVector child = crossover(kind, kP1, kP2, kBounds, engine);
      for (double g : child) {
        EXPECT_GE(g, -1.0);
        EXPECT_LE(g, 1.0);
      }
    }
  }
}

}  // namespace
}  // namespace gripfarm
