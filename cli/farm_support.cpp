// Signal handling and run-scenario selection shared by the farm subcommands, and their registration.

#include "cli/farm_support.hpp"

#include <csignal>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/security_options.hpp"
#include "coordinator/progress.hpp"
#include "coordinator/run/run_record.hpp"

namespace gripfarm::cli {

std::atomic<bool> g_stop_requested{false};
std::atomic<int> g_stop_signal{0};

namespace {
void on_stop_signal(int signal) {
  g_stop_signal = signal;
  g_stop_requested = true;
}
}  // namespace

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: a blocking poll returns and the loop sees the flag
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // SIGHUP (a closed terminal, `kill -HUP`, `systemctl kill -s HUP`) stops like SIGTERM: with a
  // checkpoint and status "stopped", exit 129, instead of dying mid-run.
  sigaction(SIGHUP, &action, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

int stopped_exit_code() { return 128 + (g_stop_signal == 0 ? SIGTERM : g_stop_signal.load()); }

void add_progress_options(CLI::App* cmd, ProgressArgs& args) {
  cmd->add_flag("--quiet", args.quiet,
                "No progress: only errors, warnings, the farm's events and the result path");
  cmd->add_flag("--json-progress", args.json_progress,
                "One JSON object per generation on stdout (log lines stay on stderr)");
}

void add_local_worker_options(CLI::App* cmd, int& workers, int& slots) {
  cmd->add_option("--workers", workers, "Local worker processes (default: number of cores)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  cmd->add_option("--slots", slots, "Evaluation slots per worker")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
}

bool configure_console(const ProgressArgs& args) {
  ConsoleSink& sink = console();
  sink.set_quiet(args.quiet);
  if (args.json_progress) {
    sink.set_mode(ProgressMode::kJson);
  } else if (args.quiet) {
    sink.set_mode(ProgressMode::kNone);
  } else {
    sink.set_mode(default_progress_mode());
  }
  return sink.mode() != ProgressMode::kNone;
}

void report_finished(const ProgressArgs& args, const std::string& run_dir,
                     const nlohmann::json& result) {
  const std::string path = RunPaths{run_dir}.result();
  if (args.json_progress) {
    console().output(nlohmann::json{{"event", "done"},
                                    {"result", path},
                                    {"stop_reason", result.value("stop_reason", "")},
                                    {"best_fitness", result.value("best_fitness", 0.0)}}
                         .dump());
  } else if (args.quiet) {
    console().output(path);
  }
}

Scenario scenario_for_run(const std::string& scenario_path, const std::vector<std::string>& overrides,
                          const std::string& run_dir, bool resume) {
  if (!resume) {
    if (scenario_path.empty()) throw std::invalid_argument("--scenario is required (unless resuming)");
    return load_scenario(scenario_path, overrides);
  }
  const RunPaths paths{run_dir};
  Scenario snapshot = load_scenario_snapshot(paths);
  if (!scenario_path.empty()) {
    const Scenario given = load_scenario(scenario_path, overrides);
    if (scenario_hash(given) != scenario_hash(snapshot)) {
      throw std::invalid_argument(scenario_path + " (with --set overrides) differs from the run's snapshot " +
                                  paths.scenario() + "; resume without --scenario to continue the run as it was");
    }
  } else if (!overrides.empty()) {
    throw std::invalid_argument("--set needs --scenario; a resumed run continues with its snapshot unchanged");
  }
  return snapshot;
}

}  // namespace gripfarm::cli

namespace gripfarm::cli {

void register_farm_commands(CLI::App& app, int& exit_code) {
  register_worker_command(app, exit_code);
  register_coordinator_command(app, exit_code);
  register_run_command(app, exit_code);
  register_robustness_command(app, exit_code);
  register_keygen_command(app, exit_code);
}

}  // namespace gripfarm::cli
