#pragma once
// What the coordinator does with workers' answers (docs/farm.md, docs/security.md): only the
// current holder of a job may answer it; an implausible answer bans its worker; --verify-share
// holds chosen answers until another worker's agrees; a crash is retried once elsewhere; a job
// no worker answers in time is scored lost. Journal first, then act: a result the optimiser has
// seen is always on disk.

#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/protocol.hpp"
#include "common/scenario.hpp"
#include "coordinator/broker/bans.hpp"
#include "coordinator/broker/dispatcher.hpp"
#include "coordinator/broker/worker_pool.hpp"
#include "coordinator/run/design_feed.hpp"
#include "coordinator/run/job_table.hpp"
#include "coordinator/run/run_ledger.hpp"

namespace gripfarm {

/// What the intake needs done by the coordinator, which owns the socket.
struct IntakeHooks {
  std::function<void(const std::string& text)> log;
  /// Forgets a worker (its jobs re-queued); `reason` goes to workers.jsonl.
  std::function<void(const std::string& identity, const char* reason, const std::string& detail)>
      remove_worker;
  /// Asks a connection to say hello again.
  std::function<void(const std::string& identity)> ask_hello;
  /// Bans a worker caught with a wrong answer to `job_id`, for the rest of the run.
  std::function<void(const std::string& identity, const std::string& name, const std::string& key,
                     std::uint64_t job_id, double fitness, const std::string& problem)>
      ban_forger;
  /// Withdraws every result a caught liar gave (journal, workers.jsonl, then the run rebuilt
  /// without them once this message is handled).
  std::function<void(JournalWithdrawal withdrawal)> withdraw;
};

class ResultIntake {
 public:
  ResultIntake(const Scenario& scenario, double verify_share, JobTable& jobs, WorkerPool& pool,
               Dispatcher& dispatcher, RunLedger& ledger, DesignFeed& feed, const Bans& bans,
               IntakeHooks hooks);

  void on_results(WorkerState& w, const ResultsMsg& msg);
  void on_reject(WorkerState& w, const RejectMsg& msg);
  /// A job no worker answered in time, max_requeues + 1 times: final, scored like a timeout
  /// (or its one held answer accepted, when only the re-evaluation never came back).
  void lose(JobState& job, const std::string& last_worker);

 private:
  struct Liar {
    JobLease::HeldAnswer answer;
    std::uint64_t job_id{0};
    double agreed_fitness{0};
  };

  /// The job if `w` (this connection, since its last hello) holds it now; otherwise logs why not.
  JobState* job_held_by(const WorkerState& w, std::uint64_t job_id, const char* what);
  /// The plausibility rule of a job's answer; a variant job's against its variant's scenario.
  std::string implausibility_of(const JobState& job, const EvalResult& r) const;
  /// Holds a chosen design's answer until another worker's agrees; a disagreement goes to a
  /// third. True when it took the answer (nothing more is done with it here).
  bool verification_takes(WorkerState& w, JobState& job, const EvalResult& r,
                          std::vector<Liar>& liars);
  void accept_held(JobState& job, std::size_t index);
  /// Logs (once, until a design is verified again) that no connected worker may re-evaluate
  /// `job`: all of them answered it or share a connection, host:pid or key with one that did.
  void log_if_no_verifier(const JobState& job);
  /// Bans the workers caught lying; true when `sender` is one of them.
  bool drop_liars(const std::vector<Liar>& liars, const std::string& sender);
  /// Bans a worker caught lying and withdraws every result it gave this session.
  void ban_and_withdraw(const std::string& identity, const std::string& name,
                        const std::string& key, std::uint64_t job_id, double fitness,
                        const std::string& problem);
  /// Whose answers these are, as bans see it: the CURVE key, else the connection.
  static std::string giver(const std::string& identity, const std::string& key);
  /// A worker's first kProbationAnswers comparable answers are all verified.
  bool on_probation(const WorkerState& w) const;
  /// A final result: the worker's capacity freed, the result told.
  void finish(JobState& job, const EvalResult& result);

  const Scenario& scenario_;
  double verify_share_;
  JobTable& jobs_;
  WorkerPool& pool_;
  Dispatcher& dispatcher_;
  RunLedger& ledger_;
  DesignFeed& feed_;
  const Bans& bans_;
  IntakeHooks hooks_;
  std::uint64_t message_serial_{0};
  bool told_no_verifier_{false};
  /// Jobs whose final result each giver() gave this session (withdrawn if it is caught lying).
  std::unordered_map<std::string, std::vector<std::uint64_t>> results_given_;
  /// Comparable answers each giver() sent (for probation).
  std::unordered_map<std::string, long long> answers_sent_;
};

}  // namespace gripfarm
