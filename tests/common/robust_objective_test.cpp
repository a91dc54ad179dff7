// The first-try objective's rules (common/robust_objective.hpp, docs/robust.md): the variants,
// the job that carries one, and a design's score, each checked against numbers worked by hand.

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "common/config_reader.hpp"
#include "common/object_shape.hpp"
#include "common/robust_objective.hpp"

namespace gripfarm::test {
namespace {

const std::string kCylinder = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json";
constexpr double kZ = 1.959963984540054;  // the 97.5 % point of the normal distribution

Scenario robust_cylinder(int variants, std::vector<std::string> more = {}) {
  more.push_back("robust.variants=" + std::to_string(variants));
  return load_scenario(kCylinder, more);
}

VariantOutcome holding(double safety_factor) {
  return VariantOutcome{safety_factor, safety_factor >= 1, 1 / safety_factor};
}

VariantOutcome failed(double fitness) { return VariantOutcome{0, false, fitness}; }

TEST(RobustScore, OneFailingVariantOfTenIsWithinTheTenPercentQuantile) {
  const Scenario s = robust_cylinder(10);  // quantile 0.1: the 2nd smallest of 10 counts
  std::vector<VariantOutcome> v(9, holding(2.0));
  v.push_back(failed(390.5));
  const RobustScore score = robust_score(s, v);
  EXPECT_EQ(score.quantile_safety_factor, 2.0);
  EXPECT_FALSE(score.result.penalised);
  EXPECT_EQ(score.result.reason, Reason::kNone);
  EXPECT_EQ(score.result.fitness, 0.5);
  EXPECT_TRUE(score.result.lift);
  EXPECT_EQ(score.lift.lifting, 9);
  EXPECT_DOUBLE_EQ(score.lift.share, 0.9);
}

TEST(RobustScore, TwoFailingVariantsOfTenAreNotRobustGradedByTheMeanFitness) {
  const Scenario s = robust_cylinder(10);
  std::vector<VariantOutcome> v(8, holding(2.0));
  v.push_back(failed(390.5));
  v.push_back(failed(61.25));
  const RobustScore score = robust_score(s, v);
  EXPECT_EQ(score.quantile_safety_factor, 0.0);
  EXPECT_TRUE(score.result.penalised);
  EXPECT_EQ(score.result.reason, Reason::kNotRobust);
  const double mean = (8 * 0.5 + 390.5 + 61.25) / 10;  // 45.575
  const double grade = mean / (mean + s.penalties.no_grip);
  EXPECT_DOUBLE_EQ(score.result.grade, grade);
  EXPECT_DOUBLE_EQ(score.result.fitness, s.penalties.not_robust + grade);
  EXPECT_FALSE(score.result.lift);
  EXPECT_EQ(score.lift.lifting, 8);
}

TEST(RobustScore, AQuantileSafetyFactorAtTheNoGripLineIsNotRobustAndJustAboveItCounts) {
  const Scenario s = robust_cylinder(4, {"robust.quantile=0"});  // the smallest counts
  const double line = 1 / s.penalties.no_grip;                   // as the holding kind's no_grip
  std::vector<VariantOutcome> at(3, holding(2.0));
  at.push_back(VariantOutcome{line, false, 1 / line});
  EXPECT_EQ(robust_score(s, at).result.reason, Reason::kNotRobust);
  std::vector<VariantOutcome> above(3, holding(2.0));
  above.push_back(VariantOutcome{line * 1.001, false, 1 / (line * 1.001)});
  const RobustScore score = robust_score(s, above);
  EXPECT_FALSE(score.result.penalised);
  EXPECT_DOUBLE_EQ(score.result.fitness, 1 / (line * 1.001));
  EXPECT_FALSE(score.result.lift) << "holds a 60th of its weight at the quantile";
}

TEST(RobustScore, TheShareScoreCountsTheVariantsThatDoNotLiftGradedByTheMeanFitness) {
  const Scenario s = robust_cylinder(10, {"robust.score=share"});
  std::vector<VariantOutcome> v(8, holding(2.0));
  v.push_back(holding(0.5));  // holds, but less than its weight
  v.push_back(failed(390.5));
  const RobustScore score = robust_score(s, v);
  const double mean = (8 * 0.5 + 2.0 + 390.5) / 10;  // 39.65
  EXPECT_FALSE(score.result.penalised);
  EXPECT_DOUBLE_EQ(score.result.fitness, 2 + mean / (mean + s.penalties.no_grip));
  EXPECT_FALSE(score.result.lift) << "the 2nd smallest of 10 safety factors is 0.5";
  // One failure fewer scores better whatever the grades.
  std::vector<VariantOutcome> better(9, holding(1.0));
  better.push_back(failed(390.5));
  EXPECT_LT(robust_score(s, better).result.fitness, 2.0);
  EXPECT_GE(robust_score(s, better).result.fitness, 1.0);
  EXPECT_TRUE(robust_score(s, better).result.lift);
}

TEST(LiftShare, AllLiftingAndNoneLiftingHaveTheWilsonBoundsNOverNPlusZSquared) {
  const LiftShare all = lift_share(16, 16);
  EXPECT_EQ(all.share, 1.0);
  EXPECT_EQ(all.high, 1.0);
  EXPECT_NEAR(all.low, 16 / (16 + kZ * kZ), 1e-12);  // 0.8064
  const LiftShare none = lift_share(0, 16);
  EXPECT_EQ(none.share, 0.0);
  EXPECT_EQ(none.low, 0.0);
  EXPECT_NEAR(none.high, kZ * kZ / (16 + kZ * kZ), 1e-12);  // 0.1936
  const LiftShare half = lift_share(128, 256);  // p = 1/2: centre 1/2, half-width z/(2√(n+z²))
  EXPECT_NEAR(half.low, 0.5 - kZ / (2 * std::sqrt(256 + kZ * kZ)), 1e-12);
  EXPECT_NEAR(half.high, 0.5 + kZ / (2 * std::sqrt(256 + kZ * kZ)), 1e-12);
}

TEST(Variants, AreAPureFunctionOfSeedAndIndexWhateverTheirNumber) {
  const Scenario four = robust_cylinder(4), many = robust_cylinder(64);
  const Variant a = draw_variant(four, 2), b = draw_variant(many, 2), c = draw_variant(four, 3);
  EXPECT_EQ(a.build_factor, b.build_factor);
  EXPECT_EQ(a.offset_mm, b.offset_mm);
  EXPECT_EQ(a.youngs_factor, b.youngs_factor);
  EXPECT_NE(a.build_factor, c.build_factor);
  const Scenario reseeded = robust_cylinder(4, {"robust.seed=7"});
  EXPECT_NE(draw_variant(reseeded, 2).build_factor, a.build_factor);
  const Scenario other_run = robust_cylinder(4, {"seed=7"});  // robust.seed 0: the run's seed
  EXPECT_EQ(draw_variant(other_run, 2).build_factor, draw_variant(reseeded, 2).build_factor);
}

TEST(Variants, SpanTheirDocumentedRangesAndNoMore) {
  const Scenario s = robust_cylinder(4096);
  double lowest_w1 = 2, highest_w1 = 0, widest_offset = 0, lowest_mu = 2, highest_mu = 0;
  for (int k = 0; k < 4096; ++k) {
    const Variant v = draw_variant(s, k);
    lowest_w1 = std::min(lowest_w1, v.build_factor[1]);
    highest_w1 = std::max(highest_w1, v.build_factor[1]);
    widest_offset = std::max(widest_offset, std::abs(v.offset_mm));
    lowest_mu = std::min(lowest_mu, v.mu_factor);
    highest_mu = std::max(highest_mu, v.mu_factor);
  }
  // w1: ± 43 % (robustness.relative_pct.w1, the thesis' §4.4); 4096 uniform draws come within
  // 0.1 % of either end (the chance of a gap wider than that is (1 - 0.001/0.86)^4096 < 1 %).
  EXPECT_GE(lowest_w1, 0.57);
  EXPECT_LT(lowest_w1, 0.571);
  EXPECT_LE(highest_w1, 1.43);
  EXPECT_GT(highest_w1, 1.429);
  EXPECT_LE(widest_offset, 1.0);
  EXPECT_GT(widest_offset, 0.999);
  EXPECT_GE(lowest_mu, 0.8);
  EXPECT_LE(highest_mu, 1.2);
}

TEST(Variants, ApplyEveryFactorAndMoveTheObjectOffTheAxis) {
  const Scenario s = robust_cylinder(4);
  Variant v;
  v.build_factor[1] = 1.25;
  v.offset_mm = 0.75;
  v.size_factor = 1.1;
  v.mass_factor = 0.9;
  v.mu_factor = 1.2;
  v.youngs_factor = 0.8;
  const VariantCase c = apply_variant(s, *s.example_genes, v);
  EXPECT_EQ(c.genes.w1_mm, s.example_genes->w1_mm * 1.25);
  EXPECT_EQ(c.genes.l1_mm, s.example_genes->l1_mm);
  EXPECT_EQ(c.scenario.object.radius_mm, s.object.radius_mm * 1.1);
  EXPECT_EQ(c.scenario.object.mass_g, s.object.mass_g * 0.9);
  EXPECT_EQ(c.scenario.object.mu, s.object.mu * 1.2);
  EXPECT_EQ(c.scenario.material.youngs_modulus_pa, s.material.youngs_modulus_pa * 0.8);
  EXPECT_FALSE(c.scenario.robust.enabled()) << "a variant is simulated as a nominal design";
  const ObjectShape moved = ObjectShape::from_spec(c.scenario.object, 1.0);
  EXPECT_FALSE(moved.mirror_symmetric());
  const double r = s.object.radius_mm * 1.1;
  EXPECT_NEAR(moved.signed_distance(Vec2(0.75, 2 * r)), 0.0, 1e-12);  // the top, moved
  EXPECT_NEAR(moved.signed_distance(Vec2(0.75 + r, r)), 0.0, 1e-12);
  EXPECT_TRUE(ObjectShape::from_spec(s.object, 1.0).mirror_symmetric());
}

TEST(VariantJobs, CarryTheDesignThenAnIntegerIndexBelowTheVariantCount) {
  const Scenario s = robust_cylinder(4);
  const auto g = s.example_genes->to_array();
  const std::vector<double> inputs = variant_job_inputs(g, 3);
  ASSERT_EQ(inputs.size(), 9u);
  const VariantJob job = split_variant_job(s, inputs);
  EXPECT_EQ(job.index, 3);
  EXPECT_EQ(job.design.to_array(), g);
  auto problem = [&](std::vector<double> in) {
    try {
      split_variant_job(s, in);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(problem({g.begin(), g.end()}).find("9 values"), std::string::npos);
  for (const double bad : {4.0, -1.0, 2.5, std::nan("")}) {
    std::vector<double> in = inputs;
    in.back() = bad;
    EXPECT_NE(problem(in).find("variant index must be an integer in [0, 4)"), std::string::npos)
        << bad;
  }
}

const std::string kCylinders = std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinders.json";

TEST(SeveralObjects, CaseKIsObjectKOverTheVariantsAndVariantKModuloThem) {
  const Scenario s = load_scenario(kCylinders, {"robust.variants=4"});
  ASSERT_EQ(s.more_objects.size(), 2u);
  ASSERT_EQ(cases_per_design(s), 12);
  const VariantCase c = case_of(s, *s.example_genes, 9);  // object 2, variant 1
  Scenario third = s;
  third.object = s.more_objects[1];
  third.more_objects.clear();
  const VariantCase expected = apply_variant(third, *s.example_genes, draw_variant(s, 1));
  EXPECT_EQ(c.scenario.object.radius_mm, expected.scenario.object.radius_mm);
  EXPECT_EQ(c.scenario.object.mass_g, expected.scenario.object.mass_g);
  EXPECT_EQ(c.genes.to_array(), expected.genes.to_array());
  EXPECT_TRUE(c.scenario.more_objects.empty());
  // Without robust variants each object is one case, as planned.
  const Scenario plain = load_scenario(kCylinders);
  EXPECT_EQ(cases_per_design(plain), 3);
  EXPECT_EQ(case_of(plain, *plain.example_genes, 2).scenario.object.radius_mm,
            plain.more_objects[1].radius_mm);
  EXPECT_EQ(case_of(plain, *plain.example_genes, 2).genes.to_array(),
            plain.example_genes->to_array());
}

TEST(SeveralObjects, TheDesignScoresItsWorstObjectAndLiftsOnlyWhenEveryOneDoes) {
  const Scenario s = load_scenario(kCylinders);
  VariantOutcome starts_inside{0, false, 390.25, true, Reason::kStartsInside};
  const std::vector<VariantOutcome> one_fails{holding(2.0), holding(0.5), starts_inside};
  const DesignScore d = design_score(s, one_fails);
  ASSERT_EQ(d.per_object.size(), 3u);
  EXPECT_EQ(d.result.fitness, 390.25);
  EXPECT_TRUE(d.result.penalised);
  EXPECT_EQ(d.result.reason, Reason::kStartsInside);
  EXPECT_FALSE(d.result.lift);
  EXPECT_TRUE(d.per_object[0].result.lift);
  const std::vector<VariantOutcome> all_hold{holding(2.0), holding(1.25), holding(4.0)};
  const DesignScore fine = design_score(s, all_hold);
  EXPECT_EQ(fine.result.fitness, 1 / 1.25);
  EXPECT_FALSE(fine.result.penalised);
  EXPECT_TRUE(fine.result.lift);
  const std::vector<VariantOutcome> one_short{holding(2.0), holding(0.999), holding(4.0)};
  EXPECT_FALSE(design_score(s, one_short).result.lift);
}

TEST(SeveralObjects, AreListedAsObjectsNamedByTheirIndexInErrors) {
  auto problem = [](std::vector<std::string> set) {
    try {
      load_scenario(kCylinders, set);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(problem({"objects[1].mass_g=0"}), "");  // an override does not index arrays
  EXPECT_NE(problem({"object.mass_g=10"}).find("either object or objects"), std::string::npos);
  nlohmann::json doc =
      nlohmann::json::parse(std::ifstream(kCylinders), nullptr, true, /*ignore_comments=*/false);
  doc["objects"][1]["mass_g"] = 1e5;
  try {
    parse_scenario(doc);
    FAIL() << "a 100 kg object was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[1].mass_g"), std::string::npos) << e.what();
  }
}

TEST(RobustScenario, NeedsTheHoldingFitness) {
  try {
    robust_cylinder(4, {"fitness.kind=thesis"});
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("robust.variants"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace gripfarm::test
