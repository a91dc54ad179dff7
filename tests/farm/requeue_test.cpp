// The deadline re-queue count (docs/farm.md, `--max-requeues`): a worker frozen mid-job (SIGSTOP:
// its connection stays open, so only the job's deadline can free the job) has each of its jobs
// re-queued at the deadline with the count in the log, "re-queued (1 of N re-queues)", and a
// job re-queued N times is scored lost at its next deadline: with N = 0 at the first.

#include <unistd.h>

#include <set>

#include <gtest/gtest.h>

#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

std::string host_name() {
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  return host;
}

/// Job ids dispatched to `worker` so far.
std::set<std::uint64_t> jobs_dispatched_to(const std::string& journal, const std::string& worker) {
  std::set<std::uint64_t> ids;
  for (const auto& j : read_journal_lines(journal))
    if (j.at("type") == "dispatch" && j.at("worker") == worker)
      ids.insert(j.at("job_id").get<std::uint64_t>());
  return ids;
}

/// Runs a coordinator with `max_requeues`; its first worker is frozen while its first jobs run,
/// a second one then serves the run to its end. Returns the frozen worker's jobs.
std::set<std::uint64_t> run_with_a_frozen_worker(const TempDir& dir, int max_requeues,
                                                 FarmProcess& coordinator) {
  const std::string endpoint = wait_for_endpoint(coordinator);
  EXPECT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess victim({"worker", "--connect", endpoint, "--slots", "1"});
  const std::string name = host_name() + ":" + std::to_string(victim.pid());
  const std::string journal = dir.path("run/journal.jsonl");
  // Polls the journal for the victim's first dispatch, reading the coordinator's stderr
  // meanwhile (20 ms per round, bounded by the deadline).
  for (auto until = std::chrono::steady_clock::now() + 20s;
       jobs_dispatched_to(journal, name).empty() && std::chrono::steady_clock::now() < until;)
    (void)coordinator.wait_for_line("a line that never comes", 20ms);
  victim.signal(SIGSTOP);  // within 0.5 s of the dispatch: its evaluation has not answered
  EXPECT_FALSE(jobs_dispatched_to(journal, name).empty()) << coordinator.all_output();
  FarmProcess survivor({"worker", "--connect", endpoint, "--slots", "4"});
  EXPECT_EQ(coordinator.wait_exit(90s), std::optional<int>(0))
      << "max-requeues " << max_requeues << "\n"
      << coordinator.all_output();
  // Frozen from its first job on, the victim answered none of the jobs it was given; dropped at
  // its first missed deadline (--drop-after-deadlines 1), it was given no more.
  const std::set<std::uint64_t> frozen_jobs = jobs_dispatched_to(journal, name);
  for (std::uint64_t job : frozen_jobs) {
    const std::string head = "job " + std::to_string(job) + " on " + name + " passed its deadline";
    if (max_requeues == 0) {
      EXPECT_EQ(coordinator.count_lines(head + " 1 times; scored lost"), 1u)
          << coordinator.all_output();
    } else {
      EXPECT_EQ(coordinator.count_lines(head + "; re-queued \\(1 of " +
                                        std::to_string(max_requeues) + " re-queues\\)"),
                1u)
          << coordinator.all_output();
    }
  }
  return frozen_jobs;  // the victim is SIGKILLed (and reaped) by its guard, stopped or not
}

nlohmann::json constant_sleep_scenario() {
  auto scenario = sphere_scenario(4, 2, 0.5);
  scenario["synthetic"]["distribution"] = "constant";  // every evaluation takes 0.5 s
  scenario["timeout_s"] = 1;                             // deadline: 1 s + 0.3 s of slack
  return scenario;
}

TEST(FarmRequeues, AFrozenWorkersJobIsRequeuedOnceAtItsDeadlineAndAnsweredElsewhere) {
  TempDir dir;
  write_file(dir.path("s.json"), constant_sleep_scenario().dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "1000", "--deadline-slack-s", "0.3",
                           "--journal-hold-s", "0", "--drop-after-deadlines", "1", "--max-requeues", "1"});
  const auto frozen = run_with_a_frozen_worker(dir, 1, coordinator);
  EXPECT_EQ(read_json(dir.path("run/result.json")).at("lost"), 0);
  // Re-queued once, then answered by the other worker: a final result that is not "lost".
  std::set<std::uint64_t> answered;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl")))
    if (j.at("type") == "result" && j.at("final").get<bool>() &&
        j.at("result").at("reason").is_null())
      answered.insert(j.at("job_id").get<std::uint64_t>());
  for (std::uint64_t job : frozen) EXPECT_TRUE(answered.contains(job)) << "job " << job;
}

TEST(FarmRequeues, WithNoRequeuesAllowedAFrozenWorkersJobIsLostAtItsFirstDeadline) {
  TempDir dir;
  write_file(dir.path("s.json"), constant_sleep_scenario().dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "1000", "--deadline-slack-s", "0.3",
                           "--journal-hold-s", "0", "--drop-after-deadlines", "1", "--max-requeues", "0"});
  const auto frozen = run_with_a_frozen_worker(dir, 0, coordinator);
  const auto result = read_json(dir.path("run/result.json"));
  long long lost_finals = 0;
  for (const auto& j : read_journal_lines(dir.path("run/journal.jsonl")))
    if (j.at("type") == "result" && j.at("final").get<bool>() &&
        j.at("result").at("reason") == "lost")
      ++lost_finals;
  EXPECT_EQ(lost_finals, static_cast<long long>(frozen.size()));
  EXPECT_GE(result.at("lost").get<long long>(), lost_finals) << "each individual told lost";
}

}  // namespace
}  // namespace gripfarm::test
