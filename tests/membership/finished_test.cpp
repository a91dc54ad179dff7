// When the run is over the coordinator says `finished`: a standalone worker logs one line and
// then calls again only after the heartbeat period, doubling up to --finished-backoff-max-ms,
// without logging; --exit-when-finished makes it exit 0 instead (docs/protocol.md).

#include <zmq.hpp>

#include <gtest/gtest.h>

#include "common/protocol.hpp"
#include "membership_support.hpp"

namespace gripfarm::test {
namespace {

/// A ROUTER standing in for a finished coordinator: notes when each hello arrives and answers
/// it with `finished` (or, once told, with `welcome`).
class FinishedCoordinator {
 public:
  FinishedCoordinator() {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.bind("tcp://127.0.0.1:*");
    endpoint_ = socket_.get(zmq::sockopt::last_endpoint);
  }
  const std::string& endpoint() const { return endpoint_; }

  /// Serves until `hellos` hellos arrived or `timeout` passed; the arrival times of all of them.
  std::vector<std::chrono::steady_clock::time_point> serve(std::size_t hellos,
                                                           std::chrono::milliseconds timeout,
                                                           bool welcome_the_last = false) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (arrivals_.size() < hellos && std::chrono::steady_clock::now() < until) {
      std::vector<zmq::pollitem_t> items{{static_cast<void*>(socket_), 0, ZMQ_POLLIN, 0}};
      zmq::poll(items, 20ms);
      if (!(items[0].revents & ZMQ_POLLIN)) continue;
      zmq::message_t identity, payload;
      (void)socket_.recv(identity);
      (void)socket_.recv(payload);
      const Message m = decode(payload.to_string_view());
      if (!std::holds_alternative<HelloMsg>(m)) continue;
      arrivals_.push_back(std::chrono::steady_clock::now());
      const bool welcome = welcome_the_last && arrivals_.size() == hellos;
      const std::string answer =
          welcome ? encode(WelcomeMsg{"new-run", 100, 3, 1 << 20}) : encode(FinishedMsg{"old-run"});
      socket_.send(identity, zmq::send_flags::sndmore);
      socket_.send(zmq::buffer(answer), zmq::send_flags::none);
    }
    return arrivals_;
  }

 private:
  zmq::context_t context_{1};
  zmq::socket_t socket_{context_, zmq::socket_type::router};
  std::string endpoint_;
  std::vector<std::chrono::steady_clock::time_point> arrivals_;
};

TEST(Finished, AStandaloneWorkerLogsOneLineAndCallsAgainAfterADoublingBackOffUpToItsCap) {
  FinishedCoordinator coordinator;
  FarmProcess worker({"worker", "--connect", coordinator.endpoint(), "--heartbeat-ms", "100",
                      "--finished-backoff-max-ms", "400"});
  // Hellos: the first at start, then after waits of 100, 200, 400, 400, 400 ms.
  const std::vector<double> waits_ms{100, 200, 400, 400, 400};
  const auto arrivals = coordinator.serve(waits_ms.size() + 1, 20s);
  ASSERT_EQ(arrivals.size(), waits_ms.size() + 1) << worker.all_output();
  for (std::size_t k = 0; k < waits_ms.size(); ++k) {
    const double gap =
        std::chrono::duration<double, std::milli>(arrivals[k + 1] - arrivals[k]).count();
    EXPECT_GE(gap, waits_ms[k]) << "hello " << k + 1 << " came too early";
    EXPECT_LT(gap, waits_ms[k] + 400) << "hello " << k + 1 << " came late (loaded machine?)";
  }
  // 1.9 s and six calls later, the worker has said exactly one thing.
  EXPECT_EQ(worker.lines().size(), 1u) << worker.all_output();
  EXPECT_EQ(worker.count_lines("run old-run finished; idling \\(calling again after 100 ms, "
                               "doubling up to 400 ms, without logging\\)"),
            1u)
      << worker.all_output();
}

TEST(Finished, AnIdleWorkerServesAgainWhenACoordinatorWelcomesIt) {
  FinishedCoordinator coordinator;
  FarmProcess worker({"worker", "--connect", coordinator.endpoint(), "--heartbeat-ms", "100",
                      "--finished-backoff-max-ms", "200"});
  ASSERT_EQ(coordinator.serve(3, 20s, /*welcome_the_last=*/true).size(), 3u) << worker.all_output();
  EXPECT_TRUE(
      worker.wait_for_line("a coordinator welcomed us again \\(run new-run\\); serving", 10s))
      << worker.all_output();
  worker.signal(SIGTERM);
  EXPECT_EQ(worker.wait_exit(10s), std::optional<int>(0));
}

TEST(Finished, ExitWhenFinishedMakesTheWorkerExitZero) {
  FinishedCoordinator coordinator;
  FarmProcess worker({"worker", "--connect", coordinator.endpoint(), "--exit-when-finished"});
  ASSERT_EQ(coordinator.serve(1, 20s).size(), 1u);
  EXPECT_EQ(worker.wait_exit(10s), std::optional<int>(0)) << worker.all_output();
}

TEST(Finished, ARealCoordinatorTellsItsWorkersAndTheyStayQuietAfterItIsGone) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(6, 8, 0.005).dump());
  FarmProcess coordinator({"coordinator", "--scenario", dir.path("s.json"), "--bind",
                           "tcp://127.0.0.1:*", "--run-dir", dir.path("run"), "--heartbeat-ms",
                           "100", "--quiet"});
  const std::string endpoint = wait_for_endpoint(coordinator);
  ASSERT_FALSE(endpoint.empty()) << coordinator.all_output();
  FarmProcess worker({"worker", "--connect", endpoint, "--finished-backoff-max-ms", "300"});
  ASSERT_EQ(coordinator.wait_exit(60s), std::optional<int>(0)) << coordinator.all_output();
  ASSERT_TRUE(worker.wait_for_line("finished; idling", 5s)) << worker.all_output();
  // With the coordinator gone its calls go unanswered: still quiet, however many it makes
  // (100 + 200 + 300 ms back-off plus 300 ms waiting for an answer each, in 2 s: about 3).
  const auto until = std::chrono::steady_clock::now() + 2s;
  while (std::chrono::steady_clock::now() < until) {
    EXPECT_EQ(worker.lines().size(), 1u) << worker.all_output();
    std::this_thread::sleep_for(100ms);  // sampling the log over a window, not synchronising
  }
  EXPECT_EQ(read_json(dir.path("run/status.json"))["state"], "finished");
}

TEST(Finished, GripfarmRunTellsARemoteWorkerBeforeItExits) {
  TempDir dir;
  write_file(dir.path("s.json"), slow_scenario(6, 6, 0.005).dump());
  FarmProcess run({"run", "--scenario", dir.path("s.json"), "--workers", "0", "--run-dir",
                   dir.path("run"), "--heartbeat-ms", "100", "--quiet"});
  const std::string endpoint = wait_for_endpoint(run);
  ASSERT_FALSE(endpoint.empty()) << run.all_output();
  FarmProcess worker({"worker", "--connect", endpoint, "--exit-when-finished", "--verbose"});
  ASSERT_EQ(run.wait_exit(60s), std::optional<int>(0)) << run.all_output();
  // `run` does not linger: the message must still have left before its socket closed.
  EXPECT_EQ(worker.wait_exit(10s), std::optional<int>(0)) << worker.all_output();
  EXPECT_EQ(worker.count_lines("run [0-9a-f]+ finished; exiting"), 1u) << worker.all_output();
}

}  // namespace
}  // namespace gripfarm::test
