// Scenario loading: every bundled file parses; bad files are rejected naming the key and problem.

#include <gtest/gtest.h>

#include <fstream>

#include "common/config_reader.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

std::string path_of(const std::string& name) {
  return std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/" + name + ".json";
}

nlohmann::json minimal() {
  return {{"object", {{"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.72}, {"radius_mm", 23.6}}}};
}

/// The message of the ConfigError that parsing `doc` (with overrides) throws; "" if none.
std::string error_of(const nlohmann::json& doc, const std::vector<std::string>& overrides = {}) {
  try {
    parse_scenario(doc, overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, EveryBundledScenarioLoadsWithExampleGenesInsideItsBounds) {
  for (const char* name :
       {"cylinder", "sphere", "prism45", "prism30", "prism15", "box", "polygon"}) {
    const Scenario s = load_scenario(path_of(name));
    ASSERT_TRUE(s.example_genes.has_value()) << name;
    const auto g = s.example_genes->to_array();
    for (std::size_t i = 0; i < kGeneCount; ++i) {
      EXPECT_GE(g[i], s.bounds.lower[i]) << name << " " << kGeneNames[i];
      EXPECT_LE(g[i], s.bounds.upper[i]) << name << " " << kGeneNames[i];
    }
  }
}

TEST(Scenario, ThesisValuesAreTheDefaults) {
  const Scenario s = parse_scenario(minimal());
  EXPECT_EQ(s.environment.pos_ground_mm, 90);
  EXPECT_EQ(s.environment.descent_mm, 30);
  EXPECT_EQ(s.environment.speed_mm_s, 8);
  EXPECT_EQ(s.material.youngs_modulus_pa, 8.9e6);
  EXPECT_EQ(s.contact.stiffness_n_m, 1e5);
  EXPECT_EQ(s.contact.points_per_tip, 8);
  EXPECT_EQ(s.penalties.tip_crossing, 370);
  EXPECT_EQ(s.penalties.timeout, 40);
  EXPECT_EQ(s.lift_threshold, 16);
  // Cylinder bounds (MODEL.md §6): l2 in [(90 - 30 - R)/5, (90 - 30)/5].
  EXPECT_NEAR(s.bounds.lower[2], (60 - 23.6) / 5, 1e-12);
  EXPECT_NEAR(s.bounds.upper[2], 60.0 / 5, 1e-12);
  EXPECT_NEAR(s.bounds.upper[0], 2 * 23.6 / 5, 1e-12);
}

TEST(Scenario, BoxGetsTheThesisBoxPenaltiesAndSofterContact) {
  const Scenario s = load_scenario(path_of("box"));
  EXPECT_EQ(s.penalties.tip_crossing, 70);
  EXPECT_EQ(s.penalties.beam_crossing, 50);
  EXPECT_EQ(s.penalties.no_contact, 50);
  EXPECT_EQ(s.contact.stiffness_n_m, 1e4);
}

TEST(Scenario, SetOverridesAnyKeyBeforeValidation) {
  const Scenario s =
      parse_scenario(minimal(), {"object.mass_g=20", "ga.population_size=30", "name=\"x\""});
  EXPECT_EQ(s.object.mass_g, 20);
  EXPECT_EQ(s.ga.population_size, 30);
  EXPECT_EQ(s.name, "x");
  EXPECT_NE(error_of(minimal(), {"object.mass_g=-1"})
                .find("object.mass_g = -1: must be in [0.01, 10000] g"),
            std::string::npos);
  EXPECT_NE(error_of(minimal(), {"nonsense"}).find("expected dotted.key=value"), std::string::npos);
}

// A raw-string value or a key that is not UTF-8 would make every later dump() of the document
// throw nlohmann's type_error (found by scenario_fuzz): refused as a --set error instead.
TEST(Scenario, SetValuesAndKeysThatAreNotUtf8AreRefusedAsSuch) {
  EXPECT_EQ(error_of(minimal(), {"fitness.kind=\xa0"}), "--set 'fitness.kind=?': not valid UTF-8");
  EXPECT_EQ(error_of(minimal(), {"na\xffme=\"x\""}), "--set 'na?me=\"x\"': not valid UTF-8");
  const Scenario s = parse_scenario(minimal(), {"name=\"caf\xc3\xa9\""});  // valid UTF-8: é
  EXPECT_EQ(s.name, "caf\xc3\xa9");
}

TEST(Scenario, UnknownKeysAreRejectedWithTheirPath) {
  auto doc = minimal();
  doc["object"]["radius"] = 3;
  EXPECT_EQ(error_of(doc), "object.radius: unknown key");
  doc = minimal();
  doc["gaa"] = nlohmann::json::object();
  EXPECT_EQ(error_of(doc), "gaa: unknown key");
}

TEST(Scenario, MissingMistypedAndImpossibleValuesNameTheKeyAndTheProblem) {
  auto doc = minimal();
  doc["object"].erase("mu");
  EXPECT_EQ(error_of(doc), "object.mu: missing (required number)");
  doc = minimal();
  doc["object"]["radius_mm"] = "big";
  EXPECT_EQ(error_of(doc), "object.radius_mm = \"big\": must be a number");
  doc = minimal();
  doc["environment"] = {{"descent_mm", 100}};
  EXPECT_NE(error_of(doc).find("environment.descent_mm = 100: must be < environment.pos_ground_mm"),
            std::string::npos);
  doc = minimal();
  doc["elements"] = {{"upper", 4}};
  EXPECT_NE(error_of(doc).find("elements.upper = 4: must be odd"), std::string::npos);
  doc = minimal();
  doc["ga"] = {{"population_size", 10}, {"elite_count", 20}};
  EXPECT_EQ(error_of(doc), "ga.elite_count = 20: must be < ga.population_size (10)");
  doc = minimal();
  doc["bounds"] = {{"lower", {1, 2, 3}}};
  EXPECT_NE(error_of(doc).find("bounds.lower"), std::string::npos);
  doc = minimal();
  doc["object"]["type"] = "torus";
  EXPECT_NE(error_of(doc).find(
                "object.type = \"torus\": must be one of cylinder|sphere|prism|box|polygon"),
            std::string::npos);
}

TEST(Scenario, SelfCrossingPolygonIsRejected) {
  nlohmann::json doc = {{"object",
                         {{"type", "polygon"},
                          {"mass_g", 1},
                          {"mu", 0.5},
                          {"points_mm", {{0, 0}, {10, 10}, {10, 0}, {0, 14}}}}}};
  EXPECT_NE(error_of(doc).find("contour crosses itself"), std::string::npos);
}

TEST(Scenario, MalformedFileIsRejectedWithItsName) {
  const std::string path = ::testing::TempDir() + "/broken_scenario.json";
  std::ofstream(path) << "{\"object\": ";
  try {
    load_scenario(path);
    FAIL() << "accepted a truncated file";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("broken_scenario.json: not valid JSON"),
              std::string::npos);
  }
}

TEST(Scenario, AnalyticObjectivesNeedNoObjectAndHaveTheirOwnBounds) {
  const Scenario s = parse_scenario({{"objective", "rastrigin"}, {"dimension", 3}});
  EXPECT_FALSE(s.is_gripper());
  ASSERT_EQ(s.bounds.lower.size(), 3u);
  EXPECT_EQ(s.bounds.lower[0], -5.12);
}

TEST(Scenario, CmaesKeysAreReadAndCheckedWithTheirRule) {
  const Scenario s = parse_scenario(
      {{"objective", "rotated_ellipsoid"},
       {"ga", {{"algorithm", "cmaes"}, {"sigma0", 0.2}, {"lambda", 20}, {"restarts", 3}}}});
  EXPECT_EQ(s.ga.algorithm, "cmaes");
  EXPECT_EQ(s.ga.sigma0, 0.2);
  EXPECT_EQ(s.ga.lambda, 20);
  EXPECT_EQ(s.ga.restarts, 3);
  EXPECT_EQ(s.bounds.upper[0], 5.12);
  EXPECT_NE(error_of(minimal(), {"ga.sigma0=0"}).find("ga.sigma0"), std::string::npos);
  EXPECT_EQ(error_of(minimal(), {"ga.lambda=1"}), "ga.lambda = 1: must be 0 (default) or >= 2");
  EXPECT_NE(error_of(minimal(), {"ga.tol_x=-1"}).find("ga.tol_x"), std::string::npos);
}

}  // namespace
}  // namespace gripfarm
