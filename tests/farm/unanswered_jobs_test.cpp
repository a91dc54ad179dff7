// Answers that do not come, come twice, or come from the wrong place: a worker that heartbeats
// but never answers is dropped and its jobs end as "lost"; only the connection (and hello) a job
// is assigned to may answer it; each job counts once.

#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "tests/farm/fake_worker.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

/// Final result lines of the journal per job id.
std::map<std::uint64_t, std::vector<nlohmann::json>> finals_by_job(const std::string& journal) {
  std::map<std::uint64_t, std::vector<nlohmann::json>> out;
  for (const auto& j : read_journal_lines(journal)) {
    if (j.at("type") == "result" && j.at("final").get<bool>())
      out[j.at("job_id").get<std::uint64_t>()].push_back(j);
  }
  return out;
}

/// How a fake worker serves: answers jobs (or not), heartbeats, says hello again when asked.
struct Behaviour {
  bool answer{true};
};

/// Serves the coordinator with `fakes` until it exits; returns its exit code (nullopt at timeout).
std::optional<int> serve_until_exit(FarmProcess& coordinator,
                                    const std::vector<std::pair<FakeWorker*, Behaviour>>& fakes,
                                    const HelloMsg& hello,
                                    std::chrono::milliseconds timeout = 60s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  std::optional<int> exit_code;
  while (!(exit_code = coordinator.wait_exit(0ms))) {
    if (std::chrono::steady_clock::now() > until) return std::nullopt;
    for (auto& [fake, behaviour] : fakes) {
      const auto m = fake->receive(20ms);
      if (!m) {
        fake->send(HeartbeatMsg{});
        continue;
      }
      if (const auto* jobs = std::get_if<JobsMsg>(&*m); jobs != nullptr && behaviour.answer) {
        fake->send(FakeWorker::answer(*jobs));
      } else if (std::holds_alternative<ReconnectMsg>(*m)) {
        fake->send(hello);
      } else {
        fake->send(HeartbeatMsg{});
      }
    }
  }
  return exit_code;
}

nlohmann::json reference_run(const TempDir& dir, const nlohmann::json& scenario) {
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                         dir.path("ref"), "--quiet"});
  EXPECT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();
  return read_json(dir.path("ref/result.json"));
}

TEST(FarmUnansweredJobs, AWorkerThatHeartbeatsButNeverAnswersIsDroppedAndItsJobsEndAsLost) {
  TempDir dir;
  auto scenario = sphere_scenario(4, 2);
  scenario["timeout_s"] = 0.2;
  write_file(dir.path("s.json"), scenario.dump());
  constexpr int kDropAfter = 2, kMaxRequeues = 2;
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "50", "--deadline-slack-s", "0.2",
                           "--drop-after-deadlines", std::to_string(kDropAfter), "--max-requeues",
                           std::to_string(kMaxRequeues), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FakeWorker mute(endpoint);
  const HelloMsg hello{"mute", 1, 1};
  mute.send(hello);

  // Before the fix the run never ended: its jobs were re-queued at every deadline for ever.
  EXPECT_EQ(serve_until_exit(coordinator, {{&mute, Behaviour{false}}}, hello, 90s),
            std::optional<int>(0))
      << coordinator.all_output();

  // Dropped after kDropAfter deadlines in a row, not before.
  const auto& lines = coordinator.lines();
  std::size_t deadlines_before_drop = 0;
  bool dropped = false;
  for (const auto& l : lines) {
    if (std::regex_search(
            l, std::regex("mute:1 let 2 job deadlines pass in a row without answering; dropped"))) {
      dropped = true;
      break;
    }
    deadlines_before_drop +=
        std::regex_search(l, std::regex("on mute:1 passed its deadline")) ? 1 : 0;
  }
  EXPECT_TRUE(dropped) << coordinator.all_output();
  EXPECT_GE(deadlines_before_drop, static_cast<std::size_t>(kDropAfter));

  const auto result = read_json(dir.path("run/result.json"));
  const auto finals = finals_by_job(dir.path("run/journal.jsonl"));
  ASSERT_FALSE(finals.empty());
  EXPECT_EQ(result.at("lost").get<long long>(), result.at("evaluations").get<long long>())
      << "every evaluation (cache hits included) ends lost";
  for (const auto& [job, results] : finals) {
    ASSERT_EQ(results.size(), 1u) << "job " << job;
    const auto& r = results.front().at("result");
    EXPECT_EQ(r.at("status"), "penalty");
    EXPECT_EQ(r.at("reason"), "lost");
    EXPECT_EQ(r.at("fitness"), 40.0) << "penalties.timeout (default 40)";
    // Re-queued kMaxRequeues times, scored lost at the next deadline: kMaxRequeues + 1 in all.
    EXPECT_EQ(
        coordinator.count_lines("job " + std::to_string(job) + " on mute:1 passed its deadline"),
        static_cast<std::size_t>(kMaxRequeues + 1))
        << "job " << job;
  }
  EXPECT_EQ(result.at("best_fitness"), 40.0);
}

