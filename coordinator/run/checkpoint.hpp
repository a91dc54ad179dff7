#pragma once
// The checkpoint of a run (run-dir/checkpoint.bin, docs/journal.md): the optimiser's state, the
// result cache in insertion order, the counters and the jobs still open, as of a journal offset.
// A resume restores it and replays only the journal after that offset. Written atomically
// (temporary file, fsync, rename) after the journal is synced up to the offset, and sealed with
// a CRC-32C over the whole file.

#include <cstdint>
#include <string>
#include <unordered_map>

#include "coordinator/run/gene_key.hpp"
#include "coordinator/run/result_cache.hpp"
#include "coordinator/run/run_figures.hpp"

namespace gripfarm {

/// Format 2 added the run's figures across sessions; format 1 checkpoints are read too (those
/// figures then start at 0).
inline constexpr int kCheckpointFormat = 2;

struct CheckpointState {
  std::string run_id;
  std::string scenario_hash;
  std::uint64_t journal_offset{0};  ///< the journal bytes this state includes
  std::uint64_t next_job_id{1};
  /// The run's figures; `simulated_before` is every final result computed by workers so far
  /// (`simulated` is 0: the sessions after the checkpoint count their own).
  RunFigures figures;
  std::string optimizer_state;  ///< Optimizer::checkpoint() text
  /// The run's time across sessions (docs/journal.md, "Figures across resumes"): the wall time of
  /// the sessions before the checkpoint's own, and that session's start (unix seconds, its
  /// journal start line's `t`) and time so far.
  double earlier_sessions_s{0}, session_start_t{-1}, session_s{0};
  /// Jobs dispatched at the offset without a final result: their results may follow in the journal.
  std::unordered_map<std::uint64_t, GeneKey> open_jobs;
  /// Crash attempts of designs without a final result (the crash limit survives a resume).
  std::unordered_map<GeneKey, int, GeneKeyHash> crash_attempts;
};

/// Writes `path` atomically. Throws std::runtime_error naming the file and the system's reason.
void write_checkpoint(const std::string& path, const CheckpointState& state,
                      const ResultCache& cache);

/// False when `path` does not exist. Throws JournalError (coordinator/run/journal.hpp) for a damaged
/// or foreign file, naming it.
bool read_checkpoint(const std::string& path, CheckpointState& state, ResultCache& cache);

}  // namespace gripfarm
