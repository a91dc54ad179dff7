#pragma once
// The run journal (run-dir/journal.jsonl): one JSON object per line, append-only, recording every
// job dispatched and every result accepted. Each group of lines reaches the kernel before the
// coordinator acts on it, so a SIGKILL loses nothing; sync() makes it durable (once per
// generation). Reading tolerates a torn last line and cuts it off before appending resumes.

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/eval_result.hpp"
#include "coordinator/gene_key.hpp"

namespace gripfarm {

/// What a journal holds for resuming: the final result per genes, crash attempts of unfinished
/// genes, and the ids used so far.
struct JournalReplay {
  std::string run_id;
  std::unordered_map<GeneKey, EvalResult, GeneKeyHash> results;
  std::unordered_map<GeneKey, int, GeneKeyHash> crash_attempts;
  std::uint64_t max_job_id{0};
  long long dispatches{0};
  long long result_lines{0};
  long long skipped_lines{0};      ///< unreadable lines (a torn last line counts here too)
  std::uint64_t valid_bytes{0};    ///< length up to the last complete line
};

/// Reads a journal; a missing file gives an empty replay. Throws std::runtime_error when the
/// file exists but cannot be read.
JournalReplay read_journal(const std::string& path);

class Journal {
 public:
  /// Opens for appending, first cutting the file to `valid_bytes` (drops a torn last line).
  /// Throws std::system_error.
  Journal(const std::string& path, std::uint64_t valid_bytes);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  /// Appends complete lines (each ending in '\n') with one write.
  void append(const std::string& lines);
  /// fdatasync: everything appended so far survives a power cut.
  void sync();

  static std::string start_line(const std::string& run_id, const std::string& scenario_hash,
                                std::uint64_t seed, bool resumed);
  static std::string dispatch_line(std::uint64_t job_id, const std::string& genes_json,
                                   const std::string& worker, int attempt);
  static std::string result_line(std::uint64_t job_id, const std::string& genes_json,
                                 const std::string& worker, bool final, const EvalResult& result);

 private:
  int fd_{-1};
  std::string path_;
};

}  // namespace gripfarm
