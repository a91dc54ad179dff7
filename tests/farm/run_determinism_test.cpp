// `gripfarm run` end to end: the generational result does not depend on how many workers there
// are, and a steady-state run reaches its budget.

#include <gtest/gtest.h>

#include "common/scenario.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::test {
namespace {

nlohmann::json run_to_completion(const TempDir& dir, const nlohmann::json& scenario, int workers,
                                 const std::string& name) {
  write_file(dir.path(name + ".json"), scenario.dump());
  FarmProcess run({"run", "--scenario", dir.path(name + ".json"), "--workers",
                   std::to_string(workers), "--run-dir", dir.path(name), "--quiet"});
  const auto code = run.wait_exit(120s);
  EXPECT_EQ(code, std::optional<int>(0)) << run.all_output();
  return read_json(dir.path(name + "/result.json"));
}

TEST(FarmRun, OneTwoAndFourWorkersFindTheSameBestGenesBitForBit) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 8, 0.001);
  const auto one = run_to_completion(dir, scenario, 1, "one");
  const auto two = run_to_completion(dir, scenario, 2, "two");
  const auto four = run_to_completion(dir, scenario, 4, "four");
  ASSERT_EQ(one.at("best_genes").size(), 4u);
  EXPECT_EQ(one.at("best_genes"), two.at("best_genes"));
  EXPECT_EQ(one.at("best_genes"), four.at("best_genes"));
  EXPECT_EQ(one.at("best_fitness"), four.at("best_fitness"));
  EXPECT_EQ(one.at("generations"), 8);
  EXPECT_EQ(one.at("stop_reason"), "generations");
  EXPECT_EQ(one.at("status"), "ok");
}

TEST(FarmRun, WritesHistoryJournalSnapshotAndResult) {
  TempDir dir;
  const auto result = run_to_completion(dir, sphere_scenario(10, 3), 2, "r");
  EXPECT_TRUE(std::filesystem::exists(dir.path("r/scenario.json")));
  const auto history = read_file(dir.path("r/history.csv"));
  EXPECT_EQ(std::count(history.begin(), history.end(), '\n'), 4)
      << history;  // header + 3 generations
  const auto journal = read_journal_lines(dir.path("r/journal.jsonl"));
  long long dispatches = 0, results = 0;
  for (const auto& j : journal) {
    dispatches += j.at("type") == "dispatch";
    results += j.at("type") == "result";
  }
  EXPECT_EQ(dispatches, results);
  EXPECT_EQ(results, result.at("simulated").get<long long>());
  for (const char* key : {"best_genes", "best_fitness", "reason", "lift", "generations",
                          "evaluations", "wall_time_s", "stop_reason"}) {
    EXPECT_TRUE(result.contains(key)) << key;
  }
  EXPECT_TRUE(result.at("best_genes").contains("x0"));
}

TEST(FarmRun, AGripperRunReportsWhatItsBestDesignHolds) {
  // A short run on the bundled cylinder: result.json carries the best design's holding force as
  // the worker computed it, through the wire, the journal and the cache, bit for bit.
  TempDir dir;
  auto scenario = nlohmann::json::parse(
      read_file(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json"));
  scenario["ga"]["population_size"] = 6;
  scenario["ga"]["generations"] = 2;
  const auto result = run_to_completion(dir, scenario, 2, "grip");
  EXPECT_EQ(result.at("fitness_kind"), "holding");
  const Scenario s = parse_scenario(scenario);
  std::array<double, kGeneCount> v{};
  for (std::size_t i = 0; i < kGeneCount; ++i)
    v[i] = result.at("best_genes").at(kGeneNames[i]).get<double>();
  const EvalResult expected = simulate_gripper(s, Genes::from_array(v));
  EXPECT_EQ(result.at("best_fitness").get<double>(), expected.fitness);
  ASSERT_TRUE(result.contains("f_hold_n")) << result.dump();
  EXPECT_EQ(result.at("f_hold_n").get<double>(), expected.f_hold_n);
  EXPECT_EQ(result.at("safety_factor").get<double>(), expected.safety_factor);
  EXPECT_EQ(result.at("holds_2d").get<bool>(), expected.holds_2d);
  EXPECT_EQ(result.at("thesis_fitness").get<double>(), expected.thesis_fitness);
  EXPECT_EQ(result.at("lift").get<bool>(), expected.lift);  // F_hold >= lift_safety x F_weight
}

TEST(FarmRun, SteadyStateRunsToItsEvaluationBudget) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 1000, 0.001);
  scenario["ga"]["algorithm"] = "steady_state";
  scenario["ga"]["max_evaluations"] = 60;
  const auto result = run_to_completion(dir, scenario, 2, "ss");
  EXPECT_EQ(result.at("algorithm"), "steady_state");
  EXPECT_GE(result.at("evaluations").get<long long>(), 60);
  EXPECT_LT(result.at("best_fitness").get<double>(), 4 * 5.12 * 5.12);
}

TEST(FarmRun, RefusesBadInputWithAMessageAndANonZeroExit) {
  TempDir dir;
  FarmProcess missing(
      {"run", "--scenario", dir.path("nope.json"), "--workers", "1", "--run-dir", dir.path("x")});
  EXPECT_NE(missing.wait_exit(20s).value_or(0), 0);
  write_file(dir.path("bad.json"), "{\"objective\": \"sphere\", \"ga\": {\"population_size\": 1}}");
  FarmProcess invalid(
      {"run", "--scenario", dir.path("bad.json"), "--workers", "1", "--run-dir", dir.path("y")});
  EXPECT_NE(invalid.wait_exit(20s).value_or(0), 0);
  EXPECT_GE(invalid.count_lines("population_size"), 1u) << invalid.all_output();
  write_file(dir.path("ok.json"), sphere_scenario(4, 1).dump());
  FarmProcess bad_bind({"coordinator", "--scenario", dir.path("ok.json"), "--bind",
                        "tcp://256.1.1.1:1", "--run-dir", dir.path("z")});
  EXPECT_NE(bad_bind.wait_exit(20s).value_or(0), 0);
  EXPECT_GE(bad_bind.count_lines("--bind"), 1u) << bad_bind.all_output();
  FarmProcess no_connect({"worker", "--slots", "0", "--connect", "tcp://127.0.0.1:1"});
  EXPECT_NE(no_connect.wait_exit(20s).value_or(0), 0);
}

}  // namespace
}  // namespace gripfarm::test
