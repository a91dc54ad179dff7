// `gripfarm coordinator --scenario FILE --bind ENDPOINT --run-dir DIR [--set k=v ...] [--resume]`:
// runs the optimiser and serves its jobs to whichever workers connect.

#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "cli/farm_support.hpp"
#include "cli/security_options.hpp"
#include "coordinator/coordinator.hpp"

namespace gripfarm::cli {

namespace {

struct CoordinatorArgs {
  std::string scenario_path;
  std::vector<std::string> overrides;
  CoordinatorOptions options;
  int heartbeat_ms{1000};
  std::optional<long long> seed;
  std::string endpoint_file;
  ProgressArgs progress;
  ServerSecurityArgs security;
};

int run_coordinator(CoordinatorArgs& args) {
  args.options.heartbeat = std::chrono::milliseconds(args.heartbeat_ms);
  args.options.progress = configure_console(args.progress);
  // Workers that call while the run is ending (e.g. reconnecting) still hear `finished`.
  args.options.finished_linger_s = static_cast<double>(args.heartbeat_ms) / 1000.0;
  if (args.seed) args.overrides.push_back("seed=" + std::to_string(*args.seed));
  apply_server_security_args(args.security, args.options);
  Scenario scenario = scenario_for_run(args.scenario_path, args.overrides, args.options.run_dir,
                                       args.options.resume);
  auto optimizer = make_optimizer(scenario.ga, scenario.bounds, scenario.seed);
  install_stop_handlers();
  Coordinator coordinator(std::move(scenario), args.options, std::move(optimizer));
  write_endpoint_file(args.endpoint_file, coordinator);
  const RunOutcome outcome = coordinator.run(g_stop_requested);
  if (outcome.no_usable_worker) return kNoUsableWorkerExit;  // logged, resumable
  if (!outcome.finished) return stopped_exit_code();
  report_finished(args.progress, args.options.run_dir, outcome.result);
  return 0;
}

}  // namespace

void add_coordinator_tuning(CLI::App* cmd, CoordinatorOptions& options, int& heartbeat_ms) {
  cmd->add_option("--heartbeat-ms", heartbeat_ms, "Heartbeat period (ms)")
      ->check(CLI::Range(1, 3600000))
      ->capture_default_str();
  cmd->add_option("--liveness", options.liveness,
                  "Missed heartbeats before a worker is declared dead")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--deadline-slack-s", options.deadline_slack_s,
                  "Seconds beyond timeout_s before an unanswered job is re-queued")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--give-up-heartbeats", options.give_up_heartbeats,
                  "Stop (exit 4, resumable) after this many heartbeats without a usable worker "
                  "when every worker that called meanwhile was refused or banned; 0: never")
      ->check(CLI::Range(0, 100000000))
      ->capture_default_str();
  cmd->add_option("--drop-after-deadlines", options.drop_after_deadlines,
                  "Job deadlines a worker may let pass in a row before it is dropped")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--max-requeues", options.max_requeues,
                  "Deadline re-queues of one job before it is scored lost (penalties.timeout)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  cmd->add_option("--max-message-bytes", options.max_message_bytes, "Largest accepted message")
      ->check(CLI::Range(kMinMessageBytes, std::size_t{1} << 31))
      ->capture_default_str();
  cmd->add_option("--max-connections-per-address", options.max_connections_per_address,
                  "TCP connections one address may hold at once, more are refused before their "
                  "handshake (0: no limit; docs/security.md)")
      ->check(CLI::Range(std::size_t{0}, std::size_t{1000000}))
      ->capture_default_str();
  cmd->add_option("--verify-share", options.verify_share,
                  "Share of designs evaluated again on another worker and compared bit for bit "
                  "(0 .. 1; docs/security.md)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_flag("--allow-old-protocol", options.allow_old_protocol,
                "Serve protocol 1 and 2 workers, whose physics cannot be checked (no build id); "
                "without it they are refused (docs/protocol.md)");
  // The journal's options (docs/journal.md).
  cmd->add_flag("--repair", options.repair,
                "With --resume: skip damaged journal lines and a damaged checkpoint (their designs "
                "are simulated again)");
  cmd->add_option("--checkpoint-s", options.checkpoint_s, "Seconds between checkpoints (0: none)")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  std::map<std::string, JournalSync> sync_names;
  for (const auto& n : kJournalSyncNames) sync_names.emplace(n.name, n.policy);
  cmd->add_option("--sync", options.journal_sync,
                  "When the journal is made durable (fdatasync): generation (at every "
                  "generation's end), checkpoint (before each checkpoint), none (when the run "
                  "ends); what a power cut may cost: docs/journal.md")
      ->transform(CLI::CheckedTransformer(sync_names, CLI::ignore_case))
      ->default_str("generation");
  cmd->add_option("--journal-hold-s", options.journal_hold_s,
                  "Seconds the journal may hold lines before writing them (they are written "
                  "sooner at every generation's end and checkpoint): what a kill may cost, "
                  "simulated again on resume; 0 writes every loop turn (docs/journal.md)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--cache-designs", options.cache_designs,
                  "Designs the result cache holds at most")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 40))
      ->capture_default_str();
}

void register_coordinator_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<CoordinatorArgs>();
  CLI::App* cmd = app.add_subcommand("coordinator",
                                     "Run the optimiser and dispatch its evaluations to workers");
  cmd->add_option("--scenario", args->scenario_path, "Scenario file (JSON); optional with --resume")
      ->check(CLI::ExistingFile);
  cmd->add_option("--bind", args->options.bind_endpoint,
                  "ROUTER endpoint, e.g. tcp://*:5555 (needs --key/--allow or --insecure) or "
                  "tcp://127.0.0.1:*")
      ->capture_default_str();
  add_server_security_options(cmd, args->security);
  cmd->add_option("--run-dir", args->options.run_dir, "Run directory (journal, history, result)")
      ->required();
  cmd->add_option("--set", args->overrides,
                  "Override a scenario key: dotted.key=value (repeatable)");
  cmd->add_flag("--resume", args->options.resume, "Continue the run in --run-dir from its journal");
  cmd->add_option("--seed", args->seed, "Override the scenario seed");
  add_progress_options(cmd, args->progress);
  add_endpoint_file_option(cmd, args->endpoint_file);
  add_coordinator_tuning(cmd, args->options, args->heartbeat_ms);
  cmd->callback([args, &exit_code] { exit_code = run_coordinator(*args); });
}

}  // namespace gripfarm::cli
