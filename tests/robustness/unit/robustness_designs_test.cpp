// The designs `gripfarm robustness` checks (coordinator/robustness.*) and the fixed-designs
// optimiser that feeds them to the farm (coordinator/optimizers/fixed_designs.*).

#include <set>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "coordinator/optimizers/fixed_designs.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "coordinator/robustness.hpp"

namespace gripfarm {
namespace {

const GeneVector kNominal{2.81, 5.0, 8.69, 5.0, 4.8, 5.0, 9.47, 27.03};

TEST(RobustnessDesigns, NominalThenEveryCornerThenTheSamples) {
  // Widths of 10 mm: the thesis' width deviations (up to 5 mm) keep every corner physical.
  const GeneVector nominal{2.81, 10.0, 8.69, 10.0, 4.8, 10.0, 9.47, 27.03};
  RobustnessSpec spec;
  spec.relative = false;  // the thesis' mm/deg column
  spec.samples = 10;
  const auto designs = robustness_designs(nominal, spec);
  ASSERT_EQ(designs.size(), 1u + 256u + 10u);
  EXPECT_EQ(designs[0].kind, RobustnessDesign::Kind::kNominal);
  EXPECT_EQ(designs[0].genes, nominal);
  std::set<GeneVector> corners;
  for (int k = 0; k < 256; ++k) {
    const RobustnessDesign& d = designs[1 + k];
    EXPECT_EQ(d.kind, RobustnessDesign::Kind::kCorner);
    EXPECT_EQ(d.index, k);
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      const double sign = (k >> i) & 1 ? 1.0 : -1.0;
      EXPECT_EQ(d.genes[i], nominal[i] + sign * spec.deviations[i])
          << "corner " << k << " gene " << i;
    }
    EXPECT_FALSE(d.clipped);
    corners.insert(d.genes);
  }
  EXPECT_EQ(corners.size(), 256u) << "every corner is another design";
  for (int s = 0; s < 10; ++s) EXPECT_EQ(designs[257 + s].kind, RobustnessDesign::Kind::kSample);
}

TEST(RobustnessDesigns, TheThesisDeviationsAreTheDefaults) {
  const RobustnessSpec spec;  // MODEL.md §8: its relative column by default, the other on request
  const std::array<double, kGeneCount> thesis{0.5, 5, 1, 2, 0.5, 4, 0.3, 0.4};
  const std::array<double, kGeneCount> thesis_pct{10, 43, 12, 25, 9.5, 40, 2, 1};
  EXPECT_TRUE(spec.relative);
  EXPECT_EQ(spec.relative_pct, thesis_pct);
  EXPECT_EQ(spec.deviations, thesis);
  EXPECT_EQ(spec.samples, 64);
}

TEST(RobustnessDesigns, RelativeCornersScaleEachGeneByItsThesisPercentage) {
  const RobustnessSpec spec;
  const auto designs = robustness_designs(kNominal, spec);
  const std::array<double, kGeneCount> pct{10, 43, 12, 25, 9.5, 40, 2, 1};
  for (int k : {0, 255, 0b10100101}) {
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      const double sign = (k >> i) & 1 ? 1.0 : -1.0;
      EXPECT_DOUBLE_EQ(designs[1 + k].genes[i], kNominal[i] * (1 + sign * pct[i] / 100))
          << "corner " << k << " gene " << i;
    }
  }
}

TEST(RobustnessDesigns, SamplesLieInsideTheBoxAndDependOnlyOnTheSeed) {
  RobustnessSpec spec;
  spec.relative = false;  // the thesis' mm/deg column
  spec.samples = 200;
  spec.seed = 7;
  const auto a = robustness_designs(kNominal, spec);
  const auto b = robustness_designs(kNominal, spec);
  spec.seed = 8;
  const auto c = robustness_designs(kNominal, spec);
  bool differs = false;
  for (std::size_t j = 257; j < a.size(); ++j) {
    EXPECT_EQ(a[j].genes, b[j].genes);
    differs = differs || a[j].genes != c[j].genes;
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      EXPECT_LE(std::abs(a[j].genes[i] - kNominal[i]), spec.deviations[i]);
    }
  }
  EXPECT_TRUE(differs) << "another seed draws other samples";
}

TEST(RobustnessDesigns, ZeroDeviationsGiveTheNominalEverywhere) {
  RobustnessSpec spec;
  spec.relative = false;  // the thesis' mm/deg column
  spec.deviations.fill(0.0);
  spec.samples = 5;
  for (const RobustnessDesign& d : robustness_designs(kNominal, spec)) {
    EXPECT_EQ(d.genes, kNominal);
    EXPECT_FALSE(d.clipped);
  }
}

