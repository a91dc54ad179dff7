// Extra genes (common/extra_genes.hpp, docs/scenario.md): environment values the optimiser
// chooses. The scenario reads them strictly, a design's values reach the environment, and a
// design that would drive E into the ground is refused at its boundary, on both sides.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "common/extra_genes.hpp"
#include "common/robust_objective.hpp"

namespace gripfarm::test {
namespace {

const std::string kCylinder = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json";

Scenario with_extras(const std::string& list, std::vector<std::string> more = {}) {
  more.push_back("extra_genes=" + list);
  return load_scenario(kCylinder, more);
}

std::string refusal(const std::string& list, std::vector<std::string> more = {}) {
  try {
    with_extras(list, std::move(more));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ExtraGenes, AStartHeightGeneWidensTheDesignByOneBoundedValue) {
  const Scenario plain = load_scenario(kCylinder);
  const Scenario s = with_extras(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110}])");
  EXPECT_EQ(s.dimension, 9);
  ASSERT_EQ(s.bounds.lower.size(), 9u);
  ASSERT_EQ(s.bounds.upper.size(), 9u);
  EXPECT_EQ(s.bounds.lower[8], 70);
  EXPECT_EQ(s.bounds.upper[8], 110);
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    EXPECT_EQ(s.bounds.lower[i], plain.bounds.lower[i]) << i;
    EXPECT_EQ(s.bounds.upper[i], plain.bounds.upper[i]) << i;
  }
  // Two extra genes keep the scenario's order.
  const Scenario two = with_extras(R"([{"key":"environment.speed_mm_s","lower":2,"upper":20},
      {"key":"environment.pos_ground_mm","lower":70,"upper":110}])");
  EXPECT_EQ(two.dimension, 10);
  EXPECT_EQ(two.extra_genes[0].key, "environment.speed_mm_s");
  EXPECT_EQ(two.bounds.upper[9], 110);
}

TEST(ExtraGenes, WhatIsNoChoiceOfTheRobotIsRefusedByName) {
  EXPECT_NE(refusal(R"([{"key":"environment.max_push_n","lower":1,"upper":3}])")
                .find("extra_genes[0].key = \"environment.max_push_n\": cannot be a gene"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"material.youngs_modulus_pa","lower":1e6,"upper":1e7}])")
                .find("cannot be a gene; one of environment.pos_ground_mm"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110},
                        {"key":"environment.pos_ground_mm","lower":80,"upper":90}])")
                .find("extra_genes[1].key = \"environment.pos_ground_mm\": is already an extra gene"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":110,"upper":110}])")
                .find("extra_genes[0].lower = 110: must be < upper"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":3000}])")
                .find("extra_genes[0].upper"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110,"step":1}])")
                .find("extra_genes[0].step"),
            std::string::npos);
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":70}])")
                .find("extra_genes[0].upper"),
            std::string::npos);
  EXPECT_NE(refusal(R"({"key":"environment.pos_ground_mm"})").find("must be an array of at most 3"),
            std::string::npos);
  EXPECT_NE(refusal(R"([7])").find("extra_genes[0]: must be an object"), std::string::npos);
}

TEST(ExtraGenes, EveryValueInTheBoundsMustKeepEAboveTheGround) {
  // The cylinder descends 30 mm: a start height range reaching down to 30 mm is refused,
  // one that stays just above it is read.
  EXPECT_NE(refusal(R"([{"key":"environment.pos_ground_mm","lower":30,"upper":110}])")
                .find("descent_mm reaches 30 and pos_ground_mm goes down to 30"),
            std::string::npos);
  EXPECT_EQ(refusal(R"([{"key":"environment.pos_ground_mm","lower":30.001,"upper":110}])"), "");
  // With the descent a gene too, its largest value counts.
  const std::string both = R"([{"key":"environment.pos_ground_mm","lower":60,"upper":110},
      {"key":"environment.descent_mm","lower":20,"upper":)";
  EXPECT_NE(refusal(both + "60}]").find("descent_mm reaches 60"), std::string::npos);
  EXPECT_EQ(refusal(both + "59.999}]"), "");
}

TEST(ExtraGenes, ADesignsValuesReachTheEnvironment) {
  const Scenario s = with_extras(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110},
      {"key":"environment.descent_mm","lower":20,"upper":40}])");
  std::vector<double> design(kGeneCount, 1.0);
  design.push_back(95.5);
  design.push_back(33.25);
  const Scenario placed = with_extra_genes(s, design);
  EXPECT_EQ(placed.environment.pos_ground_mm, 95.5);
  EXPECT_EQ(placed.environment.descent_mm, 33.25);
  EXPECT_EQ(placed.environment.speed_mm_s, s.environment.speed_mm_s);
  EXPECT_EQ(environment_value(placed.environment, "environment.descent_mm"), 33.25);
  const VariantCase c = gripper_case(s, design);
  EXPECT_EQ(c.scenario.environment.pos_ground_mm, 95.5);
  EXPECT_EQ(c.genes, Genes::from_array({1, 1, 1, 1, 1, 1, 1, 1}));
}

TEST(ExtraGenes, AWorkerRefusesABadExtraGeneByName) {
  const Scenario s = with_extras(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110}])");
  const auto message = [&](std::vector<double> design) -> std::string {
    try {
      gripper_case(s, design);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  std::vector<double> design(kGeneCount, 1.0);
  EXPECT_NE(message(design).find("genes: expected 9 values, got 8"), std::string::npos);
  design.push_back(std::numeric_limits<double>::quiet_NaN());
  EXPECT_NE(message(design).find("genes[8] (environment.pos_ground_mm) = nan: must be in [1, 2000]"),
            std::string::npos);
  design.back() = 2000.5;
  EXPECT_NE(message(design).find("genes[8] (environment.pos_ground_mm) = 2000.5"),
            std::string::npos);
  // Inside the physical range but not above the 30 mm descent: E would hit the ground.
  design.back() = 30;
  EXPECT_NE(message(design).find("E would hit the ground"), std::string::npos);
  design.back() = 30.5;
  EXPECT_EQ(message(design), "");
}

TEST(ExtraGenes, AVariantJobCarriesTheExtraGenesBeforeItsIndex) {
  const Scenario s = with_extras(R"([{"key":"environment.pos_ground_mm","lower":70,"upper":110}])",
                                 {"robust.variants=4"});
  const auto genes = s.example_genes->to_array();
  std::vector<double> design(genes.begin(), genes.end());
  design.push_back(101.0);
  const std::vector<double> inputs = variant_job_inputs(design, 3);
  ASSERT_EQ(inputs.size(), 10u);
  const VariantJob job = split_variant_job(s, inputs);
  EXPECT_EQ(job.index, 3);
  EXPECT_EQ(job.extras, std::vector<double>{101.0});
  const VariantCase c = variant_case(s, inputs);
  EXPECT_EQ(c.scenario.environment.pos_ground_mm, 101.0);
  // The same variant as the scenario placed at 101 mm from the start.
  const VariantCase fixed = case_of(load_scenario(kCylinder, {"robust.variants=4",
                                                              "environment.pos_ground_mm=101"}),
                                    *s.example_genes, 3);
  EXPECT_EQ(c.genes, fixed.genes);
  EXPECT_EQ(c.scenario.object.radius_mm, fixed.scenario.object.radius_mm);
  EXPECT_EQ(c.scenario.material.youngs_modulus_pa, fixed.scenario.material.youngs_modulus_pa);
  // Without its index the job is one value short.
  EXPECT_THROW(split_variant_job(s, design), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm::test
