// A coordinator SIGKILLed mid-run resumes from its journal: same result as an uninterrupted run,
// and no evaluation with a journaled result is dispatched again.

#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

TEST(FarmResume, AKilledRunResumesToTheUninterruptedResultWithoutReDispatchingJournaledWork) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 10, 0.003);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();

  {
    FarmProcess doomed({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("run")});
    ASSERT_TRUE(doomed.wait_for_line("gen 3/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path("run/result.json")));
  {  // as if the coordinator had died in the middle of writing a line
    std::ofstream torn(dir.path("run/journal.jsonl"), std::ios::app);
    torn << R"({"type":"result","job_id":99999,"gen)";
  }

  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_GE(resumed.count_lines("torn last line"), 1u) << resumed.all_output();

  const auto expected = read_json(dir.path("ref/result.json"));
  const auto actual = read_json(dir.path("run/result.json"));
  EXPECT_EQ(actual.at("best_genes"), expected.at("best_genes"));
  EXPECT_EQ(actual.at("best_fitness"), expected.at("best_fitness"));
  EXPECT_EQ(actual.at("evaluations"), expected.at("evaluations"));
  EXPECT_TRUE(actual.at("resumed").get<bool>());

  std::set<std::string> journaled_before_resume;
  int starts = 0;
  long long redispatched = 0, dispatched_after = 0;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl"))) {
    if (j.at("type") == "start") ++starts;
    if (starts == 1 && j.at("type") == "result" && j.at("final").get<bool>()) {
      journaled_before_resume.insert(j.at("genes").dump());
    }
    if (starts == 2 && j.at("type") == "dispatch") {
      ++dispatched_after;
      redispatched += journaled_before_resume.contains(j.at("genes").dump());
    }
  }
  EXPECT_EQ(starts, 2);
  EXPECT_GT(journaled_before_resume.size(), 0u);
  EXPECT_GT(dispatched_after, 0);
  EXPECT_EQ(redispatched, 0);
}

TEST(FarmResume, AResumeWithADifferentScenarioIsRefused) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 2).dump());
  FarmProcess first({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("run"), "--quiet"});
  ASSERT_EQ(first.wait_exit(60s), std::optional<int>(0)) << first.all_output();
  FarmProcess again({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("run")});
  EXPECT_NE(again.wait_exit(20s).value_or(0), 0) << "a fresh run must not overwrite a run dir";
  FarmProcess changed({"coordinator", "--scenario", dir.path("s.json"), "--set", "seed=99", "--run-dir",
                       dir.path("run"), "--resume", "--bind", "tcp://127.0.0.1:*"});
  EXPECT_NE(changed.wait_exit(20s).value_or(0), 0);
  EXPECT_GE(changed.count_lines("differs from the run's snapshot"), 1u) << changed.all_output();
}

}  // namespace
}  // namespace gripfarm::test
