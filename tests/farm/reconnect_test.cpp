// Paranoid Pirate on the worker side: when its coordinator dies and another takes over the
// endpoint (a resumed run), the same worker process reconnects and finishes the run.

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

TEST(FarmReconnect, AWorkerReconnectsAfterTheCoordinatorRestartsAndTheRunFinishes) {
  TempDir dir;
  const auto scenario = sphere_scenario(16, 10, 0.003);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir", dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();

  std::string endpoint;
  std::optional<FarmProcess> worker;
  {
    FarmProcess first({"coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*", "--run-dir",
                       dir.path("run"), "--heartbeat-ms", "100", "--liveness", "3"});
    endpoint = wait_for_endpoint(first);
    ASSERT_FALSE(endpoint.empty()) << first.all_output();
    worker.emplace(std::vector<std::string>{"worker", "--connect", endpoint});
    ASSERT_TRUE(first.wait_for_line("gen 2/")) << first.all_output();
    first.signal(SIGKILL);
    ASSERT_EQ(first.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  }

  FarmProcess second({"coordinator", "--run-dir", dir.path("run"), "--resume", "--bind", endpoint,
                      "--heartbeat-ms", "100", "--liveness", "3"});
  EXPECT_TRUE(second.wait_for_line(std::string(":") + std::to_string(worker->pid()) + " joined", 20s)) << second.all_output();
  EXPECT_EQ(second.wait_exit(60s), std::optional<int>(0)) << second.all_output();
  EXPECT_FALSE(worker->wait_exit(0ms)) << "the same worker process served both coordinators";
  EXPECT_EQ(read_json(dir.path("run/result.json")).at("best_genes"),
            read_json(dir.path("ref/result.json")).at("best_genes"));
}

}  // namespace
}  // namespace gripfarm::test
