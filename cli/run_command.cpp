// `gripfarm run --scenario FILE --workers N --run-dir DIR`: one machine, one command — an
// in-process coordinator plus N local `gripfarm worker` processes, stopped together at the end
// or on Ctrl-C/SIGTERM (the run dir stays resumable).

#include <algorithm>
#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "cli/farm_support.hpp"
#include "cli/heap_reserve.hpp"
#include "cli/local_workers.hpp"
#include "cli/security_options.hpp"
#include "cli/report/report_refresh.hpp"
#include "coordinator/coordinator.hpp"

namespace gripfarm::cli {

void add_coordinator_tuning(CLI::App* cmd, CoordinatorOptions& options, int& heartbeat_ms);

namespace {

struct RunArgs {
  std::string scenario_path;
  std::vector<std::string> overrides;
  std::string run_dir;
  std::string resume_dir;
  int workers{static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))};
  int slots{1};
  std::optional<long long> seed;
  CoordinatorOptions options;
  int heartbeat_ms{1000};
  int max_worker_restarts{16};
  std::string endpoint_file;
  int report_every{0};  ///< --report-every: refresh RUN_DIR/report.html every N generations
  ProgressArgs progress;
  ServerSecurityArgs security;
};

/// Exit status of a run that stopped because its local workers kept dying (docs/farm.md).
constexpr int kWorkersExhaustedExit = 3;

/// The coordinator heap populated up front (heap_reserve.hpp): what a short run reaches, e.g.
/// Rastrigin-8 with 19,010 evaluations, a 6 MB heap plus its largest buffers (the checkpoint).
constexpr std::size_t kCoordinatorHeapReserve = std::size_t{8} << 20;

int run_local(RunArgs& args) {
  const bool resume = !args.resume_dir.empty();
  if (resume && !args.run_dir.empty() && args.run_dir != args.resume_dir) {
    throw std::invalid_argument("--run-dir " + args.run_dir + " and --resume " + args.resume_dir +
                                " disagree");
  }
  if (!resume && args.run_dir.empty())
    throw std::invalid_argument("--run-dir is required (or --resume DIR)");
  args.options.run_dir = resume ? args.resume_dir : args.run_dir;
  args.options.resume = resume;
  args.options.heartbeat = std::chrono::milliseconds(args.heartbeat_ms);
  args.options.progress = configure_console(args.progress);
  if (args.seed) args.overrides.push_back("seed=" + std::to_string(*args.seed));
  apply_server_security_args(args.security, args.options);
  Scenario scenario =
      scenario_for_run(args.scenario_path, args.overrides, args.options.run_dir, resume);
  auto optimizer = make_optimizer(scenario.ga, scenario.bounds, scenario.seed);
  report::ReportRefresher report(args.options.run_dir, args.report_every);
  const LocalFarm farm{args.workers, args.slots, args.heartbeat_ms, args.max_worker_restarts,
                       "gripfarm run --resume " + args.options.run_dir, args.endpoint_file,
                       args.security.key_file, [&report] { report.tick(); }};
  const LocalRun run =
      run_with_local_workers(std::move(scenario), args.options, std::move(optimizer), farm);
  report.finish();
  if (run.outcome.finished)
    report_finished(args.progress, args.options.run_dir, run.outcome.result);
  return run.exit_code;
}

}  // namespace

LocalRun run_with_local_workers(Scenario scenario, const CoordinatorOptions& options,
                                std::unique_ptr<Optimizer> optimizer, const LocalFarm& farm) {
  install_stop_handlers();
  LocalWorkers workers("", farm.slots, options, farm.heartbeat_ms, farm.max_worker_restarts);
  if (options.curve) workers.use_curve(options.curve->own, farm.key_file);
  workers.prefork(farm.workers);  // before any thread exists (the coordinator's ZeroMQ context)
  // After the fork: the workers would only copy the populated pages on write.
  reserve_heap(kCoordinatorHeapReserve);
  // The local workers all connect from this host's loopback address.
  CoordinatorOptions with_local = options;
  with_local.on_listening = [&workers](const std::string& endpoint) { workers.release(endpoint); };
  if (with_local.max_connections_per_address > 0)
    with_local.max_connections_per_address = std::max<std::size_t>(
        with_local.max_connections_per_address, static_cast<std::size_t>(farm.workers) + 4);
  auto coordinator =
      std::make_unique<Coordinator>(std::move(scenario), with_local, std::move(optimizer));
  write_endpoint_file(farm.endpoint_file, *coordinator);
  // Every local worker gone for good and no remote one either: stop (resumable) instead of
  // waiting for ever. The coordinator counts a worker until it notices the loss.
  bool exhausted = false;
  LocalRun run;
  run.outcome = coordinator->run(g_stop_requested, [&] {
    if (!workers.supervise() && coordinator->workers_alive() == 0 && !exhausted) {
      exhausted = true;
      g_stop_requested = true;
    }
    if (farm.on_tick) farm.on_tick();
  });
  workers.signal_all();  // the workers wind down while the coordinator is torn down
  coordinator.reset();
  workers.stop_all();
  if (run.outcome.finished) {
    run.exit_code = 0;
  } else if (run.outcome.no_usable_worker) {
    run.exit_code = kNoUsableWorkerExit;  // logged by the coordinator; resumable
  } else if (exhausted) {
    std::cerr << "gripfarm run: error: every local worker died and the restart budget ("
              << farm.max_worker_restarts
              << ") is spent; results so far are kept: " << farm.resume_hint
              << " continues the run\n";
    run.exit_code = kWorkersExhaustedExit;
  } else {
    run.exit_code = stopped_exit_code();
  }
  return run;
}

void register_run_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  args->options.bind_endpoint = "tcp://127.0.0.1:*";
  CLI::App* cmd =
      app.add_subcommand("run", "Optimise on this machine: a coordinator plus N local workers");
  cmd->add_option("--scenario", args->scenario_path, "Scenario file (JSON); optional with --resume")
      ->check(CLI::ExistingFile);
  add_local_worker_options(cmd, args->workers, args->slots);
  cmd->add_option("--run-dir", args->run_dir, "Run directory (journal, history, result)");
  cmd->add_option("--resume", args->resume_dir, "Continue the run in this run directory");
  cmd->add_option("--seed", args->seed, "Override the scenario seed");
  cmd->add_option("--set", args->overrides,
                  "Override a scenario key: dotted.key=value (repeatable)");
  cmd->add_option("--bind", args->options.bind_endpoint,
                  "Endpoint for the workers (remote ones may join too, e.g. tcp://*:5555 with "
                  "--key/--allow)")
      ->capture_default_str();
  add_server_security_options(cmd, args->security);
  cmd->add_option(
         "--max-worker-restarts", args->max_worker_restarts,
         "Replacements for local workers that die, per run (back-off 250 ms doubling to 8 s); when "
         "all are dead and none is left the run stops with exit 3, resumable")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  add_progress_options(cmd, args->progress);
  add_endpoint_file_option(cmd, args->endpoint_file);
  cmd->add_option("--report-every", args->report_every,
                  "Write RUN_DIR/report.html and build.json every N generations and at the end "
                  "(gripfarm report)")
      ->check(CLI::Range(1, 1000000));
  add_coordinator_tuning(cmd, args->options, args->heartbeat_ms);
  cmd->callback([args, &exit_code] { exit_code = run_local(*args); });
}

}  // namespace gripfarm::cli
