// A live coordinator fed every kind of bad message by a test-made DEALER: each is logged and
// dropped, nothing crashes or stalls, and the run still ends with the correct result.

#include <optional>

#include <gtest/gtest.h>

#include "common/protocol.hpp"
#include "tests/farm/fake_worker.hpp"
#include "tests/farm/farm_harness.hpp"
#include "tests/farm/farm_scenarios.hpp"

namespace gripfarm::test {
namespace {

constexpr int kMaxMessageBytes = 65536;

std::string result_text(std::uint64_t job_id, const std::string& fitness_field) {
  return R"({"type":"results","protocol":1,"results":[{"job_id":)" + std::to_string(job_id) +
         R"(,"status":"ok","reason":null,)" + fitness_field + R"("wall_time_s":0}]})";
}

TEST(FarmBadMessages, EveryBadMessageIsLoggedAndDroppedAndTheRunStillEndsCorrectly) {
  TempDir dir;
  const auto scenario = sphere_scenario(12, 5);
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess reference({"run", "--scenario", dir.path("s.json"), "--workers", "1", "--run-dir",
                         dir.path("ref"), "--quiet"});
  ASSERT_EQ(reference.wait_exit(60s), std::optional<int>(0)) << reference.all_output();

  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--max-message-bytes",
                           std::to_string(kMaxMessageBytes)});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FakeWorker fake(endpoint);
  fake.send(HelloMsg{"fake", 1, 1});
  const auto first = fake.wait_for_jobs(10s);
  ASSERT_TRUE(first) << coordinator.all_output();
  const std::uint64_t given = first->jobs.front().job_id;

  const std::vector<std::pair<std::function<void()>, std::string>> bad{
      {[&] { fake.send_raw(std::string("\xde\xad\xbe\xef\x00garbage", 12)); },
       "dropped message .*not valid JSON"},
      {[&] { fake.send_raw(R"({"type":"results","protocol":1,"results":[{)"); },
       "dropped message .*not valid JSON"},
      {[&] { fake.send_raw(R"({"type":"gossip","protocol":1})"); },
       "dropped message .*unknown type"},
      {[&] { fake.send_raw(R"({"type":"heartbeat","protocol":7})"); },
       "dropped message .*version 7 not supported"},
      {[&] { fake.send_raw(result_text(given, R"("fitness":NaN,)")); },
       "dropped message .*not valid JSON"},
      {[&] { fake.send_raw(result_text(given, R"("fitness":null,)")); },
       "dropped message .*fitness"},
      {[&] { fake.send_raw(result_text(given, "")); }, "dropped message .*fitness"},
      {[&] {
         fake.send(ResultsMsg{{{given + 100000, FakeWorker::answer(*first).results[0].result}}, {}});
       },
       "dropped result for job .*never given"},
      {[&] {
         fake.send_raw(R"({"type":"heartbeat","protocol":1,"pad":")" +
                       std::string(kMaxMessageBytes, 'x') + "\"}");
       },
       "dropped message .*oversized"},
      {[&] { fake.send_two_frames(); }, "dropped message .*expected 1 frame"},
      {[&] {
         fake.send(WelcomeMsg{"x", 1000, 3, 1 << 20});
       },
       "dropped message .*unexpected type welcome"},
  };
  for (const auto& [send_it, logged] : bad) {
    send_it();
    EXPECT_TRUE(coordinator.wait_for_line(logged, 10s))
        << "expected a log line matching: " << logged;
  }

  // Now a correct answer, then a late duplicate with a wrong fitness: the first valid one wins.
  const ResultsMsg correct = FakeWorker::answer(*first);
  fake.send(correct);
  ResultsMsg wrong = correct;
  for (auto& r : wrong.results) r.result.fitness = -1000;
  fake.send(wrong);
  EXPECT_TRUE(coordinator.wait_for_line(
      "ignored late duplicate result for job " + std::to_string(given), 10s));

  {  // beyond libzmq's own limit the connection is cut; the coordinator does not notice more
    FakeWorker huge(endpoint);
    huge.send_raw(std::string(3 * kMaxMessageBytes + 65536, '{'));
  }

  // Serve the rest of the run like a well-behaved worker.
  std::optional<int> exit_code;
  while (!(exit_code = coordinator.wait_exit(0ms))) {
    const auto m = fake.receive(100ms);
    if (!m) continue;
    if (const auto* jobs = std::get_if<JobsMsg>(&*m)) fake.send(FakeWorker::answer(*jobs));
    if (std::holds_alternative<HeartbeatMsg>(*m)) fake.send(HeartbeatMsg{});
  }
  EXPECT_EQ(exit_code, std::optional<int>(0)) << coordinator.all_output();
  const auto result = read_json(dir.path("run/result.json"));
  EXPECT_EQ(result.at("best_genes"), read_json(dir.path("ref/result.json")).at("best_genes"));
  EXPECT_GE(result.at("best_fitness").get<double>(), 0.0)
      << "the wrong duplicate must not have counted";
}

}  // namespace
}  // namespace gripfarm::test
