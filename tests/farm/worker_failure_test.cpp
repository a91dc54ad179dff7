// Workers that die, evaluations that hang and evaluations that crash: the run finishes, with
// the same result as without the fault where the fault is not the design's own.

#include <map>
#include <set>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

nlohmann::json reference_result(const TempDir& dir, const nlohmann::json& scenario) {
  write_file(dir.path("reference.json"), scenario.dump());
  FarmProcess run({"run", "--scenario", dir.path("reference.json"), "--workers", "1", "--run-dir",
                   dir.path("reference"), "--quiet"});
  EXPECT_EQ(run.wait_exit(120s), std::optional<int>(0)) << run.all_output();
  return read_json(dir.path("reference/result.json"));
}

/// Final results per design (genes as JSON text).
std::map<std::string, std::vector<nlohmann::json>> final_results(const std::string& journal) {
  std::map<std::string, std::vector<nlohmann::json>> out;
  for (const auto& j : read_journal_lines(journal)) {
    if (j.at("type") == "result" && j.at("final").get<bool>()) out[j.at("genes").dump()].push_back(j);
  }
  return out;
}

TEST(FarmWorkers, ARunSurvivesAWorkerKilledMidRunWithTheFaultFreeResult) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 10, 0.004);
  const auto reference = reference_result(dir, scenario);

  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*",
                           "--run-dir", dir.path("run"), "--heartbeat-ms", "100", "--liveness", "3"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess victim({"worker", "--connect", endpoint});
  FarmProcess survivor({"worker", "--connect", endpoint});
  ASSERT_TRUE(coordinator.wait_for_line("gen 2/")) << coordinator.all_output();
  victim.signal(SIGKILL);
  EXPECT_EQ(victim.wait_exit(10s), std::optional<int>(128 + SIGKILL));

  EXPECT_EQ(coordinator.wait_exit(60s), std::optional<int>(0)) << coordinator.all_output();
  EXPECT_GE(coordinator.count_lines("declared dead|dropping it"), 1u) << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_EQ(result.at("best_genes"), reference.at("best_genes"));
  EXPECT_EQ(result.at("best_fitness"), reference.at("best_fitness"));
  const auto finals = final_results(dir.path("run/journal.jsonl"));
  EXPECT_EQ(static_cast<long long>(finals.size()), result.at("unique_designs").get<long long>());
  for (const auto& [genes, lines] : finals) EXPECT_EQ(lines.size(), 1u) << genes;
}

TEST(FarmWorkers, AHangingEvaluationIsKilledAtTheTimeoutAndScoredAsTimeout) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 3);
  scenario["timeout_s"] = 0.2;
  scenario["fault"] = {{"hang_probability", 0.1}};
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("run")});
  EXPECT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  EXPECT_EQ(run.count_lines("ended unexpectedly"), 0u) << "the worker itself must survive";

  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_GE(result.at("timeouts").get<long long>(), 1);
  int timeouts = 0, after_first_timeout = 0;
  for (const auto& [genes, lines] : final_results(dir.path("run/journal.jsonl"))) {
    const auto& r = lines.front().at("result");
    if (r.at("reason") == "timeout") {
      ++timeouts;
      EXPECT_EQ(r.at("fitness"), 40.0);
      EXPECT_EQ(r.at("status"), "penalty");
      EXPECT_GE(r.at("wall_time_s").get<double>(), 0.2);
    }
  }
  EXPECT_GE(timeouts, 1);
  bool seen_timeout = false;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") != "result") continue;
    if (seen_timeout && j.at("result").at("reason").is_null()) ++after_first_timeout;
    seen_timeout = seen_timeout || j.at("result").at("reason") == "timeout";
  }
  EXPECT_GT(after_first_timeout, 0) << "the same worker went on serving after the kill";
}

TEST(FarmWorkers, ACrashingEvaluationIsRetriedOnceElsewhereThenPenalisedAsCrashed) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 4, 0.002);
  scenario["fault"] = {{"crash_probability", 0.25}};
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("run")});
  EXPECT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  EXPECT_EQ(run.count_lines("ended unexpectedly"), 0u) << "workers must survive their children";

  struct Attempt {
    nlohmann::json line;
    std::size_t workers_seen;  ///< distinct workers dispatched to when this result arrived
  };
  std::map<std::string, std::vector<Attempt>> attempts;
  std::set<std::string> workers;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "dispatch") workers.insert(j.at("worker").get<std::string>());
    if (j.at("type") == "result") attempts[j.at("genes").dump()].push_back({j, workers.size()});
  }
  int crashed = 0, retried_elsewhere = 0;
  for (const auto& [genes, lines] : attempts) {
    if (lines.back().line.at("result").at("reason") != "crashed") {
      EXPECT_EQ(lines.size(), 1u) << genes;
      continue;
    }
    ++crashed;
    ASSERT_EQ(lines.size(), 2u) << "one crash, one retry: " << genes;
    EXPECT_FALSE(lines[0].line.at("final").get<bool>());
    EXPECT_TRUE(lines[1].line.at("final").get<bool>());
    EXPECT_EQ(lines[1].line.at("result").at("fitness"), 40.0) << "penalties.crashed";
    if (lines[0].workers_seen >= 2) {  // a worker alone retries it itself
      EXPECT_NE(lines[0].line.at("worker"), lines[1].line.at("worker")) << "retried on the other worker";
      ++retried_elsewhere;
    }
  }
  EXPECT_GE(crashed, 1);
  EXPECT_GE(retried_elsewhere, 1);
  EXPECT_GE(read_json(dir.path("run/result.json")).at("crashes").get<long long>(), 1);
}

}  // namespace
}  // namespace gripfarm::test
