#pragma once
// What `gripfarm report` reads of a run directory, finished or still being written: the
// snapshot, history.jsonl, the journal (through the resume's own reader, torn and damaged lines
// skipped), result.json and robustness.json when they exist. Reads only; never changes the run.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.hpp"

namespace gripfarm::report {

/// One row of history.jsonl.
struct HistoryRow {
  int generation{0};
  double best{0}, mean{0}, worst{0}, best_so_far{0};
  long long evaluations{0};
  long long simulated{-1};  ///< -1: not recorded
  double elapsed_s{0};
};

/// One job of the journal: its first dispatch and its final result (if any yet).
struct JobRecord {
  std::uint64_t id{0};
  std::string worker;
  std::vector<double> genes;
  int generation{-1};  ///< from the history's simulated counts; -1 when not known yet
  bool has_result{false};
  double fitness{0};
  double wall_time_s{0};
  std::string reason;       ///< "" for an ok result
  std::optional<double> t;  ///< the result line's time stamp "t" (s), when the journal has one
  std::string result_worker;
};

/// One result entry in journal order (non-final crash retries included), for the timeline.
struct ResultEvent {
  std::string worker;
  double wall_time_s{0};
  std::string kind;  ///< "ok" | "penalty" | "timeout" | "crashed" (crashed: also retries)
  std::optional<double> t;
};

struct RunData {
  std::string dir;
  Scenario scenario;
  std::string scenario_note;  ///< a problem with the snapshot's checksum, "" when none
  nlohmann::json result;      ///< result.json, or null while the run goes on
  nlohmann::json robustness;  ///< robustness.json, or null
  nlohmann::json held_out;    ///< held-out.json (`gripfarm robustness --variants`), or null
  std::vector<HistoryRow> history;
  std::vector<JobRecord> jobs;  ///< in first-dispatch order
  std::vector<ResultEvent> events;
  long long skipped_lines{0};  ///< torn or damaged lines of journal and history, skipped
  long long retries{0};        ///< non-final (crash) results
  std::string run_id;
  std::uint64_t seed{0};
  /// The best final result so far (result.json's when the run finished).
  std::optional<std::vector<double>> best_genes;
  double best_fitness{0};
  std::string best_reason;  ///< its reason code, "" when not penalised
};

/// Reads `dir`. Throws std::invalid_argument when it is no run directory (no scenario.json or
/// an unreadable one), naming the file.
RunData load_run(const std::string& dir);

/// ISO 8601 UTC ("2026-12-15T00:13:40.5Z") or a number, as seconds; nullopt otherwise.
std::optional<double> time_stamp_seconds(const nlohmann::json& value);

}  // namespace gripfarm::report
