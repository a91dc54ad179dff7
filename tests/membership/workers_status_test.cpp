// Membership you can see: RUN_DIR/workers.jsonl records real workers joining and leaving (a
// SIGKILLed one as "dead", its connection lost; a frozen one as "dead" once `liveness`
// heartbeats passed in silence), and `gripfarm status` shows the live run
// from its run dir and from its endpoint, with counts that add up to the journal's
// (docs/farm.md, "Who is connected").

#include <regex>

#include <gtest/gtest.h>

#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

const nlohmann::json* worker_with_pid(const nlohmann::json& list, pid_t pid) {
  for (const auto& w : list) {
    if (w.value("pid", -1LL) == pid) return &w;
  }
  return nullptr;
}

/// Final result entries per worker (host:pid) in a run's journal.
std::map<std::string, long long> journal_finals(const std::string& journal) {
  std::map<std::string, long long> out;
  for (const auto& line : read_journal_lines(journal)) {
    if (line.value("type", "") == "result" && line.value("final", false) &&
        line["result"].value("reason", nlohmann::json()) != "lost") {
      ++out[line["worker"].get<std::string>()];
    }
  }
  return out;
}

TEST(WorkersLog, RecordsJoinsAByeAFrozenAndASigkilledWorkerAsDead) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(8, 100000, 0.02).dump());
  const double before = unix_now();
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "3", "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess a({"worker", "--connect", endpoint, "--slots", "1"});
  FarmProcess b({"worker", "--connect", endpoint, "--slots", "2"});
  FarmProcess c({"worker", "--connect", endpoint, "--slots", "1"});
  const std::string log = dir.path("run/workers.jsonl");
  ASSERT_TRUE(eventually([&] { return read_jsonl(log).size() >= 3; }, 20s));

  // Live: the status from the run dir and from the endpoint list both, with their slots.
  ASSERT_TRUE(eventually(
      [&] {
        const auto s = run_gripfarm({"status", dir.path("run"), "--json"});
        const auto doc = nlohmann::json::parse(s.out, nullptr, false);
        return s.exit_code == 0 && doc.is_object() && doc["workers"].size() == 3;
      },
      10s));
  for (const std::string& target : {dir.path("run"), endpoint}) {
    const auto s = run_gripfarm({"status", target, "--json"});
    ASSERT_EQ(s.exit_code, 0) << target << "\n" << s.out;
    const auto doc = nlohmann::json::parse(s.out);
    EXPECT_EQ(doc["observed_state"], "running") << target;
    const auto* wa = worker_with_pid(doc["workers"], a.pid());
    const auto* wb = worker_with_pid(doc["workers"], b.pid());
    ASSERT_TRUE(wa && wb) << target << "\n" << doc.dump(1);
    EXPECT_EQ((*wa)["slots"], 1);
    EXPECT_EQ((*wb)["slots"], 2);
    EXPECT_EQ((*wa)["address"], "127.0.0.1");
    EXPECT_EQ((*wa)["build"]["physics"], physics_of_this_build());
    EXPECT_LE((*wb)["busy_slots"].get<int>(), 2);
    // One snapshot: what the workers computed is what the run counts as simulated.
    long long sum = 0;
    for (const auto& w : doc["workers"]) sum += w["evaluations"].get<long long>();
    for (const auto& w : doc["departed"]) sum += w["evaluations"].get<long long>();
    EXPECT_EQ(sum, doc["simulated"].get<long long>()) << target;
    // ... and never more than the journal holds for each (it is written before counting).
    const auto finals = journal_finals(dir.path("run/journal.jsonl"));
    for (const auto* w : {wa, wb}) {
      const auto it = finals.find((*w)["worker"].get<std::string>());
      EXPECT_LE((*w)["evaluations"].get<long long>(), it == finals.end() ? 0 : it->second);
    }
  }
  const auto text = run_gripfarm({"status", endpoint});
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("): running"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(":" + std::to_string(a.pid())), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("workers: 3 connected, 4 slot(s)"), std::string::npos) << text.out;

  auto left = [&](pid_t pid) -> std::optional<nlohmann::json> {
    for (const auto& e : read_jsonl(log)) {
      if (e["event"] == "leave" && e["pid"] == pid) return e;
    }
    return std::nullopt;
  };
  // Frozen: its connection stays open, its heartbeats stop; dead after liveness x heartbeat.
  c.signal(SIGSTOP);
  const auto stopped_at = std::chrono::steady_clock::now();
  ASSERT_TRUE(eventually([&] { return left(c.pid()).has_value(); }, 10s)) << read_file(log);
  // Silence counts from its last heartbeat, which can be up to one period before the stop:
  // dead no sooner than (liveness - 1) x heartbeat after it (measured 283 ms once on a fresh root).
  EXPECT_GE(std::chrono::steady_clock::now() - stopped_at, 200ms);
  EXPECT_EQ((*left(c.pid()))["reason"], "dead");
  EXPECT_EQ((*left(c.pid()))["detail"], "silent for 3 heartbeats");
  c.signal(SIGKILL);
  // Killed: the kernel closes its connection and the next send to it fails.
  a.signal(SIGKILL);
  ASSERT_EQ(a.wait_exit(5s), std::optional<int>(128 + SIGKILL));
  ASSERT_TRUE(eventually([&] { return left(a.pid()).has_value(); }, 10s)) << read_file(log);
  EXPECT_EQ((*left(a.pid()))["reason"], "dead");
  b.signal(SIGTERM);
  EXPECT_EQ(b.wait_exit(10s), std::optional<int>(0));
  ASSERT_TRUE(eventually([&] { return left(b.pid()).has_value(); }, 10s)) << read_file(log);
  EXPECT_EQ((*left(b.pid()))["reason"], "bye");

  const auto events = read_jsonl(log);
  ASSERT_EQ(events.size(), 6u) << read_file(log);
  double last = before - 1;
  const std::regex iso(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)");
  for (const auto& e : events) {
    const double t = e["unix"].get<double>();
    EXPECT_GE(t, last) << e.dump();
    EXPECT_GE(t, before - 1);
    EXPECT_LE(t, unix_now() + 1);
    last = t;
    EXPECT_TRUE(std::regex_match(e["t"].get<std::string>(), iso)) << e.dump();
    EXPECT_EQ(e["host"], events[0]["host"]);
  }
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(events[i]["event"], "join");

  coordinator.signal(SIGTERM);
  EXPECT_EQ(coordinator.wait_exit(20s), std::optional<int>(128 + SIGTERM));
  const auto stopped = run_gripfarm({"status", dir.path("run")});
  EXPECT_EQ(stopped.exit_code, 1) << stopped.out;
  EXPECT_NE(stopped.out.find("not running"), std::string::npos) << stopped.out;
}

