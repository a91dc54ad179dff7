#pragma once
// The load-balancing broker's rules, without a socket or a clock of its own: how many jobs each
// worker may hold, which queued jobs go to whom in which message, their deadlines, and what
// happens when a deadline passes (docs/farm.md, "Dispatch"). The caller passes the time and
// delivers each planned message (journal, encode, send).

#include <chrono>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "coordinator/broker/worker_pool.hpp"
#include "coordinator/run/job_table.hpp"

namespace gripfarm {

struct DispatchPolicy {
  int batch_size{1};           ///< ga.batch_size: the fewest jobs per message
  double timeout_s{10};        ///< the scenario's wall-clock limit per evaluation
  double deadline_slack_s{5};  ///< added to every deadline
  std::size_t max_message_bytes{0};
  std::size_t jobs_header_bytes{0};  ///< a jobs message with no job and no scenario
  std::size_t scenario_bytes{0};     ///< what the scenario document adds to it
  int max_requeues{2};               ///< deadlines a job may pass before it is scored lost
  int drop_after_deadlines{3};       ///< deadlines a worker may let pass in a row
};

/// Bytes one entry of a jobs message's "jobs" array takes, {"job_id":N,"genes":[...]}, with its
/// comma; 16 for the digits of the largest job id.
std::size_t job_entry_bytes(std::string_view genes_json);

class Dispatcher {
 public:
  explicit Dispatcher(DispatchPolicy policy) : policy_(policy) {}
  const DispatchPolicy& policy() const { return policy_; }

  /// Folds one evaluation's wall time into the running estimate (timeouts and crashes excluded).
  void observe_evaluation(double wall_time_s);
  /// Jobs per message that make about 2 ms of work, 1 to 512 (1 until the first result).
  int auto_batch() const;
  /// Evaluations under 20 ms: batched, two messages in flight per slot.
  bool quick_evaluations() const { return eval_time_s_ >= 0 && eval_time_s_ < 0.02; }
  /// How many jobs `w` may hold at once.
  std::size_t limit_of(const WorkerState& w) const;
  /// What every usable worker may hold together.
  std::size_t total_capacity(const WorkerPool& pool) const;

  /// Sends one planned message: the jobs already leased to `w`. Returns false when the peer is
  /// gone (the caller then removed it, re-queueing what it held).
  using Deliver = std::function<bool(WorkerState& w, const std::vector<JobState*>& jobs)>;
  /// Hands queued jobs out from the pool's ready queue (workers in the order they got room),
  /// one message each, a worker served with room left going to the back, until the queue is
  /// empty or no ready worker can take a job. Costs what it hands out, not the number of
  /// workers. The Deliver's vector is valid only during the call.
  void dispatch(WorkerPool& pool, JobTable& table, Clock::time_point now, const Deliver& deliver);

  struct Expired {
    std::uint64_t job_id{0};
    std::string worker;  ///< host:pid of the worker it was on
    bool lost{false};    ///< passed max_requeues + 1 deadlines: to be scored lost, not re-queued
  };
  struct Expiries {
    std::vector<Expired> jobs;         ///< highest id first
    std::vector<std::string> to_drop;  ///< workers that let drop_after_deadlines pass in a row
  };
  /// Releases the jobs whose deadline passed before `now` (highest id first): each is excluded
  /// from its worker, counted against it, and re-queued or given up.
  Expiries expire(WorkerPool& pool, JobTable& table, Clock::time_point now) const;

 private:
  /// Leases up to `count` queued jobs to `w` for one message that fits max_message_bytes
  /// (planned_, reused from message to message).
  const std::vector<JobState*>& plan_message(WorkerPool& pool, WorkerState& w, JobTable& table,
                                             std::size_t count, Clock::time_point now);
  static bool someone_else_can_take(const WorkerPool& pool, const JobState& job,
                                    const std::string& identity);

  DispatchPolicy policy_;
  // Kept between calls so dispatching allocates nothing once they have grown.
  std::vector<JobState*> planned_, kept_;
  std::vector<WorkerState*> stalled_;
  double eval_time_s_{-1};  ///< running mean of recent evaluation times; negative before any
};

}  // namespace gripfarm
