// Every default the scenario reader fills is the struct's own (common/scenario.hpp,
// common/ga_options.hpp), the derived defaults follow the keys they derive from, and the
// validated document is kept as the compact text that is hashed.

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/protocol.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

nlohmann::json cylinder() {
  return {{"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.72}, {"radius_mm", 23.6}}}};
}

TEST(ScenarioDefaults, AGripperScenarioWithOnlyItsObjectHasEveryStructsDefaults) {
  const Scenario s = parse_scenario(cylinder());
  const Scenario defaults;
  EXPECT_EQ(s.name, defaults.name);
  EXPECT_EQ(s.objective, defaults.objective);
  EXPECT_EQ(s.seed, defaults.seed);
  EXPECT_EQ(s.dimension, defaults.dimension);
  EXPECT_EQ(s.timeout_s, defaults.timeout_s);
  EXPECT_EQ(s.lift_threshold, defaults.lift_threshold);
  EXPECT_EQ(s.lift_safety, defaults.lift_safety);
  EXPECT_EQ(s.fitness_kind, defaults.fitness_kind);
  EXPECT_EQ(s.object.table_mu, ObjectSpec{}.table_mu);
  EXPECT_EQ(s.object.offset_mm, ObjectSpec{}.offset_mm);
  EXPECT_TRUE(s.environment == EnvironmentSpec{});
  EXPECT_TRUE(s.material == MaterialSpec{});
  EXPECT_TRUE(s.elements == ElementCounts{});
  EXPECT_TRUE(s.contact == ContactSpec{});
  EXPECT_TRUE(s.simulation == SimulationSpec{});
  EXPECT_TRUE(s.pullout == PulloutSpec{});
  EXPECT_TRUE(s.build == BuildSpec{});
  EXPECT_TRUE(s.penalties == PenaltySpec{});
  EXPECT_TRUE(s.robustness == RobustnessSpec{});
  EXPECT_TRUE(s.robust == RobustSpec{});
  EXPECT_TRUE(s.fault == FaultSpec{});
  EXPECT_TRUE(s.ga == GaOptions{});
  EXPECT_TRUE(s.extra_genes.empty());
  EXPECT_TRUE(s.more_objects.empty());
}

TEST(ScenarioDefaults, ASyntheticScenarioHasTheStructsDefaults) {
  const Scenario s = parse_scenario({{"objective", "synthetic"}});
  EXPECT_TRUE(s.synthetic == SyntheticSpec{});
  EXPECT_EQ(s.dimension, Scenario{}.dimension);
  EXPECT_TRUE(s.fault == FaultSpec{});
  EXPECT_TRUE(s.ga == GaOptions{});
}

TEST(ScenarioDefaults, ABoxWithoutAnEdgeRadiusHasTheStructsSharpEdges) {
  const Scenario s = parse_scenario(
      {{"object",
        {{"type", "box"}, {"mass_g", 10}, {"mu", 0.72}, {"width_mm", 28}, {"height_mm", 31}}}});
  EXPECT_EQ(s.object.edge_radius_mm, ObjectSpec{}.edge_radius_mm);
  EXPECT_EQ(s.object.edge_radius_mm, 0);
}

TEST(ScenarioDefaults, DerivedDefaultsFollowTheKeysTheyDeriveFrom) {
  nlohmann::json doc = cylinder();
  doc["environment"] = {{"speed_mm_s", 5}};
  doc["ga"] = {{"population_size", 41}};
  const Scenario s = parse_scenario(doc);
  EXPECT_EQ(s.pullout.speed_mm_s, 5);  // E lifts at its descent's speed
  EXPECT_EQ(s.ga.elite_count, 3);      // 5 % of 41, rounded up

  doc = cylinder();
  doc["contact"] = {{"model", "thesis"}};
  const Scenario thesis = parse_scenario(doc);
  EXPECT_EQ(thesis.environment.max_push_n, std::numeric_limits<double>::infinity());
  EXPECT_FALSE(thesis.contact.descent_friction);
}

TEST(ScenarioSource, IsTheCompactDumpOfTheDocumentWithOverridesApplied) {
  nlohmann::json doc = cylinder();
  doc["name"] = "h\xc3\xa9";
  const Scenario s = parse_scenario(doc, {"seed=3", "ga.population_size=20"});
  doc["seed"] = 3;
  doc["ga"]["population_size"] = 20;
  EXPECT_EQ(s.source, doc.dump());
  EXPECT_EQ(s.source_json(), doc);
  EXPECT_EQ(scenario_hash(s), fnv1a64_hex(doc.dump()));
}

}  // namespace
}  // namespace gripfarm
