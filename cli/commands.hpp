#pragma once
// Subcommand registration for the `gripfarm` executable. Each sets `exit_code` when it runs.

#include <CLI/CLI.hpp>

namespace gripfarm::cli {

/// `gripfarm eval`: one evaluation printed as JSON.
void register_eval_command(CLI::App& app, int& exit_code);
/// `gripfarm worker`, `gripfarm coordinator` and `gripfarm run`: the evaluation farm.
void register_farm_commands(CLI::App& app, int& exit_code);
/// `gripfarm status RUN_DIR_OR_ENDPOINT`: connected workers and the run's progress.
void register_status_command(CLI::App& app, int& exit_code);
/// `gripfarm report RUN_DIR`: the run report and build sheet.
void register_report_command(CLI::App& app, int& exit_code);

}  // namespace gripfarm::cli
