#pragma once
// The run journal (run-dir/journal.jsonl), format 4 (docs/journal.md): one JSON object per line,
// append-only, each line ending in its own CRC-32C (`,"crc":"xxxxxxxx"}`) over the run id and
// the line, so a line copied from another run's journal is refused like a damaged one. A dispatch line lists
// the jobs one message sent (a job's genes appear once, in its first dispatch); a result line
// lists the results one message brought, by job id. Lines are appended to a buffer that the
// coordinator's loop writes with one write() per turn (flush()), before it sends the jobs the
// lines name and before anything outside the process depends on them, so a SIGKILL loses only
// what the coordinator had not acted on yet; sync_at() makes them durable as the durability
// policy says (journal_sync.hpp). Reading tolerates a torn last line and cuts it off before
// appending resumes; any other damaged line is refused (JournalError) unless the reader is
// told to repair.

#include <cstdint>
#include <functional>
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

/// 4: a result entry holds what the cache keeps, never the diagnostics. 3 (checksums bound to
/// the run id, results with their diagnostics) is still read: a run it began resumes, and its
/// new sessions write format 4. 2 (checksums of the line alone) and 1 (none) are refused.
inline constexpr int kJournalFormat = 4;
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
  /// Opens for appending, first cutting the file to `valid_bytes` (drops a torn last line).
  /// Throws std::system_error.
  Journal(const std::string& path, std::uint64_t valid_bytes);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Appends complete lines (each ending in '\n') to the buffer the next flush() writes.
  void append(std::string_view lines);
  /// Writes the buffer with one write() (group commit): from here a SIGKILL loses none of it.
  /// Throws std::system_error.
  void flush();
  /// flush(), then fdatasync: everything appended so far survives a power cut.
  void sync();
  /// flush(), then sync() if the durability policy syncs at `point`.
  void sync_at(SyncPoint point);
  void set_policy(JournalSync policy) { policy_ = policy; }
  JournalSync policy() const { return policy_; }
  /// Bytes appended, buffered ones included (a checkpoint takes it after sync()).
  std::uint64_t size() const { return size_ + pending_.size(); }

  static std::string start_line(const std::string& run_id, const std::string& scenario_hash,
                                const std::string& scenario_crc, std::uint64_t seed, bool resumed);

  // The line builders take the run id: it seeds every line's checksum (format 3).

  struct Dispatch {
    std::uint64_t job_id{0};
    std::string_view genes_json;
    int attempt{1};
    bool with_genes{true};  ///< the job's first dispatch line: its genes are written (once)
  };
  static std::string dispatch_line(const std::string& run_id, const std::string& worker,
                                   const std::vector<Dispatch>& jobs);

  struct Result {
    std::uint64_t job_id{0};
    bool final{true};
    const EvalResult* result{nullptr};
  };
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
  int fd_{-1};
  std::string path_;
  std::uint64_t size_{0};  ///< bytes written to the file
  std::string pending_;    ///< appended, not written yet
  JournalSync policy_{JournalSync::kGeneration};
};

}  // namespace gripfarm
