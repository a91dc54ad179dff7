#pragma once
// The run journal (run-dir/journal.jsonl), format 5 (docs/journal.md): one JSON object per line,
// append-only, each line ending in its own CRC-32C (`,"crc":"xxxxxxxx"}`) over the run id and
// the line, so a line copied from another run's journal is refused like a damaged one. A dispatch
// line lists the jobs sent to one worker (a job's genes appear once, in its first dispatch, in
// Z85); a result line lists results by job id, in the order they arrived, with the workers that
// computed them. The coordinator hands the journal each message's jobs and results; the journal
// holds them and writes them with one write() when they are due (flush_if_due(): a second old,
// or 256 KiB) and whenever something outside the process is about to depend on them (a
// generation's history line, a checkpoint, a withdrawal, the run's end: flush() and sync_at()).
// So a SIGKILL loses at most the last second's results, which the resume simulates again
// (generational runs: the same designs, the same fitness); sync_at() makes lines durable as the
// durability policy says (journal_sync.hpp). Reading tolerates a torn last line and cuts it off
// before appending resumes; any other damaged line is refused (JournalError) unless the reader
// is told to repair.

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/eval_result.hpp"
#include "coordinator/run/gene_key.hpp"
#include "coordinator/run/journal_sync.hpp"
#include "coordinator/run/result_cache.hpp"

namespace gripfarm {

/// 5: genes in Z85, each result line holding the results of several messages (with their
/// workers). 4 (genes as decimals, a line per message) and 3 (results with their diagnostics)
/// are still read: a run they began resumes, and its new sessions write format 5. 2 (checksums
/// of the line alone) and 1 (none) are refused.
inline constexpr int kJournalFormat = 5;
/// The oldest format read.
inline constexpr int kJournalFormatRead = 3;

/// A damaged or unreadable journal, checkpoint or snapshot: the CLI refuses to continue (exit 2).
class JournalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One job as a journal line names it, for readers besides the resume (the run report).
struct JournalJobSeen {
  const nlohmann::json& line;  ///< the whole parsed line (optional fields such as "t")
  const std::string& worker;   ///< the line's "worker"
  std::uint64_t job_id{0};
  const std::vector<double>* genes{nullptr};  ///< dispatch: the genes sent for the first time
  /// result: the entry (wire object or array), whether final, what the coordinator keeps of it
  const nlohmann::json* entry{nullptr};
  bool final{true};
  CachedResult result;
  double wall_time_s{0};
};

/// A caught liar's results taken back (docs/security.md, "Re-evaluation"): who it was (its CURVE
/// key, or without keys its connection), why, when, and the jobs whose results no longer count.
struct JournalWithdrawal {
  std::string worker;      ///< host:pid it announced
  std::string key;         ///< its CURVE key ("" without)
  std::string connection;  ///< its ROUTER routing id, hex
  std::string reason;      ///< the rule it broke
  double t{-1};            ///< unix seconds
  std::vector<std::uint64_t> job_ids;
};

struct JournalReadOptions {
  std::uint64_t offset{0};  ///< start here: a checkpoint covers the lines before
  /// The run id every line's checksum is bound to: the checkpoint's (required with an offset);
  /// "" to take it from the journal's first start line.
  std::string run_id;
  bool repair{
      false};  ///< skip damaged lines (their designs get simulated again) instead of refusing
  bool quiet{false};  ///< no messages on stderr for a torn or (under repair) skipped line
  /// Called for each first dispatch of a job and each result entry of a line read whole.
  std::function<void(const JournalJobSeen&)> observe;
  /// Jobs whose results are left out (withdrawn from a caught liar): their designs have no result.
  std::unordered_set<std::uint64_t> withdrawn;
};

/// What reading a journal adds to a resume.
struct JournalReplay {
  std::string run_id;        ///< of the first start line read ("" if none)
  std::string scenario_crc;  ///< CRC-32C of scenario.json recorded by the first start line read
  /// Crash attempts of designs without a final result (in: those known at the offset).
  std::unordered_map<GeneKey, int, GeneKeyHash> crash_attempts;
  /// Jobs dispatched without a final result yet: id -> design (in: those open at the offset).
  std::unordered_map<std::uint64_t, GeneKey> open_jobs;
  std::uint64_t max_job_id{0};
  long long dispatch_lines{0};
  long long result_lines{0};
  long long results{0};         ///< final results that entered the cache (designs not in it yet)
  long long repaired_lines{0};  ///< damaged lines skipped under repair
  /// Final results computed by workers (every final result but "lost"), as result.json's
  /// `simulated` counts them.
  long long simulated{0};
  /// One per coordinator session met, from the line times `t` (unix seconds; -1 when unknown):
  /// the first one has start_t -1 when it began before the offset (the checkpoint's session).
  struct Session {
    double start_t{-1};
    double last_t{-1};
  };
  std::vector<Session> sessions;
  bool torn_last_line{false};
  std::uint64_t valid_bytes{0};  ///< length up to the last complete line
  /// Withdrawal lines read, in journal order (their jobs' results are left out only if they were
  /// in options.withdrawn: a reader meeting new ones reads again with them).
  std::vector<JournalWithdrawal> withdrawals;
};

/// Reads `path` from options.offset, entering final results into `cache` in journal order.
/// A missing file reads as empty. Throws JournalError for a damaged line (naming file and
/// line) unless options.repair, for a journal of another format, or when the file is shorter
/// than the offset.
void read_journal(const std::string& path, const JournalReadOptions& options, ResultCache& cache,
                  JournalReplay& replay);

/// The withdrawal lines among the journal's first `end_offset` bytes (those a checkpoint covers),
/// checked against `run_id`; other lines are not parsed. Throws JournalError for a damaged one.
std::vector<JournalWithdrawal> read_withdrawals(const std::string& path, const std::string& run_id,
                                                std::uint64_t end_offset);

/// What the journal's first (start) line records.
struct JournalHead {
  std::string run_id;        ///< "" for an empty journal
  std::string scenario_crc;  ///< CRC-32C of scenario.json at the run's start
};
/// Reads and checks the journal's first line; empty fields when there is none (empty journal).
/// Throws JournalError when that line is damaged, no start line, or of another format.
JournalHead journal_head(const std::string& path);

class Journal {
 public:
  /// Opens for appending, first cutting the file to `valid_bytes` (drops a torn last line);
  /// held entries are sealed for `run_id`. Throws std::system_error.
  Journal(const std::string& path, std::uint64_t valid_bytes, std::string run_id);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Appends complete lines (each ending in '\n') to the buffer the next flush() writes.
  void append(std::string_view lines);