TEST(Status, AFinishedRunSaysSoAndItsWorkersCountsAddUpToTheJournal) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(8, 10, 0.01).dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "2", "--run-dir",
                   dir.path("run"), "--quiet"});
  ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  const auto s = run_gripfarm({"status", dir.path("run"), "--json"});
  ASSERT_EQ(s.exit_code, 0) << s.out;
  const auto doc = nlohmann::json::parse(s.out);
  EXPECT_EQ(doc["state"], "finished");
  EXPECT_TRUE(doc["workers"].empty());
  ASSERT_GE(doc["departed"].size(), 1u) << doc.dump(1);
  const auto finals = journal_finals(dir.path("run/journal.jsonl"));
  long long sum = 0;
  for (const auto& w : doc["departed"]) {
    EXPECT_EQ(w["left_reason"], "finished");
    const auto it = finals.find(w["worker"].get<std::string>());
    ASSERT_NE(it, finals.end()) << w.dump();
    EXPECT_EQ(w["evaluations"].get<long long>(), it->second) << w.dump();
    sum += it->second;
  }
  EXPECT_EQ(sum, read_json(dir.path("run/result.json"))["simulated"].get<long long>());
  const auto text = run_gripfarm({"status", dir.path("run")});
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_NE(text.out.find("): finished"), std::string::npos) << text.out;

  // Nothing listens any more: asking an endpoint is a clear "no answer", exit 1, not a hang.
  const auto none =
      run_gripfarm({"status", doc["endpoint"].get<std::string>(), "--timeout-s", "0.5"});
  EXPECT_EQ(none.exit_code, 1);
}

TEST(Status, AKilledCoordinatorsRunDirReadsNotRunning) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(6, 100000, 0.01).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--quiet"});
  ASSERT_FALSE(wait_for_endpoint(coordinator).empty()) << coordinator.all_output();
  ASSERT_TRUE(eventually(
      [&] {
        return run_gripfarm({"status", dir.path("run")}).exit_code == 0;
      },
      10s));
  coordinator.signal(SIGKILL);
  ASSERT_EQ(coordinator.wait_exit(10s), std::optional<int>(128 + SIGKILL));
  // status.json still says "running": the pid that wrote it is gone.
  EXPECT_EQ(read_json(dir.path("run/status.json"))["state"], "running");
  const auto s = run_gripfarm({"status", dir.path("run")});
  EXPECT_EQ(s.exit_code, 1) << s.out;
  EXPECT_NE(s.out.find("not running (status.json last written"), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("coordinator pid " + std::to_string(coordinator.pid()) + " is gone"),
            std::string::npos)
      << s.out;
}

TEST(Status, BadTargetsAreUsageErrors) {
  TempDir dir;
  EXPECT_EQ(run_gripfarm({"status", dir.path("nothing-here")}).exit_code, 2);
  EXPECT_EQ(run_gripfarm({"status", dir.path()}).exit_code, 2);  // no status.json
  write_file(dir.path("status.json"), "{not json");
  EXPECT_EQ(run_gripfarm({"status", dir.path()}).exit_code, 2);
}

}  // namespace
}  // namespace gripfarm::test
