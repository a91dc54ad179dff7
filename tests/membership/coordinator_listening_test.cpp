// CoordinatorOptions::on_listening: the coordinator names its endpoint as soon as it listens,
// before it sets up the run directory, and a worker that connects and says hello then is served
// once run() starts (gripfarm run releases its local workers this way).

#include <atomic>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "coordinator/coordinator.hpp"
#include "membership_support.hpp"
#include "worker/service/worker_service.hpp"

namespace gripfarm::test {
namespace {

TEST(CoordinatorListening, NamesItsEndpointBeforeTheRunDirectoryExistsAndServesWorkersThatCallThen) {
  TempDir dir;
  const std::string run_dir = dir.path("run");
  Scenario scenario = parse_scenario(slow_scenario(4, 3, 0.0));
  auto optimizer = make_optimizer(scenario.ga, scenario.bounds, scenario.seed);
  CoordinatorOptions options;
  options.bind_endpoint = "tcp://127.0.0.1:*";
  options.run_dir = run_dir;
  options.progress = false;
  int calls = 0;
  std::string named;
  bool run_dir_existed = true;
  std::atomic<bool> worker_stop{false};
  std::atomic<int> worker_exit{-1};
  std::thread worker;
  options.on_listening = [&](const std::string& endpoint) {
    ++calls;
    named = endpoint;
    run_dir_existed = std::filesystem::exists(run_dir);
    WorkerOptions w;
    w.endpoint = endpoint;
    w.exit_when_finished = true;
    worker = std::thread([w, &worker_stop, &worker_exit] { worker_exit = run_worker(w, worker_stop); });
  };
  Coordinator coordinator(std::move(scenario), options, std::move(optimizer));
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(named, coordinator.endpoint());
  EXPECT_FALSE(run_dir_existed) << "called after the run directory was set up";
  const std::atomic<bool> stop{false};
  const RunOutcome outcome = coordinator.run(stop);
  EXPECT_TRUE(outcome.finished);
  EXPECT_EQ(outcome.result["generations"], 3);  // the whole budget, served by that one worker
  ASSERT_TRUE(worker.joinable());
  worker.join();  // told `finished`, it exits by itself
  EXPECT_EQ(worker_exit, 0);
}

}  // namespace
}  // namespace gripfarm::test
