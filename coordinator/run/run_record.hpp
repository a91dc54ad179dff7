#pragma once
// The human-facing files of a run directory: scenario.json (the snapshot a resume starts from),
// history.jsonl + history.csv (one row per generation) and result.json (written at the end).
// The journal (coordinator/run/journal.hpp) is the machine-facing record.

#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"

namespace gripfarm {

/// Paths inside a run directory.
struct RunPaths {
  std::string dir;
  std::string scenario() const { return dir + "/scenario.json"; }
  std::string journal() const { return dir + "/journal.jsonl"; }
  std::string history_jsonl() const { return dir + "/history.jsonl"; }
  std::string history_csv() const { return dir + "/history.csv"; }
  std::string result() const { return dir + "/result.json"; }
  std::string checkpoint() const { return dir + "/checkpoint.bin"; }
};

/// Creates `dir` (and parents) for a fresh run. Throws std::runtime_error if it already holds a
/// journal with content (resume it or choose another directory) or cannot be created.
void prepare_fresh_run_dir(const RunPaths& paths);
/// Writes `text` to `path` atomically: a temporary file of a unique name beside it, fsync,
/// rename. Safe with several writers of one path. Throws std::runtime_error naming the file and
/// the system's reason, and leaves no temporary file behind.
void write_file_atomically(const std::string& path, const std::string& text);
/// Writes the snapshot atomically; returns its CRC-32C (8 hex digits), which the journal's start
/// line records.
std::string write_scenario_snapshot(const RunPaths& paths, const Scenario& scenario);
/// The CRC-32C of the snapshot file as it is now. Throws std::runtime_error if unreadable.
std::string scenario_snapshot_crc(const RunPaths& paths);
/// Loads the snapshot of an existing run after checking it against the checksum the journal
/// recorded. Throws JournalError for a changed or damaged snapshot, ConfigError /
/// std::runtime_error otherwise.
Scenario load_scenario_snapshot(const RunPaths& paths);

/// Gene names: kGeneNames then the extra genes (pos_ground_mm, ...) for the gripper,
/// x0..x{n-1} for analytic objectives.
std::vector<std::string> gene_names(const Scenario& scenario);

/// Writes history.jsonl and history.csv from scratch, one flushed row per generation.
class HistoryWriter {
 public:
  HistoryWriter(const RunPaths& paths, const Scenario& scenario);
  ~HistoryWriter();
  HistoryWriter(const HistoryWriter&) = delete;
  HistoryWriter& operator=(const HistoryWriter&) = delete;
  /// `timeouts`, `crashes`: evaluations so far with that reason; `elapsed_s`: coordinator wall
  /// time. `simulated`: evaluations actually run by workers so far (cache hits excluded); jsonl
  /// only.
  void write(const GenerationRecord& record, long long timeouts, long long crashes,
             double elapsed_s, long long simulated = -1);

 private:
  std::vector<std::string> names_;
  std::FILE* jsonl_{nullptr};
  std::FILE* csv_{nullptr};
};

/// Writes `result` to result.json atomically.
void write_result(const RunPaths& paths, const nlohmann::json& result);

}  // namespace gripfarm
