// Clear refusals and bans a peer cannot aim at someone else (docs/security.md, threat model):
// a banned connection is told so; a ban falls on the connection (and with CURVE the key), never
// on the host:pid a peer announces, so an impersonator cannot get an honest worker banned; a key
// removed from the allow-list is cut off at once; a run whose every worker is refused ends with
// a clear error, resumable (the give-up rule); `gripfarm status tcp://` works over CURVE.
// Real processes, sockets on 127.0.0.1 only.

#include <unistd.h>

#include <filesystem>
#include <optional>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/farm/fake_worker.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"
#include "tests/membership/membership_support.hpp"

namespace gripfarm::test {
namespace {

std::string this_host() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return host;
}

/// The next message of `fake` that is not a heartbeat, within `timeout`.
std::optional<Message> next_message(FakeWorker& fake, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    auto m = fake.receive(50ms);
    if (m && !std::holds_alternative<HeartbeatMsg>(*m)) return m;
  }
  return std::nullopt;
}

long long dispatches_to(const std::string& journal, const std::string& worker) {
  long long n = 0;
  for (const auto& j : read_journal_lines(journal))
    n += j.at("type") == "dispatch" && j.at("worker") == worker ? 1 : 0;
  return n;
}

TEST(Bans, AnImpersonatorsLieBansOnlyItsOwnConnectionAndItIsToldSo) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(8, 3).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  const HelloMsg honest_hello{"lab-pc", 100, 4};
  // The impersonator joins first under the honest worker's host:pid and lies at once.
  FakeWorker impostor(endpoint);
  impostor.send(honest_hello);
  const auto jobs = impostor.wait_for_jobs(10s);
  ASSERT_TRUE(jobs.has_value()) << coordinator.all_output();
  ResultsMsg lie = FakeWorker::answer(*jobs);
  lie.results.front().result.fitness = 0.0;  // fails the plausibility rule
  impostor.send(lie);
  const auto refused = next_message(impostor, 10s);
  ASSERT_TRUE(refused && std::holds_alternative<RefusedMsg>(*refused)) << coordinator.all_output();
  EXPECT_NE(std::get<RefusedMsg>(*refused).reason.find("banned for the rest of run " + jobs->run_id),
            std::string::npos)
      << std::get<RefusedMsg>(*refused).reason;
  // Whatever the banned connection says next is refused again, with the reason.
  impostor.send(honest_hello);
  const auto again = next_message(impostor, 10s);
  ASSERT_TRUE(again && std::holds_alternative<RefusedMsg>(*again));

  // The honest worker, same host:pid, another connection: welcomed, served, and the run ends.
  FakeWorker honest(endpoint);
  honest.send(honest_hello);
  std::optional<int> exit_code;
  bool welcomed = false;
  for (auto until = std::chrono::steady_clock::now() + 60s;
       !(exit_code = coordinator.wait_exit(0ms)) && std::chrono::steady_clock::now() < until;) {
    const auto m = honest.receive(20ms);
    if (!m) {
      honest.send(HeartbeatMsg{});
    } else if (std::holds_alternative<WelcomeMsg>(*m)) {
      welcomed = true;
    } else if (const auto* j = std::get_if<JobsMsg>(&*m)) {
      honest.send(FakeWorker::answer(*j));
    } else {
      ASSERT_FALSE(std::holds_alternative<RefusedMsg>(*m))
          << "the honest worker was refused: " << std::get<RefusedMsg>(*m).reason;
    }
  }
  EXPECT_TRUE(welcomed);
  EXPECT_EQ(exit_code, std::optional<int>(0)) << coordinator.all_output();
  const auto log = read_jsonl(dir.path("run/workers.jsonl"));
  bool left_implausible = false;
  for (const auto& e : log)
    left_implausible = left_implausible ||
                       (e.at("event") == "leave" && e.value("reason", "") == "implausible");
  EXPECT_TRUE(left_implausible);
}

