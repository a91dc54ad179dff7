// `gripfarm run` whose local workers keep dying: each is replaced after a growing back-off, up to
// the restart budget; then the run stops with exit 3 instead of waiting for ever, and a resume
// finishes it with the result of an uninterrupted run.


#include <fstream>
#include <optional>
#include <regex>
#include <set>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

TEST(FarmLocalRestarts, WorkersThatKeepDyingStopTheRunWithExit3AndAResumeFinishesItUnchanged) {
  TempDir dir;
  const auto scenario = sphere_scenario(8, 40, 0.01);  // about 3 s of evaluations
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(120s), std::optional<int>(0)) << reference.all_output();

  constexpr int kRestarts = 2;
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                   dir.path("run"), "--max-worker-restarts", std::to_string(kRestarts),
                   "--heartbeat-ms", "100"});
  ASSERT_TRUE(run.wait_for_line("gen 1/", 30s)) << run.all_output();
  std::set<pid_t> killed;
  std::optional<std::chrono::steady_clock::time_point> first_kill;
  std::optional<int> code;
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (!(code = run.wait_exit(10ms)) && std::chrono::steady_clock::now() < until) {
    for (pid_t child : children_of(run.pid())) {
      // Only the budget's workers: past them a child may be LeakSanitizer's tracer at exit (ASan
      // builds), and a replacement the budget does not allow shows as exit 0 and a fourth
      // "starting another in" line below.
      if (killed.contains(child) || killed.size() > static_cast<std::size_t>(kRestarts)) continue;
      ::kill(child, SIGKILL);
      killed.insert(child);
      if (!first_kill) first_kill = std::chrono::steady_clock::now();
    }
  }
  ASSERT_TRUE(code) << "the run waited for ever with no worker left\n" << run.all_output();
  const double failing_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - *first_kill).count();
  EXPECT_EQ(*code, 3) << run.all_output();
  EXPECT_EQ(killed.size(), static_cast<std::size_t>(kRestarts + 1)) << run.all_output();
  EXPECT_EQ(run.count_lines("starting another in"), static_cast<std::size_t>(kRestarts));
  EXPECT_EQ(run.count_lines("restart budget \\(2\\) is spent, not replacing it"), 1u)
      << run.all_output();
  EXPECT_EQ(run.count_lines("error: every local worker died .*--resume"), 1u) << run.all_output();
  // Back-off 250 ms, then 500 ms: the replacements cannot all have come sooner.
  EXPECT_GE(failing_s, 0.75);
  EXPECT_FALSE(std::filesystem::exists(dir.path("run/result.json")));

  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "1", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  const auto expected = read_json(dir.path("ref/result.json"));
  EXPECT_EQ(result.at("best_genes"), expected.at("best_genes"));
  EXPECT_EQ(result.at("best_fitness"), expected.at("best_fitness"));
  EXPECT_EQ(result.at("lost"), 0);
}

}  // namespace
}  // namespace gripfarm::test