TEST(FarmUnansweredJobs, ADroppedWorkerThatJoinsAgainGetsNoJobsWhileAHealthyOneServes) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 20, 0.01);  // runs on for seconds after the drop
  scenario["timeout_s"] = 0.2;
  const auto reference = reference_run(dir, scenario);
  constexpr int kDropAfter = 2;
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "50", "--deadline-slack-s", "0.3",
                           "--drop-after-deadlines", std::to_string(kDropAfter), "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FakeWorker mute(endpoint);
  const HelloMsg hello{"mute", 1, 1};
  mute.send(hello);
  ASSERT_TRUE(coordinator.wait_for_line("mute:1 joined", 10s)) << coordinator.all_output();
  FarmProcess healthy({"worker", "--connect", endpoint});

  EXPECT_EQ(serve_until_exit(coordinator, {{&mute, Behaviour{false}}}, hello),
            std::optional<int>(0))
      << coordinator.all_output();
  EXPECT_EQ(coordinator.count_lines("mute:1 let 2 job deadlines pass in a row without answering"),
            1u)
      << coordinator.all_output();
  EXPECT_GE(coordinator.count_lines("mute:1 joined"), 2u) << "it said hello again";
  // Dropped after kDropAfter deadlines (more if several expired in the same check); none after.
  std::size_t before = 0, after = 0;
  bool dropped = false;
  for (const auto& l : coordinator.lines()) {
    dropped = dropped || l.find("mute:1 let 2 job deadlines") != std::string::npos;
    if (l.find("on mute:1 passed its deadline") != std::string::npos) ++(dropped ? after : before);
  }
  EXPECT_GE(before, static_cast<std::size_t>(kDropAfter));
  EXPECT_EQ(after, 0u) << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_EQ(result.at("lost"), 0);
  EXPECT_EQ(result.at("best_genes"), reference.at("best_genes"));
  EXPECT_EQ(result.at("best_fitness"), reference.at("best_fitness"));
}

/// Bytes waiting in the kernel's receive queue of the coordinator's side of its one established
/// loopback connection on `port` (from /proc/net/tcp), or -1 when there is no such connection.
long rx_queue_of(int port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    unsigned local_ip = 0, local_port = 0, remote_ip = 0, remote_port = 0, state = 0;
    unsigned long tx = 0, rx = 0;
    if (std::sscanf(line.c_str(), " %*d: %8X:%4X %8X:%4X %2X %lX:%lX", &local_ip, &local_port,
                    &remote_ip, &remote_port, &state, &tx, &rx) == 7 &&
        static_cast<int>(local_port) == port && state == 1) {
      return static_cast<long>(rx);
    }
  }
  return -1;
}

/// A coordinator on dir/s.json, and one fake worker that said hello, was welcomed and holds its
/// first jobs.
struct OneFakeWorker {
  explicit OneFakeWorker(const TempDir& dir)
      : coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind", "tcp://127.0.0.1:*",
                     "--run-dir", dir.path("run"), "--quiet"}),
        endpoint(wait_for_endpoint(coordinator)) {
    if (endpoint.empty()) return;
    fake = std::make_unique<FakeWorker>(endpoint);
    fake->send(hello);
    const auto until = std::chrono::steady_clock::now() + 10s;
    while (!first && std::chrono::steady_clock::now() < until) {
      const auto m = fake->receive(100ms);
      if (m && std::holds_alternative<WelcomeMsg>(*m)) welcome = std::get<WelcomeMsg>(*m);
      if (m && std::holds_alternative<JobsMsg>(*m)) first = std::get<JobsMsg>(*m);
    }
  }
  FarmProcess coordinator;
  std::string endpoint;
  const HelloMsg hello{"fake", 1, 1};
  std::unique_ptr<FakeWorker> fake;
  std::optional<WelcomeMsg> welcome;
  std::optional<JobsMsg> first;
};

