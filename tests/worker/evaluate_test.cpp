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
