#pragma once
// Shared by the farm subcommands (worker, coordinator, run): stop-on-signal handling and the
// scenario a coordinator or a resumed run works on.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include "common/scenario.hpp"
#include "coordinator/coordinator.hpp"

namespace gripfarm {
class Coordinator;
}

namespace gripfarm::cli {

/// Smallest --max-message-bytes accepted: every fixed-size message and a result with typical
/// simulation diagnostics fit (a scenario may need more: checked at start-up).
inline constexpr std::size_t kMinMessageBytes = 4096;

/// Set by SIGINT/SIGTERM once install_stop_handlers() ran.
extern std::atomic<bool> g_stop_requested;
/// The signal that set g_stop_requested (0 if none).
extern std::atomic<int> g_stop_signal;

/// SIGINT and SIGTERM request a stop (interrupting blocking polls); SIGPIPE is ignored.
void install_stop_handlers();

/// Exit status after a stop by signal: 128 + signal number, as shells report it.
int stopped_exit_code();
/// Exit status of `coordinator` and `run` stopped by the give-up rule (no usable worker: every
/// one that called was refused or banned; docs/farm.md). The run dir is resumable.
inline constexpr int kNoUsableWorkerExit = 4;

/// The scenario of a run: from `scenario_path` with `overrides` for a fresh run; for a resume the
/// run dir's snapshot, which must match `scenario_path` + overrides if those are given.
/// Throws ConfigError / std::runtime_error with a message.
Scenario scenario_for_run(const std::string& scenario_path,
                          const std::vector<std::string>& overrides, const std::string& run_dir,
                          bool resume);

/// `--endpoint-file FILE`: where the coordinator writes the endpoint it bound (port resolved).
void add_endpoint_file_option(CLI::App* cmd, std::string& path);
/// Writes `coordinator`'s endpoint and a newline to `path` atomically once it listens; nothing
/// when `path` is empty or the run had already finished. Throws std::runtime_error naming it.
void write_endpoint_file(const std::string& path, const Coordinator& coordinator);
/// The progress options of `run` and `coordinator` (docs/farm.md, "Progress output").
struct ProgressArgs {
  bool quiet{false};  ///< --quiet: no progress; errors, warnings, events and the final path
  bool json_progress{false};  ///< --json-progress: one JSON object per generation on stdout
};
/// Adds --quiet and --json-progress to `cmd`.
void add_progress_options(CLI::App* cmd, ProgressArgs& args);
/// --workers (local worker processes) and --slots (per worker) of `run` and `robustness`.
void add_local_worker_options(CLI::App* cmd, int& workers, int& slots);
/// Sets up console() for these options (a live line when stderr is a terminal); returns whether
/// the coordinator reports progress.
bool configure_console(const ProgressArgs& args);
/// After a finished run: under --quiet the result path on stdout, under --json-progress a last
/// object {"event": "done", "result": path, "stop_reason", "best_fitness"} on stdout.
void report_finished(const ProgressArgs& args, const std::string& run_dir,
                     const nlohmann::json& result);

/// The local side of `gripfarm run` (and `gripfarm robustness`): worker processes on this
/// machine, restarted when they die.
struct LocalFarm {
  int workers{1};  ///< local worker processes (0: remote workers only)
  int slots{1};    ///< evaluation slots per worker
  int heartbeat_ms{1000};
  int max_worker_restarts{16};
  std::string resume_hint;  ///< the command that continues the run, for the exhausted message
  std::string endpoint_file;  ///< --endpoint-file: the bound endpoint is written there
  std::string key_file;  ///< --key: the run's key pair, which its local workers use too
  std::function<void()> on_tick;  ///< called from the coordinator's loop, e.g. to refresh a report
};
struct LocalRun {
  RunOutcome outcome;
  int exit_code{0};  ///< 0 finished, 3 every local worker died (budget spent), 128 + signal
};
/// Runs `optimizer` on `scenario` with an in-process coordinator and `farm.workers` local
/// workers (forked first: call it before this process starts any thread); stops them all at
/// the end or on SIGINT/SIGTERM. Throws what the Coordinator constructor throws.
LocalRun run_with_local_workers(Scenario scenario, const CoordinatorOptions& options,
                                std::unique_ptr<Optimizer> optimizer, const LocalFarm& farm);

void register_worker_command(CLI::App& app, int& exit_code);
void register_coordinator_command(CLI::App& app, int& exit_code);
void register_run_command(CLI::App& app, int& exit_code);
void register_robustness_command(CLI::App& app, int& exit_code);

}  // namespace gripfarm::cli