TEST(RobustnessDesigns, ClipsOnlyToThePhysicalRanges) {
  RobustnessSpec spec;
  spec.relative = false;  // the thesis' mm/deg column
  spec.deviations.fill(0.0);
  spec.deviations[1] = 5.0;  // w1 = 5 - 5 = 0 lies below its physical minimum 0.1 mm
  spec.deviations[6] = 0.3;  // alpha stays inside its range
  spec.samples = 0;
  const auto designs = robustness_designs(kNominal, spec);
  int clipped = 0;
  for (std::size_t j = 1; j < designs.size(); ++j) {
    const bool low_w1 = ((designs[j].index >> 1) & 1) == 0;
    EXPECT_EQ(designs[j].clipped, low_w1) << "corner " << designs[j].index;
    EXPECT_EQ(designs[j].genes[1], low_w1 ? kGeneRanges[1].min : 10.0);
    clipped += designs[j].clipped ? 1 : 0;
  }
  EXPECT_EQ(clipped, 128);
  // Either side of the minimum 0.1 mm: 5 - 4.875 = 0.125 stays, 5 - 4.9375 = 0.0625 is clipped.
  spec.deviations[1] = 4.875;
  for (const RobustnessDesign& d : robustness_designs(kNominal, spec)) EXPECT_FALSE(d.clipped);
  spec.deviations[1] = 4.9375;
  int below = 0;
  for (const RobustnessDesign& d : robustness_designs(kNominal, spec)) below += d.clipped ? 1 : 0;
  EXPECT_EQ(below, 128);
}

TEST(RobustnessDesigns, RefusesADesignOutsideThePhysicalRanges) {
  GeneVector bad = kNominal;
  bad[7] = 400;  // beta beyond a half turn
  EXPECT_THROW(robustness_designs(bad, RobustnessSpec{}), std::invalid_argument);
  EXPECT_THROW(robustness_designs(GeneVector{1, 2, 3}, RobustnessSpec{}), std::invalid_argument);
}

TEST(RobustnessReport, ShareCountsCornersAndSamplesButNotTheNominal) {
  Scenario scenario;
  scenario.fitness_kind = FitnessKind::kThesis;  // the verdict on the fitness: lift_threshold
  scenario.lift_threshold = 16;
  scenario.robustness.samples = 1;
  scenario.robustness.relative = false;
  RobustnessSpec spec;
  spec.relative = false;  // the thesis' mm/deg column
  spec.samples = 1;
  const auto designs = robustness_designs(kNominal, spec);
  std::vector<CachedResult> results(designs.size());
  results[0].fitness = 100;  // the nominal itself does not lift: not counted
  for (std::size_t j = 1; j < results.size(); ++j) results[j].fitness = 1;
  results[5].fitness = 16;          // at the threshold: lifts
  results[6].fitness = 16.0000001;  // just above: does not
  results[6].penalised = true;
  results[6].reason = Reason::kNoGrip;
  const nlohmann::json r = robustness_report(scenario, designs, results);
  EXPECT_EQ(r["checked"], 257);
  EXPECT_EQ(r["lifting"], 256);
  EXPECT_DOUBLE_EQ(r["share_meeting_verdict"].get<double>(), 256.0 / 257.0);
  EXPECT_EQ(r["nominal"]["lift"], false);
  EXPECT_EQ(r["worst"]["fitness"], 16.0000001);
  EXPECT_EQ(r["worst"]["reason"], "no_grip");
  EXPECT_EQ(r["worst"]["kind"], "corner");
  EXPECT_EQ(r["worst"]["index"], 5);
  EXPECT_EQ(r["per_design"].size(), designs.size());
  EXPECT_EQ(r["corners"], 256);
  EXPECT_EQ(r["deviations"]["w1"], 5.0);
}

