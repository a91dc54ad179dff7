#pragma once
// The worker's evaluation slots: the scenarios it knows, the jobs queued, one long-lived
// evaluation child per slot and the tasks each holds. It hands tasks to idle children, collects
// their results, kills a child that overruns timeout_s (reason "timeout") and replaces one that
// dies (reason "crashed"). The socket loop (worker_service.cpp) feeds it jobs and sends what it
// returns.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/protocol.hpp"
#include "common/scenario.hpp"
#include "worker/service/eval_child.hpp"

namespace gripfarm {

/// Results and rejects ready to go back to the coordinator.
struct SlotAnswers {
  std::vector<JobResult> results;
  std::vector<RejectMsg> rejects;
};

class EvaluationSlots {
 public:
  /// Sends a message at once (a reject the coordinator must see before any result).
  using Send = std::function<void(const Message&)>;

  /// Starts `slots` evaluation children. Throws std::system_error when one cannot be started.
  EvaluationSlots(int slots, Send send_now);

  std::size_t size() const { return slots_.size(); }
  /// The descriptor a slot's child answers on (-1 while the slot has no child).
  int output_fd(std::size_t slot) const;
  /// `wait`, shortened to just past the earliest deadline of a running task; at least 1 ms.
  std::chrono::milliseconds next_timeout(std::chrono::milliseconds wait) const;

  /// Learns the message's scenario if it is new (rejecting the jobs when it is missing or does
  /// not hash as announced) and queues its jobs.
  void accept(const JobsMsg& message);
  /// Hands queued tasks to idle children (a fair share each, never more than the pipe holds),
  /// then one more to each child on its last task.
  void feed();
  /// Takes what a slot's child has answered; replaces the child if it died.
  void collect(std::size_t slot);
  /// Kills the child of every slot whose current task has run past its timeout_s.
  void check_deadlines();
  /// The results and rejects gathered since the last call.
  SlotAnswers take_answers();
  /// Forgets every job of the current connection; busy children are killed and replaced.
  void drop_all_work();

 private:
  using Clock = std::chrono::steady_clock;

  struct Task {
    std::uint64_t job_id{0};
    std::vector<double> genes;
    std::string scenario_hash;
    /// Run alone: it was in a batch whose child died or hung, so which task did it is unknown.
    bool isolate{false};
  };

  struct KnownScenario {
    Scenario scenario;
    std::string text;  ///< the document as sent to children
  };

  /// One evaluation slot: a child and the tasks it holds, in the order it runs them.
  struct Slot {
    std::unique_ptr<EvalChild> child;
    std::deque<Task> running;
    Clock::time_point current_started;  ///< when running.front() started (at the latest)
  };

  /// The scenario that times and scores `task`.
  const Scenario& rules_of(const Task& task) const;
  Clock::duration limit_of(const Task& task) const;
  /// Gives a child that is on its last task the next queued one (feed()'s second pass).
  void top_up();
  void add_penalty(const Task& task, Reason reason, double wall_s);
  void collect(Slot& slot);
  void requeue_running(Slot& slot);
  static void isolate_running(Slot& slot);
  static void restart_child(Slot& slot);

  Send send_now_;
  std::vector<Slot> slots_;
  std::deque<Task> queue_;
  std::vector<JobResult> outgoing_;
  std::vector<RejectMsg> rejects_;
  std::map<std::string, KnownScenario> scenarios_;
};

}  // namespace gripfarm