TEST(FarmUnansweredJobs, AnswersFromAnEarlierHelloOnTheSameConnectionAreDropped) {
  TempDir dir;
  const auto scenario = sphere_scenario(12, 5);
  const auto reference = reference_run(dir, scenario);
  OneFakeWorker farm(dir);
  ASSERT_TRUE(farm.first) << farm.coordinator.all_output();
  ASSERT_TRUE(farm.welcome) << farm.coordinator.all_output();
  FarmProcess& coordinator = farm.coordinator;
  FakeWorker& fake = *farm.fake;
  const HelloMsg& hello = farm.hello;
  const auto& first = farm.first;
  const int port = std::stoi(farm.endpoint.substr(farm.endpoint.rfind(':') + 1));
  const std::uint64_t first_incarnation = farm.welcome->incarnation;
  ASSERT_GE(first_incarnation, 1u) << "a protocol-3 welcome names its incarnation";

  // The worker restarts (a second hello on the same connection), then answers the first
  // incarnation's jobs with a forged fitness, naming the first welcome's incarnation. The
  // coordinator is frozen meanwhile so both reach it together, before it could hand the
  // re-queued jobs to the new incarnation.
  coordinator.signal(SIGSTOP);
  ResultsMsg forged = FakeWorker::answer(*first);
  forged.incarnation = first_incarnation;
  for (auto& r : forged.results) r.result.fitness = -1000;
  const std::string hello_text = encode(hello), forged_text = encode(forged);
  fake.send_raw(hello_text);
  fake.send_raw(forged_text);
  const auto until = std::chrono::steady_clock::now() + 10s;
  // ZMTP frames: 2 header bytes for a short message, 9 for a long one.
  const long both = static_cast<long>(hello_text.size() + 2 + forged_text.size() +
                                      (forged_text.size() > 255 ? 9 : 2));
  while (rx_queue_of(port) < both && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(1ms);  // polling a kernel counter with a deadline
  }
  coordinator.signal(SIGCONT);
  // Whichever order libzmq hands the two over in (even if the re-queued job went to the new
  // incarnation first), the answer names the earlier welcome and is dropped: never implausible,
  // never banned, and the same worker finishes the run.
  const std::string second = std::to_string(first_incarnation + 1);
  ASSERT_TRUE(coordinator.wait_for_line(
      "dropped " + std::to_string(forged.results.size()) +
          " result\\(s\\) from fake:1: they "
          "answer incarnation " +
          std::to_string(first_incarnation) +
          " \\(an earlier hello on this connection\\), not its current " + second,
      10s))
      << coordinator.all_output();
  std::optional<WelcomeMsg> welcome;
  for (auto m = fake.receive(10s); m && !welcome; m = fake.receive(10s))
    if (std::holds_alternative<WelcomeMsg>(*m)) welcome = std::get<WelcomeMsg>(*m);
  ASSERT_TRUE(welcome);
  EXPECT_EQ(welcome->incarnation, first_incarnation + 1);
  EXPECT_EQ(serve_until_exit(coordinator, {{&fake, Behaviour{true}}}, hello), std::optional<int>(0))
      << coordinator.all_output();
  EXPECT_EQ(coordinator.count_lines("implausible"), 0u) << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_GE(result.at("best_fitness").get<double>(), 0.0) << "the forged -1000 must not count";
  EXPECT_EQ(result.at("best_genes"), reference.at("best_genes"));
}

