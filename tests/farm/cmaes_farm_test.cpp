// ga.algorithm = "cmaes" through `gripfarm run`: the result does not depend on the number of
// workers, and a SIGKILLed run resumes by replaying its journal to the uninterrupted result.

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

// 4-D sphere, lambda 8, budget 16 * 10 = 160 evaluations (20 generations); results arrive out
// of order (exponential evaluation times).
nlohmann::json cmaes_scenario() {
  auto s = sphere_scenario(16, 10, 0.003);
  s["ga"]["algorithm"] = "cmaes";
  s["ga"]["lambda"] = 8;
  return s;
}

nlohmann::json run_to_completion(const TempDir& dir, int workers, const std::string& name) {
  write_file(dir.path(name + ".json"), cmaes_scenario().dump());
  FarmProcess run({"run", "--scenario", dir.path(name + ".json"), "--workers",
                   std::to_string(workers), "--run-dir", dir.path(name), "--quiet"});
  EXPECT_EQ(run.wait_exit(120s), std::optional<int>(0)) << run.all_output();
  return read_json(dir.path(name + "/result.json"));
}

TEST(FarmCmaes, OneAndThreeWorkersFindTheSameBestGenesBitForBit) {
  TempDir dir;
  const auto one = run_to_completion(dir, 1, "one");
  const auto three = run_to_completion(dir, 3, "three");
  EXPECT_EQ(one.at("best_genes"), three.at("best_genes"));
  EXPECT_EQ(one.at("best_fitness"), three.at("best_fitness"));
  EXPECT_EQ(one.at("evaluations"), 160);
  EXPECT_EQ(one.at("stop_reason"), "max_evaluations");
}

TEST(FarmCmaes, AKilledRunResumesToTheUninterruptedResult) {
  TempDir dir;
  const auto expected = run_to_completion(dir, 2, "ref");
  write_file(dir.path("s.json"), cmaes_scenario().dump());
  {
    FarmProcess doomed(
        {"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir", dir.path("run")});
    ASSERT_TRUE(doomed.wait_for_line("gen 5/")) << doomed.all_output();
    doomed.signal(SIGKILL);
    ASSERT_EQ(doomed.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  const auto actual = read_json(dir.path("run/result.json"));
  EXPECT_EQ(actual.at("best_genes"), expected.at("best_genes"));
  EXPECT_EQ(actual.at("best_fitness"), expected.at("best_fitness"));
  EXPECT_EQ(actual.at("evaluations"), expected.at("evaluations"));
  EXPECT_TRUE(actual.at("resumed").get<bool>());
}

}  // namespace
}  // namespace gripfarm::test
