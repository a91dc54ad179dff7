#pragma once
// What a run shows while it runs: the progress output (coordinator/progress.hpp) and the status
// document (status.json once a second, and the answer to `gripfarm status`). Reads the run
// record and the worker pool; changes neither.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "common/scenario.hpp"
#include "coordinator/broker/worker_pool.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/progress.hpp"
#include "coordinator/run/run_ledger.hpp"

namespace gripfarm {

class RunView {
 public:
  /// `progress`: whether the progress output is on; `budget`: what it counts against (nullopt:
  /// the scenario's ga budget).
  RunView(const Scenario& scenario, bool progress, std::optional<ProgressBudget> budget,
          const std::unique_ptr<Optimizer>& optimizer, const RunLedger& ledger,
          const WorkerPool& pool);

  /// The loop starts: rates and elapsed times count from now.
  void start();
  double elapsed_s() const;
  void set_endpoint(std::string endpoint) { endpoint_ = std::move(endpoint); }

  /// The live line, when it is due.
  void tick() const;
  /// The line (or JSON) of a generation just written to the history.
  void generation(std::size_t generations_done) const;

  /// The status document; `state` "running", "finished" or "stopped".
  nlohmann::json status(const std::string& state) const;
  /// Rewrites RUN_DIR/status.json (at most once a second unless `now_anyway`); a failure is
  /// logged once and does not stop the run.
  void write_status(const std::string& state, bool now_anyway);

 private:
  ProgressState progress_state(std::size_t generations_done) const;

  const Scenario& scenario_;
  bool progress_;
  std::optional<ProgressBudget> budget_;
  const std::unique_ptr<Optimizer>& optimizer_;
  const RunLedger& ledger_;
  const WorkerPool& pool_;
  std::string endpoint_;
  Clock::time_point start_{Clock::now()};
  double started_unix_{unix_seconds_now()};
  long long told_at_start_{0};   ///< told when the loop began (a resume's replay excluded)
  int generations_at_start_{0};  ///< generations restored when the loop began
  Clock::time_point last_status_{};
  bool status_failed_{false};
};

}  // namespace gripfarm
