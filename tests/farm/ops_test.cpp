// Operations (docs/farm.md): SIGHUP stops a run with a checkpoint like SIGTERM; a scenario file
// larger than kMaxScenarioFileBytes is refused without reading it all (/dev/zero); loopback
// binds by name (tcp://localhost:PORT) and IPv6 (tcp://[::1]:PORT) work.

#include <csignal>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include <gtest/gtest.h>

#include "common/scenario.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

TEST(FarmSignals, SighupStopsARunWithACheckpointAndItResumesToTheEnd) {
  TempDir dir;
  nlohmann::json s = sphere_scenario(8, 400, 0.002);
  write_file(dir.path("s.json"), s.dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--run-dir", dir.path("run"),
                   "--workers", "2", "--checkpoint-s", "0.01"});
  ASSERT_TRUE(run.wait_for_line("gen 3/")) << run.all_output();
  run.signal(SIGHUP);
  ASSERT_EQ(run.wait_exit(30s), std::optional<int>(128 + SIGHUP)) << run.all_output();
  EXPECT_EQ(read_json(dir.path("run/status.json")).at("state"), "stopped");
  ASSERT_TRUE(std::filesystem::exists(dir.path("run/checkpoint.bin")));
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(120s), std::optional<int>(0)) << resumed.all_output();
  EXPECT_EQ(resumed.count_lines("checkpoint at journal byte"), 1u) << resumed.all_output();
}

TEST(ScenarioFiles, AFileOverTheSizeLimitIsRefusedWithoutReadingItAll) {
  TempDir dir;
  FarmProcess zero({"eval", "--scenario", "/dev/zero"});
  ASSERT_EQ(zero.wait_exit(20s), std::optional<int>(2)) << zero.all_output();
  const std::string limit = std::to_string(kMaxScenarioFileBytes);
  EXPECT_EQ(zero.count_lines("/dev/zero: larger than the " + limit + " bytes"), 1u)
      << zero.all_output();
  // Exactly at the limit: read and used (a valid scenario padded with spaces); one byte more:
  // refused.
  std::string text = R"({"objective":"sphere","dimension":2})";
  text.resize(kMaxScenarioFileBytes, ' ');
  write_file(dir.path("at.json"), text);
  write_file(dir.path("over.json"), text + " ");
  FarmProcess at({"eval", "--scenario", dir.path("at.json"), "--genes", "0.5,0.25"});
  EXPECT_EQ(at.wait_exit(20s), std::optional<int>(0)) << at.all_output();
  FarmProcess over({"eval", "--scenario", dir.path("over.json"), "--genes", "0.5,0.25"});
  EXPECT_EQ(over.wait_exit(20s), std::optional<int>(2)) << over.all_output();
  EXPECT_EQ(over.count_lines("larger than the " + limit + " bytes"), 1u) << over.all_output();
}

/// Whether this machine has an IPv6 loopback address (::1): /proc/net/if_inet6 lists it.
bool has_ipv6_loopback() {
  std::ifstream in("/proc/net/if_inet6");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("00000000000000000000000000000001", 0) == 0) return true;
  return false;
}

TEST(FarmBinds, LoopbackByNameAndIpv6LoopbackBindAndServe) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 2).dump());
  std::vector<std::string> binds{"tcp://localhost:*"};
  if (has_ipv6_loopback()) binds.push_back("tcp://[::1]:*");
  for (std::size_t i = 0; i < binds.size(); ++i) {
    const std::string run_dir = dir.path("run" + std::to_string(i));
    FarmProcess run({"run", "--scenario", dir.path("s.json"), "--run-dir", run_dir, "--workers",
                     "1", "--quiet", "--bind", binds[i]});
    ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << binds[i] << "\n" << run.all_output();
    EXPECT_EQ(run.count_lines(i == 0 ? "listening on tcp://127\\.0\\.0\\.1:"
                                     : "listening on tcp://\\[::1\\]:"),
              1u)
        << run.all_output();
  }
  if (!has_ipv6_loopback()) GTEST_SKIP() << "no ::1 on this machine: the IPv6 bind was not tried";
}

}  // namespace
}  // namespace gripfarm::test