TEST(RobustnessReport, TheHoldingVerdictIsTheSafetyFactorAgainstLiftSafety) {
  Scenario scenario;  // holding kind: lifts when not penalised and F_hold >= lift_safety x F_weight
  scenario.lift_safety = 1.5;
  scenario.robustness.samples = 0;
  const auto designs = robustness_designs(kNominal, scenario.robustness);
  std::vector<CachedResult> results(designs.size());
  for (CachedResult& r : results) r.safety_factor = 2;
  results[1].safety_factor = 1.5;          // at the rule: lifts
  results[2].safety_factor = 1.4999999;    // just below: does not
  results[3].penalised = true;             // penalised: never lifts, whatever it held
  results[3].reason = Reason::kOverstrained;
  const nlohmann::json r = robustness_report(scenario, designs, results);
  EXPECT_EQ(r["checked"], 256);
  EXPECT_EQ(r["lifting"], 254);
  EXPECT_EQ(r["per_design"][1]["lift"], true);
  EXPECT_EQ(r["per_design"][2]["lift"], false);
  EXPECT_EQ(r["per_design"][3]["lift"], false);
  EXPECT_EQ(r["deviation_mode"], "relative");
  EXPECT_DOUBLE_EQ(r["deviations"]["w1"].get<double>(), 0.43 * kNominal[1]);
}

TEST(FixedDesigns, AsksEachDesignOnceInBatchesThenStops) {
  std::vector<GeneVector> list;
  for (int i = 0; i < 7; ++i) list.push_back({double(i), 1.0});
  FixedDesigns opt(list, 3);
  std::vector<GeneVector> asked;
  while (!opt.done()) {
    const auto batch = opt.ask(100);
    ASSERT_FALSE(batch.empty());
    EXPECT_LE(batch.size(), 3u);
    for (const Individual& ind : batch) {
      asked.push_back(ind.genes);
      opt.tell(ind.id, ind.genes[0]);
    }
  }
  EXPECT_EQ(asked, list);
  EXPECT_EQ(opt.history().size(), 3u);  // 3 + 3 + 1
  EXPECT_EQ(opt.history().back().evaluations, 7);
  EXPECT_EQ(opt.stop_reason(), "designs");
  EXPECT_EQ(opt.best_fitness(), 0.0);
}

TEST(FixedDesigns, ACheckpointContinuesWhereItStopped) {
  std::vector<GeneVector> list;
  for (int i = 0; i < 5; ++i) list.push_back({double(i)});
  FixedDesigns first(list, 2);
  for (const Individual& ind : first.ask(2)) first.tell(ind.id, 1.0);
  StateWriter out;
  first.checkpoint(out);
  FixedDesigns second(list, 2);
  StateReader in(out.text());
  second.restore(in);
  const auto next = second.ask(10);
  ASSERT_EQ(next.size(), 2u);
  EXPECT_EQ(next[0].genes, list[2]);
  FixedDesigns other(std::vector<GeneVector>(list.begin(), list.begin() + 4), 2);
  StateReader again(out.text());
  EXPECT_THROW(other.restore(again), std::runtime_error);
}

TEST(FixedDesigns, RefusesAnEmptyListOrMixedLengths) {
  EXPECT_THROW(FixedDesigns({}, 1), std::invalid_argument);
  EXPECT_THROW(FixedDesigns({{1.0}, {1.0, 2.0}}, 1), std::invalid_argument);
  EXPECT_THROW(FixedDesigns({{1.0}}, 0), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm

namespace gripfarm {
namespace {

nlohmann::json held_out_of(double p_lift, double q10, int index) {
  return {{"p_lift", p_lift}, {"safety_factor", {{"q10", q10}}}, {"object", {{"index", index}}}};
}

TEST(SeveralObjectsReport, TheTopLevelIsTheObjectLeastLikelyToLiftThenTheWeakestTail) {
  // Object 1 lifts least often; object 2 as often as object 0 but with a weaker 10 % tail.
  std::vector<nlohmann::json> reports{held_out_of(0.5, 1.2, 0), held_out_of(0.25, 1.4, 1),
                                      held_out_of(0.5, 0.9, 2)};
  nlohmann::json doc = several_objects_report(reports);
  EXPECT_EQ(doc.at("worst_object"), 1);
  EXPECT_EQ(doc.at("p_lift"), 0.25);
  ASSERT_EQ(doc.at("objects").size(), 3u);
  EXPECT_EQ(doc["objects"][2], reports[2]);
  // Without object 1 the tie on P(lift) goes to the weaker tail, object 2.
  doc = several_objects_report({reports[0], reports[2]});
  EXPECT_EQ(doc.at("worst_object"), 1);  // its index in this list
  EXPECT_EQ(doc.at("safety_factor").at("q10"), 0.9);
  // One object: its report as it is, no list.
  doc = several_objects_report({reports[0]});
  EXPECT_EQ(doc, reports[0]);
  EXPECT_THROW(several_objects_report({}), std::invalid_argument);
}

}  // namespace
}  // namespace gripfarm
