// evaluate(), what a worker's child runs for every job: genes outside the physical ranges are an
// error (the worker answers the job with bad_job), never a simulation ODE aborts in.

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "tests/worker/bundled_designs.hpp"
#include "worker/evaluate.hpp"

namespace gripfarm {
namespace {

std::string error_of(const Scenario& s, const std::vector<double>& genes) {
  try {
    evaluate(s, genes);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Evaluate, GenesOutsideThePhysicalRangesAreRefusedNamingTheGene) {
  const Scenario s = test::bundled("cylinder");
  EXPECT_EQ(error_of(s, {9, 3, 1e29, 3, 5, 3, 5, 35}),
            "genes.l2 = 1e+29: must be in [0.1, 500] mm");
  EXPECT_EQ(error_of(s, {9, 3, 9, 3, 1e-300, 3, 5, 35}),
            "genes.l3 = 1e-300: must be in [0.1, 500] mm");
  EXPECT_EQ(error_of(s, {9, 3, 9, 3, 5, 3, 5, 181}),
            "genes.beta = 181: must be in [-180, 180] deg");
}

TEST(Evaluate, GenesOutsideTheScenarioBoundsButInsideTheRangesAreEvaluated) {
  // The coordinator's optimisers keep genes in the bounds; a worker does not second-guess them.
  const Scenario s = test::bundled("cylinder");
  ASSERT_GT(11, s.bounds.upper[0]);
  const EvalResult r = evaluate(s, {11, 3, 9, 3, 5, 3, 5, 35});
  EXPECT_TRUE(r.simulated || r.penalised);
}

}  // namespace
}  // namespace gripfarm

namespace gripfarm {
namespace {

/// The solid cylinder's example design, then a start height.
std::vector<double> placed_design(const Scenario& s, double pos_ground_mm) {
  const auto a = s.example_genes->to_array();
  std::vector<double> design(a.begin(), a.end());
  design.push_back(pos_ground_mm);
  return design;
}

TEST(Evaluate, AStartHeightGeneSimulatesAsTheScenarioPlacedThere) {
  const Scenario s = test::solid_bundled(
      "cylinder", {R"(extra_genes=[{"key":"environment.pos_ground_mm","lower":70,"upper":110}])"});
  std::vector<double> heights_differ;
  for (const double height : {84.0, 96.0}) {
    const EvalResult chosen = evaluate(s, placed_design(s, height));
    const Scenario fixed =
        test::solid_bundled("cylinder", {"environment.pos_ground_mm=" + std::to_string(height)});
    const auto a = fixed.example_genes->to_array();
    const EvalResult expected = evaluate(fixed, std::vector<double>(a.begin(), a.end()));
    EXPECT_EQ(chosen.fitness, expected.fitness) << height;
    EXPECT_EQ(chosen.f_hold_n, expected.f_hold_n) << height;
    EXPECT_EQ(chosen.reason, expected.reason) << height;
    EXPECT_EQ(chosen.peak_push_n, expected.peak_push_n) << height;
    heights_differ.push_back(chosen.f_hold_n);
  }
  // The height matters: the two placements hold differently (else the test proves nothing).
  ASSERT_EQ(heights_differ.size(), 2u);
  EXPECT_NE(heights_differ[0], heights_differ[1]);
}

}  // namespace
}  // namespace gripfarm
