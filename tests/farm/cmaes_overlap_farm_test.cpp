// ga.algorithm = "cmaes_overlap" through `gripfarm run`: two generations out at a time, yet the
// result is the same for 1, 2 and 4 workers bit for bit, a SIGKILLed run resumes by replaying its
// journal (the result cache answering what was simulated) to the uninterrupted result, and a
// design's robust variants, jobs of their own, give the same answer for 1 and 2 workers.

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

// 4-D sphere, lambda 8, budget 16 * 10 = 160 evaluations; exponential evaluation times, so
// results of both generations out arrive interleaved and out of order.
nlohmann::json overlap_scenario() {
  auto s = sphere_scenario(16, 10, 0.003);
  s["ga"]["algorithm"] = "cmaes_overlap";
  s["ga"]["lambda"] = 8;
  return s;
}

nlohmann::json run_scenario(const TempDir& dir, const nlohmann::json& scenario, int workers,
                            const std::string& name) {
  write_file(dir.path(name + ".json"), scenario.dump());
  FarmProcess run({"run", "--scenario", dir.path(name + ".json"), "--workers",
                   std::to_string(workers), "--run-dir", dir.path(name), "--quiet"});
  EXPECT_EQ(run.wait_exit(180s), std::optional<int>(0)) << run.all_output();
  return read_json(dir.path(name + "/result.json"));
}

TEST(FarmCmaesOverlap, OneTwoAndFourWorkersFindTheSameBestGenesBitForBit) {
  TempDir dir;
  const auto one = run_scenario(dir, overlap_scenario(), 1, "one");
  EXPECT_EQ(one.at("evaluations"), 160);
  EXPECT_EQ(one.at("stop_reason"), "max_evaluations");
  for (const int workers : {2, 4}) {
    const auto many = run_scenario(dir, overlap_scenario(), workers, "w" + std::to_string(workers));
    EXPECT_EQ(many.at("best_genes"), one.at("best_genes")) << workers << " workers";
    EXPECT_EQ(many.at("best_fitness"), one.at("best_fitness")) << workers << " workers";
    EXPECT_EQ(many.at("evaluations"), one.at("evaluations")) << workers << " workers";
  }
}

TEST(FarmCmaesOverlap, AKilledRunResumesToTheUninterruptedResult) {
  TempDir dir;
  const auto expected = run_scenario(dir, overlap_scenario(), 2, "ref");
  write_file(dir.path("s.json"), overlap_scenario().dump());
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

// The bundled cylinder with 3 robust variants per design: 10 designs per generation, each
// three simulations, two generations out at a time.
TEST(FarmCmaesOverlap, RobustVariantsGiveTheSameAnswerForOneAndTwoWorkers) {
  auto s = nlohmann::json::parse(
      read_file(std::string(GRIPFARM_SOURCE_DIR) + "/scenarios/cylinder.json"));
  s["ga"]["algorithm"] = "cmaes_overlap";
  s["ga"]["lambda"] = 10;
  s["ga"]["max_evaluations"] = 50;
  s["robust"]["variants"] = 3;
  TempDir dir;
  const auto one = run_scenario(dir, s, 1, "one");
  const auto two = run_scenario(dir, s, 2, "two");
  EXPECT_EQ(one.at("evaluations"), 50);
  EXPECT_EQ(two.at("best_genes"), one.at("best_genes"));
  EXPECT_EQ(two.at("best_fitness"), one.at("best_fitness"));
  EXPECT_EQ(two.at("robust"), one.at("robust"));
}

}  // namespace
}  // namespace gripfarm::test
