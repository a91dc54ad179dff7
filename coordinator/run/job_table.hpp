#pragma once
// The run's jobs: each design (or variant) being evaluated, found by job id and by gene key, the
// queue of those waiting for a worker, and who waits for each answer. No socket and no clock of
// its own: the broker leases jobs out (JobLease), the run finishes them.

#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/eval_result.hpp"
#include "coordinator/run/gene_key.hpp"

namespace gripfarm {

using Clock = std::chrono::steady_clock;

/// The broker's side of a job: which worker holds it until when, where it may not go again, and
/// answers held back by --verify-share until another worker's agrees (docs/security.md).
struct JobLease {
  std::string holder;                   ///< the worker whose capacity it occupies now ("" none)
  std::uint64_t holder_incarnation{0};  ///< which hello of `holder` it was given to
  Clock::time_point deadline;
  int requeues{0};                  ///< deadlines passed (then "lost", options.max_requeues)
  std::set<std::string> excluded;   ///< workers it crashed or expired on: retry elsewhere
  std::set<std::string> assignees;  ///< every worker it was ever given to
  std::uint64_t answered_in_message{0};  ///< serial of the last results message that answered it
  struct HeldAnswer {
    EvalResult result;
    std::string identity, name, key;
  };
  std::vector<HeldAnswer> held;
};

/// One job: the run's fields (what it evaluates, what the journal knows of it) and its lease.
struct JobState {
  std::uint64_t id{0};
  std::vector<double> genes;
  GeneKey key;
  std::string genes_json;
  int dispatches{0};
  int crash_attempts{0};  ///< crashed results received (one retry is allowed)
  bool journaled{false};  ///< its genes are in the journal (written with its first dispatch)
  bool queued{false};
  bool done{false};
  std::vector<std::uint64_t> waiters;  ///< who is told its answer (handed over by finish())
  JobLease lease;
};

class JobTable {
 public:
  /// The last kRememberedFinished finished ids are remembered to tell a late duplicate as such.
  static constexpr std::size_t kRememberedFinished = 1 << 16;

  JobState* find(std::uint64_t id);
  JobState& at(std::uint64_t id) { return jobs_.at(id); }
  /// The unfinished job evaluating `key`, if any.
  std::optional<std::uint64_t> active(const GeneKey& key) const;
  std::size_t active_count() const { return active_by_key_.size(); }

  /// A new job for `genes` (whose gene_key is `key`), answered to `waiter`, queued at the back. `crash_attempts` carries
  /// the crash limit across a resume (each counts as a dispatch).
  JobState& create(GeneKey key, std::vector<double> genes, std::string genes_json,
                   int crash_attempts, std::uint64_t waiter);
  void add_waiter(std::uint64_t job_id, std::uint64_t waiter) { at(job_id).waiters.push_back(waiter); }

  /// Queues a job that is neither done, queued, nor held by a worker.
  void enqueue(JobState& job, bool front);
  bool queue_empty() const { return queue_.empty(); }
  std::size_t queue_size() const { return queue_.size(); }
  /// The next queued job a worker may take (done or leased ones are skipped), unqueued.
  JobState* take();
  /// Puts a taken job back at the front of the queue.
  void put_back(JobState& job);

  /// Marks the job done; returns who waited for its answer. Its state is kept until
  /// forget_finished(), so references stay valid for the rest of the loop's turn.
  std::vector<std::uint64_t> finish(JobState& job);
  /// Drops finished jobs' state (at the top of the loop, where no JobState& is held): it is the
  /// farm's largest per-design memory (450 MB for 900,000 jobs when kept).
  void forget_finished();
  bool recently_finished(std::uint64_t id) const { return recently_finished_set_.contains(id); }

  std::uint64_t next_id() const { return next_id_; }
  void set_next_id(std::uint64_t id) { next_id_ = id; }

  /// Every job not yet forgotten, by id (checkpoints and --verify-share walk them).
  std::unordered_map<std::uint64_t, JobState>& all() { return jobs_; }
  const std::unordered_map<std::uint64_t, JobState>& all() const { return jobs_; }

 private:
  std::unordered_map<std::uint64_t, JobState> jobs_;
  /// Keys viewed in their jobs' own `key` (the nodes of jobs_ stay put): no copy per job.
  std::unordered_map<std::string_view, std::uint64_t, GeneKeyHash> active_by_key_;
  std::deque<std::uint64_t> queue_;
  std::vector<std::uint64_t> finished_;  ///< finished since the loop's last turn
  std::deque<std::uint64_t> recently_finished_;
  std::unordered_set<std::uint64_t> recently_finished_set_;
  std::uint64_t next_id_{1};
};

}  // namespace gripfarm
