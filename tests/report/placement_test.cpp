// A run whose scenario lets the optimiser choose the robot's start height (extra_genes,
// docs/scenario.md): the best design carries it by name in result.json, and the build sheet
// tells the robot to start there.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "report_test_support.hpp"

namespace gripfarm::report_test {
namespace {

/// A short cylinder run in `dir`/run whose start height is a gene in [70, 110] mm, with `more`
/// (further --set options).
Outcome run_with_free_height(const std::string& dir, const std::string& more) {
  return gripfarm("run --scenario " + scenario_path("cylinder") +
                      " --set 'extra_genes=[{\"key\":\"environment.pos_ground_mm\","
                      "\"lower\":70,\"upper\":110}]' " +
                      more + " --workers 2 --quiet --run-dir " + dir + "/run",
                  dir);
}

TEST(Placement, TheChosenStartHeightReachesResultAndBuildSheet) {
  const ScratchDir scratch("placement");
  const std::string& dir = scratch.path();
  const std::string run = dir + "/run";
  Outcome o = run_with_free_height(dir, "--set ga.population_size=10 --set ga.generations=4");
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json result = nlohmann::json::parse(read_file(run + "/result.json"));
  const nlohmann::json& best = result.at("best_genes");
  ASSERT_EQ(best.size(), 9u) << best;
  const double height = best.at("pos_ground_mm").get<double>();
  EXPECT_GE(height, 70);
  EXPECT_LE(height, 110);
  o = gripfarm("report " + run, dir);
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json sheet = nlohmann::json::parse(read_file(run + "/build.json"));
  const nlohmann::json& placement = sheet.at("placement");
  EXPECT_EQ(placement.at("pos_ground_mm").get<double>(), height);
  EXPECT_EQ(placement.at("descent_mm").get<double>(), 30);  // the scenario's, not a gene
  EXPECT_EQ(placement.at("chosen_by_optimiser"),
            nlohmann::json::array({"environment.pos_ground_mm"}));
  // The sheet's design is the run's best re-simulated at that height: the same fitness.
  EXPECT_EQ(sheet.at("design").at("fitness").get<double>(),
            result.at("best_fitness").get<double>());
  const std::string html = read_file(run + "/report.html");
  EXPECT_NE(html.find("id=\"build-placement\""), std::string::npos);
}

TEST(Placement, ARobustRunChoosesTheStartHeightAndItsHeldOutCheckKeepsIt) {
  const ScratchDir scratch("placement-robust");
  const std::string& dir = scratch.path();
  const std::string run = dir + "/run";
  Outcome o = run_with_free_height(
      dir, "--set robust.variants=4 --set ga.population_size=6 --set ga.generations=2");
  ASSERT_EQ(o.code, 0) << o.err;
  const nlohmann::json result = nlohmann::json::parse(read_file(run + "/result.json"));
  ASSERT_TRUE(result.at("best_genes").contains("pos_ground_mm")) << result;
  const double height = result.at("best_genes").at("pos_ground_mm").get<double>();
  o = gripfarm("robustness " + run + " --variants 4 --workers 2 --quiet", dir);
  ASSERT_EQ(o.code, 0) << o.err;
  // The check's scenario places the gripper where the run chose, with eight genes left.
  const nlohmann::json checked =
      nlohmann::json::parse(read_file(run + "/held-out/scenario.json"));
  EXPECT_EQ(checked.at("environment").at("pos_ground_mm").get<double>(), height);
  EXPECT_FALSE(checked.contains("extra_genes"));
  const nlohmann::json held = nlohmann::json::parse(read_file(run + "/held-out.json"));
  EXPECT_EQ(held.at("variants").get<int>(), 4) << held;
}

}  // namespace
}  // namespace gripfarm::report_test
