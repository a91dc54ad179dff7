// An allow-list that admits no key admits no worker (docs/security.md, "The allow-list"): a keyed
// coordinator whose list is empty, or holds only comments and blank lines, refuses a worker with
// a valid key pair at the handshake, says so with the worker's key and the list in its log, and
// records no join in workers.jsonl. The same worker is admitted once its key is in the list,
// so the refusal is the list's doing, not the keys'. Real processes on 127.0.0.1.

#include <regex>

#include <gtest/gtest.h>

#include "common/curve_keys.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"
#include "tests/membership/membership_support.hpp"

namespace gripfarm::test {
namespace {

/// `text` as a regular expression matching itself (Z85 keys hold $ ^ . ( and the like).
std::string literal(const std::string& text) {
  static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
  return std::regex_replace(text, special, R"(\$&)");
}

bool any_join(const std::string& workers_log) {
  for (const auto& e : read_jsonl(workers_log))
    if (e.value("event", "") == "join") return true;
  return false;
}

void expect_refused_with(const std::string& allow_list_text, const std::string& label) {
  SCOPED_TRACE(label);
  TempDir dir;
  for (const char* name : {"coord", "w1"}) {
    FarmProcess keygen({"keygen", name, "--out", dir.path()});
    ASSERT_EQ(keygen.wait_exit(20s), std::optional<int>(0)) << keygen.all_output();
  }
  const std::string worker_key = read_public_key_file(dir.path("w1.pub"));
  write_file(dir.path("allow"), allow_list_text);
  write_file(dir.path("s.json"), sphere_scenario(4, 2).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--key",
                           dir.path("coord.key"), "--allow", dir.path("allow"), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess worker({"worker", "--connect", endpoint, "--key", dir.path("w1.key"),
                      "--server-key", dir.path("coord.pub")});
  const auto refusal = coordinator.wait_for_line(
      literal("refused a connection from 127.0.0.1 with key " + worker_key), 20s);
  ASSERT_TRUE(refusal) << coordinator.all_output();
  EXPECT_NE(refusal->find(": key not in the allow-list " + dir.path("allow")), std::string::npos)
      << *refusal;
  EXPECT_EQ(coordinator.count_lines(" joined with "), 0u) << coordinator.all_output();
  EXPECT_FALSE(any_join(dir.path("run/workers.jsonl"))) << read_file(dir.path("run/workers.jsonl"));

  // The refused worker's socket monitor saw the ZAP refusal: it says so and exits 5 (a refusal).
  EXPECT_EQ(worker.wait_exit(20s), std::optional<int>(5)) << worker.all_output();
  EXPECT_TRUE(worker.wait_for_line("refused this worker's key", 1s)) << worker.all_output();

  // The same key pair, listed: admitted when started again (the list is re-read on change).
  write_file(dir.path("allow.new"), allow_list_text + worker_key + " w1\n");
  std::filesystem::rename(dir.path("allow.new"), dir.path("allow"));
  ASSERT_TRUE(coordinator.wait_for_line("allow-list .* reloaded: 1 key", 20s))
      << coordinator.all_output();
  FarmProcess again({"worker", "--connect", endpoint, "--key", dir.path("w1.key"),
                     "--server-key", dir.path("coord.pub")});
  EXPECT_TRUE(coordinator.wait_for_line(" joined with ", 30s)) << coordinator.all_output();
  EXPECT_TRUE(eventually([&] { return any_join(dir.path("run/workers.jsonl")); }, 10s));
}  // the guards kill and reap the coordinator and the worker, the folder goes with TempDir

TEST(EmptyAllowList, AnEmptyListRefusesAWorkerWithAValidKeyPair) {
  expect_refused_with("", "empty file");
}

TEST(EmptyAllowList, AListOfOnlyCommentsRefusesAWorkerWithAValidKeyPair) {
  expect_refused_with("# lab workers\n\n   # none yet\n\n", "comments and blank lines");
}

}  // namespace
}  // namespace gripfarm::test
