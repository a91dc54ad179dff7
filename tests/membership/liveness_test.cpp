// The liveness window (docs/farm.md, Paranoid Pirate): a worker is declared dead once it has been
// silent for more than `liveness` heartbeat periods, not sooner and not a period later. A worker
// double speaks the protocol by hand and decides exactly when it is silent: gaps just under the
// window keep it a member, the silence after its last heartbeat ends it, and workers.jsonl's
// leave time measures how long that silence lasted.

#include <gtest/gtest.h>

#include "membership_support.hpp"
#include "tests/farm/fake_worker.hpp"

namespace gripfarm::test {
namespace {

constexpr int kHeartbeatMs = 400, kLiveness = 3;
constexpr double kWindowS = kHeartbeatMs * kLiveness / 1000.0;  // 1.2 s
constexpr double kPeriodS = kHeartbeatMs / 1000.0;

/// The first workers.jsonl event `event` of the worker announcing itself as `host`.
std::optional<nlohmann::json> event_of(const std::string& log, const std::string& event,
                                       const std::string& host) {
  for (const auto& e : read_jsonl(log))
    if (e.value("event", "") == event && e.value("host", "") == host) return e;
  return std::nullopt;
}

/// Reads what the coordinator sends (and drops it) until `until` (system clock, unix seconds).
void drain_until(FakeWorker& fake, double until) {
  while (unix_now() < until) {
    const double left_ms = (until - unix_now()) * 1000;
    (void)fake.receive(std::chrono::milliseconds(static_cast<long long>(std::max(1.0, left_ms))));
  }
}

TEST(Liveness, AWorkerIsDeadAfterLivenessHeartbeatsOfSilenceNotSoonerNorAPeriodLater) {
  TempDir dir;
  auto scenario = slow_scenario(4, 100000, 0.05);
  scenario["timeout_s"] = 30;  // the jobs it never answers reach no deadline during the test
  write_file(dir.path("s.json"), scenario.dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           std::to_string(kHeartbeatMs), "--liveness", std::to_string(kLiveness),
                           "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  const std::string log = dir.path("run/workers.jsonl");
  FakeWorker fake(endpoint);
  const HelloMsg hello{"liveness-probe", 4242, 1};
  fake.send(hello);
  ASSERT_TRUE(eventually([&] { return event_of(log, "join", hello.host).has_value(); }, 20s))
      << coordinator.all_output();

  // Silent for 0.9 s at a time (3/4 of the window; liveness - 1 periods would be 0.8 s), four
  // times: still a member.
  double last_beat = unix_now();
  for (int beat = 0; beat < 4; ++beat) {
    drain_until(fake, last_beat + 0.75 * kWindowS);
    fake.send(HeartbeatMsg{});
    last_beat = unix_now();
    ASSERT_FALSE(event_of(log, "leave", hello.host).has_value())
        << "declared dead after a silence shorter than the window: " << read_file(log);
  }
  // Then silent for good: dead once the window has passed since the last heartbeat.
  ASSERT_TRUE(eventually([&] { return event_of(log, "leave", hello.host).has_value(); }, 10s))
      << read_file(log);
  const nlohmann::json leave = *event_of(log, "leave", hello.host);
  EXPECT_EQ(leave.at("reason"), "dead");
  EXPECT_EQ(leave.at("detail"), "silent for " + std::to_string(kLiveness) + " heartbeats");
  const double silent_s = leave.at("unix").get<double>() - last_beat;
  // Timestamps are written to the millisecond; `last_beat` was taken just after the send, and
  // the coordinator heard the heartbeat later still, so the silence it saw was no shorter.
  EXPECT_GT(silent_s, kWindowS - 0.002) << "dead before liveness heartbeats of silence";
  EXPECT_LT(silent_s, kWindowS + kPeriodS) << "dead a heartbeat period late or more";
}

}  // namespace
}  // namespace gripfarm::test
