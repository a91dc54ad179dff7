#pragma once
// The run record of one run directory (docs/journal.md): it opens the directory fresh or resumes
// it (checkpoint, then the journal after it), holds the lock, the journal, the history and the
// run's figures across sessions, writes checkpoints and result.json. No socket: the broker
// never touches the directory except through the journal lines the coordinator appends here.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/robust_objective.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/run/checkpoint.hpp"
#include "coordinator/run/job_table.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/result_cache.hpp"
#include "coordinator/run/run_figures.hpp"
#include "coordinator/run/run_lock.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm {

struct LedgerOptions {
  std::string run_dir;
  bool resume{false};  ///< continue the run in run_dir
  bool repair{false};  ///< resume past damaged journal lines or a damaged checkpoint
  double checkpoint_s{30.0};  ///< seconds between checkpoints; 0: none
};

class RunLedger {
 public:
  using Log = std::function<void(const std::string&)>;
  using OptimizerFactory = std::function<std::unique_ptr<Optimizer>()>;

  RunLedger(const Scenario& scenario, LedgerOptions options, Log log);
  ~RunLedger();
  RunLedger(const RunLedger&) = delete;
  RunLedger& operator=(const RunLedger&) = delete;

  /// One coordinator per run directory, before anything in it is read or written: an existing
  /// directory is locked at once, a new one by lock() once it may be created.
  void lock_if_it_exists();
  void lock();

  struct Opened {
    bool restored{false};  ///< a checkpoint was restored (the optimiser may wait for answers)
    bool repaired{false};  ///< damage was skipped (a checkpoint past it is due at once)
    std::uint64_t next_job_id{1};
  };
  /// Fresh: prepares the directory and snapshots the scenario. Resume: restores the checkpoint
  /// into `optimizer` and `cache` (with --repair a damaged one is ignored and `optimizer`
  /// replaced by a fresh one) and replays the journal after it into `cache`.
  Opened open(std::unique_ptr<Optimizer>& optimizer, ResultCache& cache,
              const OptimizerFactory& fresh_optimizer);
  /// result.json, if it is this run's (a resume of a finished run then leaves everything as it
  /// was: call leave_untouched()).
  std::optional<nlohmann::json> finished_result() const;
  void leave_untouched();
  /// This session's start line (synced), the history writer.
  void start_session();

  const std::string& run_id() const { return run_id_; }
  const std::string& scenario_hash() const { return hash_; }
  const RunPaths& paths() const { return paths_; }
  Journal& journal() { return *journal_; }
  RunFigures& figures() { return figures_; }
  const RunFigures& figures() const { return figures_; }
  /// Crash attempts of designs replayed without a final result (the crash limit survives).
  const std::unordered_map<GeneKey, int, GeneKeyHash>& replayed_crashes() const {
    return replay_crashes_;
  }
  /// Seconds since this session's start line (0 before it).
  double session_s() const;
  /// This session and the earlier ones.
  double wall_time_s() const { return earlier_sessions_s_ + session_s(); }

  /// At the top of the loop, where every received result has been told: a checkpoint once a
  /// generation ended and checkpoint_s passed or kCheckpointJournalBytes were journaled since.
  void maybe_checkpoint(const Optimizer& optimizer, const JobTable& jobs, const ResultCache& cache);
  void write_checkpoint(const Optimizer& optimizer, const JobTable& jobs, const ResultCache& cache);
  /// Whether the run's end writes a checkpoint. A stopped run: if anything was told since the
  /// last one (the resume that follows starts from it). A finished run: only if over
  /// kFinalCheckpointJournalBytes were journaled since the last one as well; below that a resume
  /// of the finished run replays the tail (about 0.2 s) rather than every short run paying for
  /// a checkpoint of its whole result cache at its end.
  bool checkpoint_due_at_end(bool finished) const;
  /// The checkpoint interval counts from now (the loop's start).
  void restart_checkpoint_clock() { last_checkpoint_ = Clock::now(); }

  /// Appends the history lines of generations the optimiser completed since the last call,
  /// after syncing the journal (durable at least once per generation); `on_generation` is
  /// called for each with its number of generations done.
  void write_new_generations(const Optimizer& optimizer, double elapsed_s,
                             const std::function<void(std::size_t)>& on_generation);

  /// A caught liar's results withdrawn (docs/security.md, "Re-evaluation"): journals the
  /// withdrawal line; replay_without_withdrawn() then undoes them.
  void withdraw(JournalWithdrawal withdrawal);
  /// Rebuilds the run as a resume would, with every withdrawn result left out: `cache` re-read
  /// from the whole journal, `optimizer` replaced by a fresh one (seeded the same: asked again,
  /// the cache answers it until it reaches a design whose result was withdrawn), the counters
  /// and history recounted from the replay. The caller has abandoned every open job.
  void replay_without_withdrawn(std::unique_ptr<Optimizer>& optimizer, ResultCache& cache,
                                const OptimizerFactory& fresh_optimizer);
  /// Every withdrawal of the run, in journal order (result.json's `withdrawals`).
  const std::vector<JournalWithdrawal>& withdrawals() const { return withdrawals_; }

  /// result.json's document; `best` is the best design's cached result (nullptr if evicted),
  /// `cases` its variants' outcomes with a robust objective.
  nlohmann::json result_document(const Optimizer& optimizer, const CachedResult* best,
                                 const std::optional<std::vector<VariantOutcome>>& cases) const;

 private:
  /// Fills `state` from the checkpoint file (its jobs and crash attempts moved into `replay`).
  bool restore_checkpoint(Optimizer& optimizer, ResultCache& cache, CheckpointState& state,
                          JournalReplay& replay, JournalReadOptions& read_options);
  void add_earlier_sessions(const JournalReplay& replay, bool restored,
                            const CheckpointState& checkpointed);
  bool best_lifts(const CachedResult* hit, double fitness) const;

  /// Journal bytes after which a checkpoint is due whatever checkpoint_s says: bounds what a
  /// resume replays (about 1.5 s of replay on the development VM).
  static constexpr std::uint64_t kCheckpointJournalBytes = 32ULL << 20;
  /// Journal bytes since the last checkpoint below which a finished run writes none at its end.
  static constexpr std::uint64_t kFinalCheckpointJournalBytes = 4ULL << 20;

  const Scenario& scenario_;
  LedgerOptions options_;
  Log log_;
  RunPaths paths_;
  std::string hash_;
  std::string run_id_;
  std::string snapshot_crc_;
  std::uint64_t valid_journal_bytes_{0};
  /// Held from before the run dir is touched until the ledger goes (declared first, destroyed
  /// last: the journal is closed and synced before another coordinator may take over).
  std::unique_ptr<RunDirLock> lock_;
  std::unique_ptr<Journal> journal_;
  std::unique_ptr<HistoryWriter> history_;
  RunFigures figures_;
  std::unordered_map<GeneKey, int, GeneKeyHash> replay_crashes_;
  double earlier_sessions_s_{0};
  Clock::time_point session_start_{Clock::now()};  ///< when this session's start line was written
  double session_start_t_{-1};
  std::size_t checkpointed_generations_{0};
  long long checkpointed_told_{-1};
  std::uint64_t checkpointed_offset_{0};
  Clock::time_point last_checkpoint_{Clock::now()};
  std::size_t generations_written_{0};
  std::vector<JournalWithdrawal> withdrawals_;
  std::unordered_set<std::uint64_t> withdrawn_;  ///< their jobs: results a replay leaves out
};

/// A fresh random run id (16 hex digits).
std::string random_run_id();

}  // namespace gripfarm
