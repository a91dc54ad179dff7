// Keyless loopback endpoints by name and in IPv6 (docs/security.md, "The bind rule"):
// `gripfarm coordinator --bind tcp://localhost:*` and `tcp://[::1]:*` bind without keys, a
// `gripfarm worker` and `gripfarm status` reach them as tcp://localhost:PORT and tcp://[::1]:PORT,
// and the run finishes. (`gripfarm run` with both binds: FarmBinds.* in tests/farm/ops_test.cpp.)

#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

bool has_ipv6_loopback() {
  std::ifstream in("/proc/net/if_inet6");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("00000000000000000000000000000001", 0) == 0) return true;
  return false;
}

/// Whether /etc/hosts maps `localhost` to 127.0.0.1, as every installed Debian does. A bare root
/// has no /etc/hosts: there the coordinator's bind still resolved it, the worker's connect did not.
bool localhost_in_hosts_file() {
  std::ifstream in("/etc/hosts");
  for (std::string line; std::getline(in, line);) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::string address, name;
    if (!(words >> address) || address != "127.0.0.1") continue;
    while (words >> name)
      if (name == "localhost") return true;
  }
  return false;
}

/// The port of "tcp://HOST:PORT".
std::string port_of(const std::string& endpoint) {
  const auto colon = endpoint.rfind(':');
  return colon == std::string::npos ? std::string() : endpoint.substr(colon + 1);
}

/// A coordinator bound to `bind`, served by a worker and asked by `gripfarm status`, both at
/// `host` and the port the coordinator printed.
void serve_on(const std::string& bind, const std::string& host, const std::string& printed) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(4, 200, 0.01).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind", bind,
                           "--run-dir", dir.path("run"), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_EQ(endpoint.rfind(printed, 0), 0u) << endpoint << "\n" << coordinator.all_output();
  std::string reach = "tcp://";
  reach += host;
  reach += ':';
  reach += port_of(endpoint);
  FarmProcess worker({"worker", "--connect", reach, "--exit-when-finished"});
  std::string joined = ":";  // appended, not `":" + ...`: GCC 12 warns wrongly on that here
  joined += std::to_string(worker.pid());
  joined += " joined";
  ASSERT_TRUE(coordinator.wait_for_line(joined, 20s))
      << coordinator.all_output() << worker.all_output();
  const CommandOutput status = run_gripfarm({"status", reach, "--json"});
  EXPECT_EQ(status.exit_code, 0) << status.out;
  const auto doc = nlohmann::json::parse(status.out, nullptr, false);
  ASSERT_TRUE(doc.is_object()) << status.out;
  EXPECT_EQ(doc.value("state", ""), "running") << status.out;
  ASSERT_EQ(coordinator.wait_exit(120s), std::optional<int>(0)) << coordinator.all_output();
  EXPECT_EQ(worker.wait_exit(20s), std::optional<int>(0)) << worker.all_output();
}

TEST(LoopbackEndpoints, ACoordinatorBoundToLocalhostServesAWorkerAndStatusByName) {
  if (!localhost_in_hosts_file()) GTEST_SKIP() << "/etc/hosts does not map localhost to 127.0.0.1";
  serve_on("tcp://localhost:*", "localhost", "tcp://127.0.0.1:");
}

TEST(LoopbackEndpoints, ACoordinatorBoundToIpv6LoopbackServesAWorkerAndStatus) {
  if (!has_ipv6_loopback()) GTEST_SKIP() << "no ::1 on this machine";
  serve_on("tcp://[::1]:*", "[::1]", "tcp://[::1]:");
}

}  // namespace
}  // namespace gripfarm::test
