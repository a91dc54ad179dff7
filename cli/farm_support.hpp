#pragma once
// Shared by the farm subcommands (worker, coordinator, run): stop-on-signal handling and the
// scenario a coordinator or a resumed run works on.

#include <atomic>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/scenario.hpp"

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

void register_worker_command(CLI::App& app, int& exit_code);
void register_coordinator_command(CLI::App& app, int& exit_code);
void register_run_command(CLI::App& app, int& exit_code);

}  // namespace gripfarm::cli