TEST(FarmDuplicateResults, TheSameJobTwiceInOneResultsMessageCountsTheFirstOnly) {
  TempDir dir;
  const auto scenario = sphere_scenario(12, 5);
  const auto reference = reference_run(dir, scenario);
  OneFakeWorker farm(dir);
  ASSERT_TRUE(farm.first) << farm.coordinator.all_output();
  FarmProcess& coordinator = farm.coordinator;
  FakeWorker& fake = *farm.fake;
  const HelloMsg& hello = farm.hello;
  const auto& first = farm.first;

  ResultsMsg twice = FakeWorker::answer(*first);
  JobResult duplicate = twice.results.front();
  duplicate.result.fitness = -1000;
  twice.results.push_back(duplicate);
  fake.send(twice);
  const std::uint64_t job = duplicate.job_id;
  EXPECT_TRUE(coordinator.wait_for_line(
      "ignored duplicate result for job " + std::to_string(job) + " within one message", 10s))
      << coordinator.all_output();

  EXPECT_EQ(serve_until_exit(coordinator, {{&fake, Behaviour{true}}}, hello), std::optional<int>(0))
      << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_EQ(result.at("best_genes"), reference.at("best_genes"));
  EXPECT_EQ(result.at("best_fitness"), reference.at("best_fitness"));
  EXPECT_EQ(result.at("evaluations"), reference.at("evaluations"));
  const auto finals = finals_by_job(dir.path("run/journal.jsonl"));
  ASSERT_EQ(finals.at(job).size(), 1u);
  EXPECT_EQ(finals.at(job).front().at("result").at("fitness").get<double>(),
            sphere(first->jobs.front().genes));
}

TEST(FarmDuplicateResults, AnAnswerArrivingAfterItsJobWasRequeuedAndAnsweredElsewhereCountsOnce) {
  TempDir dir;
  auto scenario = sphere_scenario(12, 5);
  scenario["timeout_s"] = 0.2;
  const auto reference = reference_run(dir, scenario);
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--liveness", "50", "--deadline-slack-s", "0.3", "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FakeWorker slow(endpoint), quick(endpoint);
  const HelloMsg slow_hello{"slow", 1, 1}, quick_hello{"quick", 2, 1};
  slow.send(slow_hello);
  const auto held = slow.wait_for_jobs(10s);
  ASSERT_TRUE(held) << coordinator.all_output();
  const std::uint64_t job = held->jobs.front().job_id;
  quick.send(quick_hello);

  // `quick` serves until it has answered the job `slow` holds (re-queued at its deadline).
  bool answered_elsewhere = false;
  const auto until = std::chrono::steady_clock::now() + 30s;
  while (!answered_elsewhere && std::chrono::steady_clock::now() < until) {
    if (const auto m = slow.receive(5ms); m && std::holds_alternative<HeartbeatMsg>(*m))
      slow.send(HeartbeatMsg{});
    const auto m = quick.receive(20ms);
    if (!m) continue;
    if (const auto* jobs = std::get_if<JobsMsg>(&*m)) {
      quick.send(FakeWorker::answer(*jobs));
      for (const auto& j : jobs->jobs) answered_elsewhere = answered_elsewhere || j.job_id == job;
    } else {
      quick.send(HeartbeatMsg{});
    }
  }
  ASSERT_TRUE(answered_elsewhere) << coordinator.all_output();
  ASSERT_TRUE(coordinator.wait_for_line(
      "job " + std::to_string(job) + " on slow:1 passed its deadline", 10s));
  slow.send(FakeWorker::answer(*held));  // the late answer, correct but after the other one
  EXPECT_TRUE(coordinator.wait_for_line(
      "(ignored late duplicate|dropped) result for job " + std::to_string(job) + " from slow:1",
      10s))
      << coordinator.all_output();

  EXPECT_EQ(serve_until_exit(coordinator, {{&slow, Behaviour{true}}, {&quick, Behaviour{true}}},
                             slow_hello),
            std::optional<int>(0))
      << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_EQ(result.at("best_genes"), reference.at("best_genes"));
  EXPECT_EQ(result.at("evaluations"), reference.at("evaluations"));
  EXPECT_EQ(result.at("unique_designs"), reference.at("unique_designs"));
  for (const auto& [id, results] : finals_by_job(dir.path("run/journal.jsonl"))) {
    EXPECT_EQ(results.size(), 1u) << "job " << id << " counted more than once";
  }
}

}  // namespace
}  // namespace gripfarm::test