  struct Dispatch {
    std::uint64_t job_id{0};
    std::span<const double> genes;
    int attempt{1};
    bool with_genes{true};  ///< the job's first dispatch line: its genes are written (once)
  };
  /// The jobs one message sends to `worker`, held until the next flush() writes every held job
  /// of that worker as one dispatch line.
  void add_dispatches(const std::string& worker, const std::vector<Dispatch>& jobs);

  struct Result {
    std::uint64_t job_id{0};
    bool final{true};
    const EvalResult* result{nullptr};
  };
  /// The results one message brought from `worker`, held until the next flush() writes every
  /// held result, in arrival order, as one result line.
  void add_results(const std::string& worker, const std::vector<Result>& results);

  /// How long held lines may wait by default (`--journal-hold-s`), and how many bytes of them
  /// at most: what a SIGKILL can cost.
  static constexpr double kDefaultHoldS = 1.0;
  static constexpr std::size_t kMaxHoldBytes = 256 * 1024;
  void set_max_hold_s(double seconds) { max_hold_ = std::chrono::duration<double>(seconds); }
  /// flush() once what is held is due (held for the maximum hold, or kMaxHoldBytes); the loop
  /// calls it every turn.
  void flush_if_due();
  /// Writes what is held and appended with one write() (group commit): from here a SIGKILL
  /// loses none of it. Throws std::system_error.
  void flush();
  /// flush(), then fdatasync (unless nothing was written since the last one): everything
  /// appended so far survives a power cut.
  void sync();
  /// flush(), then sync() if the durability policy syncs at `point`.
  void sync_at(SyncPoint point);
  void set_policy(JournalSync policy) { policy_ = policy; }
  JournalSync policy() const { return policy_; }
  /// Bytes appended, held and buffered ones included (near enough for those: a checkpoint
  /// takes it after sync(), when nothing is held).
  std::uint64_t size() const { return size_ + pending_.size() + held_bytes_; }

  static std::string start_line(const std::string& run_id, const std::string& scenario_hash,
                                const std::string& scenario_crc, std::uint64_t seed, bool resumed);

  // The line builders take the run id: it seeds every line's checksum (format 3).

  /// One dispatch line: `jobs` sent to `worker`.
  static std::string dispatch_line(const std::string& run_id, const std::string& worker,
                                   const std::vector<Dispatch>& jobs);
  /// One result line: `results` from `worker`.
  static std::string result_line(const std::string& run_id, const std::string& worker,
                                 const std::vector<Result>& results);

  /// A result refused by the plausibility rule (docs/security.md): who sent it, for which job,
  /// and why. Replay reads and ignores it (the job stays open and is simulated again).
  static std::string implausible_line(const std::string& run_id, const std::string& worker,
                                      const std::string& worker_key,
                                      std::uint64_t job_id, double fitness,
                                      const std::string& problem);

  /// A caught liar's results withdrawn (docs/journal.md): replay leaves its jobs' results out.
  static std::string withdrawal_line(const std::string& run_id, const JournalWithdrawal& w);

  /// `body` (a JSON object without its closing brace) with its checksum field (CRC-32C over
  /// `run_id` then `body`) and "}\n".
  static std::string seal(const std::string& run_id, std::string body);

  /// The wall-clock time a line records (`t`): unix seconds, to the millisecond.
  static double now_t();

 private:
  /// Starts holding (the age flush_if_due() measures), if nothing was held.
  void hold();
  /// The held entries as lines, appended to `out`; nothing is held afterwards.
  void take_held(std::string& out);

  int fd_{-1};
  std::string path_;
  std::string run_id_;  ///< seals the held lines
  std::uint64_t size_{0};  ///< bytes written to the file
  std::uint64_t synced_size_{0};  ///< bytes written when fdatasync last succeeded
  std::string pending_;    ///< appended lines, not written yet

  // Held entries, as text, per worker in the order the workers first appear.
  struct HeldDispatches {
    std::string worker, jobs, again;
  };
  std::vector<HeldDispatches> held_dispatches_;
  std::unordered_map<std::string, std::size_t> held_dispatch_index_;
  std::vector<std::string> held_result_workers_;
  std::unordered_map<std::string, std::size_t> held_result_index_;
  std::string held_results_;  ///< runs `[worker index,[entry,...]`, the last one still open
  std::size_t last_result_worker_{0};
  std::size_t held_bytes_{0};
  bool holding_{false};
  std::chrono::steady_clock::time_point held_since_;
  std::chrono::duration<double> max_hold_{kDefaultHoldS};
  JournalSync policy_{JournalSync::kGeneration};
};

}  // namespace gripfarm
