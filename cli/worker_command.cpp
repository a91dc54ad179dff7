// `gripfarm worker --connect ENDPOINT [--slots K]`: serves evaluations to a coordinator.

#include <iostream>
#include <memory>

#include "cli/farm_support.hpp"
#include "cli/security_options.hpp"
#include "worker/service/worker_service.hpp"

namespace gripfarm::cli {

void register_worker_command(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<WorkerOptions>();
  auto heartbeat_ms = std::make_shared<int>(1000);
  auto security = std::make_shared<ClientSecurityArgs>();
  CLI::App* cmd = app.add_subcommand(
      "worker", "Serve evaluations to a coordinator (one child process per slot)");
  cmd->add_option("--connect", options->endpoint, "Coordinator endpoint, e.g. tcp://host:5555")
      ->required();
  cmd->add_option("--slots", options->slots, "Evaluations at once")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  cmd->add_option("--heartbeat-ms", *heartbeat_ms,
                  "Heartbeat period until the coordinator's welcome says otherwise")
      ->check(CLI::Range(1, 3600000))
      ->capture_default_str();
  cmd->add_option("--liveness", options->liveness, "Missed heartbeats before reconnecting")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--max-message-bytes", options->max_message_bytes, "Largest accepted message")
      ->check(CLI::Range(kMinMessageBytes, std::size_t{1} << 31))
      ->capture_default_str();
  cmd->add_flag("--verbose", options->verbose, "Log joins");
  cmd->add_flag("--exit-when-finished", options->exit_when_finished,
                "Exit 0 when the coordinator says the run is finished (e.g. under SLURM) instead "
                "of idling until a coordinator welcomes it again");
  auto backoff_ms = std::make_shared<long long>(options->finished_backoff_max.count());
  cmd->add_option("--finished-backoff-max-ms", *backoff_ms,
                  "After a finished run: the longest wait between calls (ms; they start at the "
                  "heartbeat period and double)")
      ->check(CLI::Range(1LL, 86400000LL))
      ->capture_default_str();
  // Test only (docs/protocol.md): announce another physics id to provoke a refusal.
  cmd->add_option("--test-physics", options->test_physics)->group("");
  add_client_security_options(cmd, *security);
  cmd->callback([options, heartbeat_ms, backoff_ms, security, &exit_code] {
    options->heartbeat = std::chrono::milliseconds(*heartbeat_ms);
    options->finished_backoff_max = std::chrono::milliseconds(*backoff_ms);
    options->curve = client_keys_of(*security);
    if (!options->curve && !is_loopback_endpoint(options->endpoint)) {
      std::cerr << "gripfarm worker: WARNING: " << options->endpoint
                << " without CURVE keys (--key, --server-key): jobs and results travel as plain "
                   "text and any host can pose as the coordinator (docs/security.md)\n";
    }
    install_stop_handlers();
    exit_code = run_worker(*options, g_stop_requested);
  });
}

}  // namespace gripfarm::cli
