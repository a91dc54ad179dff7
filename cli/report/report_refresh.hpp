#pragma once
// `gripfarm run --report-every N`: rewrites the run's report every N generations while the run
// goes on, and once at the end.

#include <chrono>
#include <string>

namespace gripfarm::report {

class ReportRefresher {
 public:
  /// `every` generations (>= 1); 0 disables.
  ReportRefresher(std::string run_dir, int every) : run_dir_(std::move(run_dir)), every_(every) {}
  /// Cheap unless due: looks at history.jsonl at most 4 times a second and writes the report
  /// once `every` more generations have ended since the last one. Never throws: a report that
  /// cannot be written is logged and the run goes on.
  void tick();
  /// Writes the report now (the end of the run), if enabled.
  void finish();

 private:
  void write();
  std::string run_dir_;
  int every_;
  long long reported_generations_{0};
  std::chrono::steady_clock::time_point next_look_{};
};

}  // namespace gripfarm::report
