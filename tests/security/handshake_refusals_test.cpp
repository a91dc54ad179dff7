// A failed CURVE handshake, seen from the worker (docs/security.md, "What the worker sees"): a key
// the coordinator does not list is refused by its ZAP handler, and a worker pinning another
// server key has every handshake closed. Both used to log only "coordinator silent" and retry
// for ever; the worker's socket monitor now names the reason and the worker exits 5, as for a
// `refused` message. Real processes, sockets on 127.0.0.1.

#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/membership/membership_support.hpp"

namespace gripfarm::test {
namespace {

constexpr int kRefusedExit = 5;

/// A keyed coordinator whose allow-list holds listed.pub only (stranger.key is not in it).
struct KeyedCoordinator {
  TempDir dir;
  std::unique_ptr<FarmProcess> process;
  std::string endpoint;
  KeyedCoordinator() {
    for (const char* name : {"coord", "listed", "stranger"}) {
      FarmProcess keygen({"keygen", name, "--out", dir.path()});
      EXPECT_EQ(keygen.wait_exit(20s), std::optional<int>(0)) << keygen.all_output();
    }
    write_file(dir.path("allow"), read_file(dir.path("listed.pub")));
    write_file(dir.path("s.json"), slow_scenario(4, 3, 0.01).dump());
    process = std::make_unique<FarmProcess>(std::vector<std::string>{
        "coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*", "--run-dir",
        dir.path("run"), "--key", dir.path("coord.key"), "--allow", dir.path("allow"), "--quiet"});
    endpoint = wait_for_endpoint(*process);
  }
  std::vector<std::string> worker(const std::string& key, const std::string& server_pub) const {
    return {"worker",
            "--connect",
            endpoint,
            "--key",
            dir.path(key + ".key"),
            "--server-key",
            dir.path(server_pub + ".pub"),
            "--exit-when-finished"};
  }
  /// The Z85 public key in NAME.pub.
  std::string public_key(const std::string& name) const {
    const std::string text = read_file(dir.path(name + ".pub"));
    const auto at = text.find("public-key = \"");
    return at == std::string::npos ? "" : text.substr(at + 14, 40);
  }
};

TEST(HandshakeRefusals, AWorkerWhoseKeyIsNotListedIsToldSoAndExitsWithTheRefusalCode) {
  KeyedCoordinator c;
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  FarmProcess stranger(c.worker("stranger", "coord"));
  ASSERT_EQ(stranger.wait_exit(20s), std::optional<int>(kRefusedExit)) << stranger.all_output();
  EXPECT_EQ(stranger.count_lines("the coordinator at " + c.endpoint +
                                 " refused this worker's key .*ZAP status 400.*exiting with "
                                 "status 5"),
            1u)
      << stranger.all_output();
  // Named by its key (Z85 holds regex characters: a plain search).
  EXPECT_NE(stranger.all_output().find("refused this worker's key " + c.public_key("stranger")),
            std::string::npos)
      << stranger.all_output();
  // At the ZAP refusal itself, not after a silence period of failed handshakes.
  EXPECT_EQ(stranger.count_lines("coordinator silent|handshakes failed in a row"), 0u)
      << stranger.all_output();
  EXPECT_TRUE(c.process->wait_for_line("refused a connection .* key not in the allow-list", 5s))
      << c.process->all_output();
  // The same coordinator serves the listed key: the refusal was the key's, not the setup's.
  FarmProcess listed(c.worker("listed", "coord"));
  EXPECT_EQ(c.process->wait_exit(60s), std::optional<int>(0)) << c.process->all_output();
  EXPECT_EQ(listed.wait_exit(20s), std::optional<int>(0)) << listed.all_output();
}

TEST(HandshakeRefusals, AWorkerPinningAnotherServerKeyNamesTheReasonAndExitsWithTheRefusalCode) {
  KeyedCoordinator c;
  ASSERT_FALSE(c.endpoint.empty()) << c.process->all_output();
  // A listed key, but it pins stranger.pub as the coordinator's key.
  FarmProcess pinned(c.worker("listed", "stranger"));
  ASSERT_EQ(pinned.wait_exit(30s), std::optional<int>(kRefusedExit)) << pinned.all_output();
  EXPECT_EQ(pinned.count_lines("the CURVE handshake with " + c.endpoint +
                               " failed .*another key than the one --server-key pins.*"
                               "handshakes failed in a row: exiting with status 5"),
            1u)
      << pinned.all_output();
  EXPECT_TRUE(c.process->wait_for_line("a peer failed the CURVE handshake", 5s))
      << c.process->all_output();
  c.process->signal(SIGTERM);
  EXPECT_EQ(c.process->wait_exit(20s), std::optional<int>(128 + SIGTERM));
}

}  // namespace
}  // namespace gripfarm::test
