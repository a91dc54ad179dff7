// A worker that does not know its endpoint yet (gripfarm run's preforked workers,
// WorkerOptions::await_endpoint) gets ready first: its ZeroMQ I/O thread and its evaluation
// child exist before it asks for the endpoint, so their start-up overlaps the coordinator's.

#include <dirent.h>

#include <atomic>
#include <fstream>
#include <future>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include <zmq.hpp>

#include <gtest/gtest.h>

#include "common/protocol.hpp"
#include "worker/service/worker_service.hpp"

namespace gripfarm::test {
namespace {

using namespace std::chrono_literals;

/// This process's threads (/proc/self/task): a thread is listed once pthread_create returns.
std::size_t thread_count() {
  std::size_t n = 0;
  DIR* tasks = ::opendir("/proc/self/task");
  if (tasks == nullptr) return 0;
  while (const dirent* entry = ::readdir(tasks))
    if (entry->d_name[0] != '.') ++n;
  ::closedir(tasks);
  return n;
}

/// The child processes of every thread of this process (/proc/self/task/*/children).
std::set<long> child_pids() {
  std::set<long> pids;
  DIR* tasks = ::opendir("/proc/self/task");
  if (tasks == nullptr) return pids;
  while (const dirent* entry = ::readdir(tasks)) {
    if (entry->d_name[0] == '.') continue;
    std::ifstream children(std::string("/proc/self/task/") + entry->d_name + "/children");
    for (long pid; children >> pid;) pids.insert(pid);
  }
  ::closedir(tasks);
  return pids;
}

/// A worker run in a thread of the test, its endpoint handed over by the test.
struct AwaitingWorker {
  std::promise<void> asked;  ///< set when the worker calls await_endpoint
  std::promise<std::optional<std::string>> endpoint;
  std::atomic<bool> stop{false};
  std::atomic<int> exit_code{-1};
  std::thread thread;

  AwaitingWorker() {
    WorkerOptions w;
    w.slots = 1;
    w.heartbeat = 100ms;
    w.exit_when_finished = true;
    w.await_endpoint = [this] {
      asked.set_value();
      return endpoint.get_future().get();
    };
    thread = std::thread([this, w] { exit_code = run_worker(w, stop); });
  }
  ~AwaitingWorker() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
};

TEST(WorkerStart, AWorkerWaitingForItsEndpointHasItsSocketThreadAndEvaluationChildReady) {
  const std::size_t threads_before = thread_count();
  ASSERT_TRUE(child_pids().empty());
  AwaitingWorker worker;
  ASSERT_EQ(worker.asked.get_future().wait_for(30s), std::future_status::ready);
  // The worker's own thread, and ZeroMQ's I/O and reaper threads, which its first socket starts.
  EXPECT_EQ(thread_count(), threads_before + 3);
  EXPECT_EQ(child_pids().size(), 1u) << "the slot's evaluation child";

  // Given the endpoint, it says hello at once and serves until the run is over.
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  router.bind("tcp://127.0.0.1:*");
  worker.endpoint.set_value(router.get(zmq::sockopt::last_endpoint));
  std::vector<zmq::pollitem_t> items{{static_cast<void*>(router), 0, ZMQ_POLLIN, 0}};
  ASSERT_EQ(zmq::poll(items, 30s), 1);
  zmq::message_t identity, payload;
  ASSERT_TRUE(router.recv(identity));
  ASSERT_TRUE(router.recv(payload));
  EXPECT_TRUE(std::holds_alternative<HelloMsg>(decode(payload.to_string_view())));
  router.send(identity, zmq::send_flags::sndmore);
  router.send(zmq::buffer(encode(FinishedMsg{"run-1"})), zmq::send_flags::none);
  worker.thread.join();
  EXPECT_EQ(worker.exit_code, 0);
  EXPECT_TRUE(child_pids().empty()) << "its evaluation child outlived it";
}

TEST(WorkerStart, AWorkerWhoseRunEndedBeforeItsEndpointCameReturnsZeroAndLeavesNoChild) {
  AwaitingWorker worker;
  ASSERT_EQ(worker.asked.get_future().wait_for(30s), std::future_status::ready);
  worker.endpoint.set_value(std::nullopt);
  worker.thread.join();
  EXPECT_EQ(worker.exit_code, 0);
  EXPECT_TRUE(child_pids().empty());
}

}  // namespace
}  // namespace gripfarm::test