TEST(GiveUp, ARunWhoseOnlyWorkerIsRefusedEndsWithAClearErrorAndResumes) {
  TempDir dir;
  write_file(dir.path("s.json"), sphere_scenario(6, 3).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--give-up-heartbeats", "5", "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  // Nobody refused yet: no give-up, however long nobody comes (4 give-up periods here).
  EXPECT_EQ(coordinator.wait_exit(2s), std::nullopt) << coordinator.all_output();
  FarmProcess worker({"worker", "--connect", endpoint, "--test-physics", "0123456789abcdef"});
  ASSERT_EQ(worker.wait_exit(20s), std::optional<int>(5)) << worker.all_output();
  EXPECT_EQ(worker.count_lines("refused by the coordinator: build mismatch"), 1u)
      << worker.all_output();
  ASSERT_EQ(coordinator.wait_exit(20s), std::optional<int>(4)) << coordinator.all_output();
  EXPECT_EQ(coordinator.count_lines("error: no usable worker for 5 heartbeats, and every worker "
                                    "that called meanwhile was refused or banned \\(1 refusal"),
            1u)
      << coordinator.all_output();
  EXPECT_EQ(read_json(dir.path("run/status.json")).at("state"), "stopped");
  FarmProcess resumed({"run", "--resume", dir.path("run"), "--workers", "2", "--quiet"});
  ASSERT_EQ(resumed.wait_exit(60s), std::optional<int>(0)) << resumed.all_output();
}

/// A keyed coordinator's directory: coord.key, w1.key, w2.key and an allow-list of both.
struct Keys {
  explicit Keys(const TempDir& dir) : dir(dir) {
    for (const char* name : {"coord", "w1", "w2", "stranger"}) {
      FarmProcess keygen({"keygen", name, "--out", dir.path()});
      EXPECT_EQ(keygen.wait_exit(20s), std::optional<int>(0)) << keygen.all_output();
    }
    write_file(dir.path("allow"), read_file(dir.path("w1.pub")) + read_file(dir.path("w2.pub")));
  }
  std::vector<std::string> worker(const std::string& endpoint, const std::string& name) const {
    return {"worker", "--connect", endpoint, "--key", dir.path(name + ".key"), "--server-key",
            dir.path("coord.pub")};
  }
  const TempDir& dir;
};

TEST(RevokedKeys, AWorkerWhoseKeyIsRemovedFromTheAllowListIsCutOffAtOnce) {
  TempDir dir;
  Keys keys(dir);
  write_file(dir.path("s.json"), slow_scenario(8, 40, 0.05).dump());  // about 10 s
  // --journal-hold-s 0: every turn's dispatch lines are in the journal when the turn ends, so the
  // count read after the cut-off is not short by lines still held.
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--key",
                           dir.path("coord.key"), "--allow", dir.path("allow"), "--quiet",
                           "--journal-hold-s", "0"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess w1(keys.worker(endpoint, "w1"));
  ASSERT_TRUE(coordinator.wait_for_line(this_host() + ":" + std::to_string(w1.pid()) + " joined"))
      << coordinator.all_output();
  FarmProcess w2(keys.worker(endpoint, "w2"));
  const std::string w2_name = this_host() + ":" + std::to_string(w2.pid());
  ASSERT_TRUE(coordinator.wait_for_line(w2_name + " joined")) << coordinator.all_output();
  // w2's key leaves the list (a new file moved into place, as an editor or mv does).
  write_file(dir.path("allow.new"), read_file(dir.path("w1.pub")));
  std::filesystem::rename(dir.path("allow.new"), dir.path("allow"));
  ASSERT_TRUE(coordinator.wait_for_line("cutting off " + w2_name + ": key .* is no longer in "
                                        "the allow-list", 20s))
      << coordinator.all_output();
  const long long dispatched_before = dispatches_to(dir.path("run/journal.jsonl"), w2_name);
  EXPECT_GT(dispatched_before, 0);
  ASSERT_EQ(w2.wait_exit(20s), std::optional<int>(5)) << w2.all_output();
  // Told why at least once: a worker with two messages in flight reads a refusal for each.
  EXPECT_GE(w2.count_lines("refused by the coordinator: key .* is no longer in the allow-list"), 1u)
      << w2.all_output();
  ASSERT_EQ(coordinator.wait_exit(120s), std::optional<int>(0)) << coordinator.all_output();
  EXPECT_EQ(dispatches_to(dir.path("run/journal.jsonl"), w2_name), dispatched_before)
      << "jobs went to the cut-off worker";
  bool revoked = false;
  for (const auto& e : read_jsonl(dir.path("run/workers.jsonl")))
    revoked = revoked || (e.at("event") == "leave" && e.value("reason", "") == "revoked");
  EXPECT_TRUE(revoked);
}

TEST(StatusOverCurve, AKeyedCoordinatorAnswersAListedKeyAndNoOneElse) {
  TempDir dir;
  Keys keys(dir);
  write_file(dir.path("s.json"), sphere_scenario(6, 3).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--key",
                           dir.path("coord.key"), "--allow", dir.path("allow"), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess listed({"status", endpoint, "--json", "--key", dir.path("w1.key"), "--server-key",
                      dir.path("coord.pub")});
  ASSERT_EQ(listed.wait_exit(20s), std::optional<int>(0)) << listed.all_output();
  // The coordinator's own key (gripfarm run's local workers use it) is always admitted too.
  FarmProcess own({"status", endpoint, "--key", dir.path("coord.key"), "--server-key",
                   dir.path("coord.pub")});
  EXPECT_EQ(own.wait_exit(20s), std::optional<int>(0)) << own.all_output();
  FarmProcess stranger({"status", endpoint, "--timeout-s", "1", "--key", dir.path("stranger.key"),
                        "--server-key", dir.path("coord.pub")});
  EXPECT_EQ(stranger.wait_exit(20s), std::optional<int>(1)) << stranger.all_output();
  FarmProcess keyless({"status", endpoint, "--timeout-s", "1"});
  EXPECT_EQ(keyless.wait_exit(20s), std::optional<int>(1)) << keyless.all_output();
  EXPECT_TRUE(coordinator.wait_for_line("refused a connection .* with key", 10s))
      << coordinator.all_output();
}

}  // namespace
}  // namespace gripfarm::test
