// `gripfarm run --scenario FILE --workers N --run-dir DIR`: one machine, one command — an
// in-process coordinator plus N local `gripfarm worker` processes, stopped together at the end
// or on Ctrl-C/SIGTERM (the run dir stays resumable).

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>

#include "cli/farm_support.hpp"
#include "cli/security_options.hpp"
#include "cli/report/report_refresh.hpp"
#include "coordinator/coordinator.hpp"
#include "coordinator/progress.hpp"
#include "worker/service/worker_service.hpp"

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

/// Restart back-off for local workers: first wait, doubled per restart up to the maximum; back to
/// the first after a quiet spell with no death.
constexpr std::chrono::milliseconds kRestartBackoffInitial{250};
constexpr std::chrono::milliseconds kRestartBackoffMax{8000};
constexpr std::chrono::seconds kRestartBackoffReset{60};

/// The local worker processes: started, restarted if one dies mid-run, stopped at the end.
class LocalWorkers {
 public:
  LocalWorkers(std::string endpoint, int slots, const CoordinatorOptions& options, int heartbeat_ms,
               int max_restarts)
      : endpoint_(std::move(endpoint)),
        slots_(slots),
        options_(options),
        heartbeat_ms_(heartbeat_ms),
        max_restarts_(max_restarts) {}
  ~LocalWorkers() { stop_all(); }

  /// With CURVE the local workers use the coordinator's own key pair (which its ZAP handler
  /// admits), from memory or, for replacements, from `key_file`.
  void use_curve(const CurveKeyPair& keys, std::string key_file) {
    curve_ = CurveClientKeys{keys, keys.public_key};
    key_file_ = std::move(key_file);
  }
  LocalWorkers(const LocalWorkers&) = delete;
  LocalWorkers& operator=(const LocalWorkers&) = delete;

  /// Forks `count` workers now, while this process has no threads yet (before the
  /// coordinator's ZeroMQ context exists), without exec: they wait for the endpoint from
  /// release(). Saves an exec + dynamic linking per worker at start-up. Replacements for
  /// workers that die later are started with fork + exec (spawn()).
  void prefork(int count) {
    std::cout.flush();
    std::fflush(nullptr);  // nothing buffered may be written twice
    for (int i = 0; i < count; ++i) {
      int fds[2];
      if (::pipe2(fds, O_CLOEXEC) != 0)
        throw std::runtime_error("cannot start a local worker: pipe failed");
      const pid_t parent = ::getpid();
      const pid_t pid = ::fork();
      if (pid < 0) throw std::runtime_error("cannot start a local worker: fork failed");
      if (pid == 0) {
        ::close(fds[1]);
        for (int fd : endpoint_pipes_) ::close(fd);
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) ::_exit(0);
        std::signal(SIGINT, SIG_IGN);
        ::_exit(preforked_worker_main(fds[0]));
      }
      ::close(fds[0]);
      locals_.push_back(Local{pid, {}});
      endpoint_pipes_.push_back(fds[1]);
    }
  }

  /// Tells the preforked workers where to connect.
  void release(const std::string& endpoint) {
    endpoint_ = endpoint;
    for (int fd : endpoint_pipes_) {
      (void)!::write(fd, endpoint.data(), endpoint.size());
      ::close(fd);
    }
    endpoint_pipes_.clear();
  }

  /// First half of stop_all(): SIGTERM to every worker, without waiting.
  void signal_all() {
    for (int fd : endpoint_pipes_) ::close(fd);
    endpoint_pipes_.clear();
    for (const Local& local : locals_) {
      if (local.pid > 0) ::kill(local.pid, SIGTERM);
    }
  }

  /// Restarts workers that died (a crashed or killed worker must not stall a local run), each
  /// after the current back-off, at most max_restarts times per run. False once every local
  /// worker is gone and none will be restarted.
  bool supervise() {
    const auto now = std::chrono::steady_clock::now();
    for (Local& local : locals_) {
      int status = 0;
      if (local.pid > 0 && ::waitpid(local.pid, &status, WNOHANG) == local.pid) {
        on_death(local, status, now);
      } else if (local.pid == kRestartPending && now >= local.restart_at) {
        local.pid = spawn();
        console().log("gripfarm run: started worker " + std::to_string(local.pid));
      }
    }
    for (const Local& local : locals_) {
      if (local.pid > 0 || local.pid == kRestartPending) return true;
    }
    return locals_.empty();
  }

  void stop_all() {
    signal_all();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    for (Local& local : locals_) {
      pid_t& pid = local.pid;
      if (pid <= 0) continue;
      while (true) {
        int status = 0;
        const pid_t r = ::waitpid(pid, &status, WNOHANG);
        if (r == pid || (r < 0 && errno != EINTR)) break;
        if (std::chrono::steady_clock::now() > until) {
          ::kill(pid, SIGKILL);
          ::waitpid(pid, &status, 0);
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      pid = -1;
    }
  }

 private:
  static constexpr pid_t kRestartPending = -2;  ///< Local::pid while waiting out the back-off
  struct Local {
    pid_t pid{-1};  ///< > 0 running, kRestartPending, or -1 gone for good
    std::chrono::steady_clock::time_point restart_at;
  };

  void on_death(Local& local, int status, std::chrono::steady_clock::time_point now) {
    const std::string how = WIFSIGNALED(status)
                                ? "killed by signal " + std::to_string(WTERMSIG(status))
                                : "exit status " + std::to_string(WEXITSTATUS(status));
    if (restarts_ >= max_restarts_) {
      console().log("gripfarm run: worker " + std::to_string(local.pid) + " ended (" + how +
                    "); the restart budget (" + std::to_string(max_restarts_) +
                    ") is spent, not replacing it");
      local.pid = -1;
      return;
    }
    if (now - last_death_ > kRestartBackoffReset) backoff_ = kRestartBackoffInitial;
    last_death_ = now;
    ++restarts_;
    console().log("gripfarm run: worker " + std::to_string(local.pid) + " ended (" + how +
                  "); starting another in " + std::to_string(backoff_.count()) + " ms (restart " +
                  std::to_string(restarts_) + " of " + std::to_string(max_restarts_) + ")");
    local.pid = kRestartPending;
    local.restart_at = now + backoff_;
    backoff_ = std::min(backoff_ * 2, kRestartBackoffMax);
  }

  /// A preforked worker: reads the endpoint (until end of file), then serves like `gripfarm
  /// worker`.
  int preforked_worker_main(int endpoint_fd) {
    std::string endpoint;
    char buf[512];
    while (true) {
      const ssize_t n = ::read(endpoint_fd, buf, sizeof buf);
      if (n > 0) {
        endpoint.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n < 0 && errno == EINTR && !g_stop_requested) continue;
      break;
    }
    ::close(endpoint_fd);
    if (endpoint.empty() || g_stop_requested) return 0;  // the run ended before it started
    WorkerOptions w;
    w.endpoint = endpoint;
    w.slots = slots_;
    w.heartbeat = std::chrono::milliseconds(heartbeat_ms_);
    w.liveness = options_.liveness;
    w.max_message_bytes = options_.max_message_bytes;
    w.exit_when_finished = true;  // the run is over for local workers too
    w.curve = curve_;
    int code = 0;
    try {
      code = run_worker(w, g_stop_requested);
    } catch (const std::exception& e) {
      std::cerr << "gripfarm worker: " << e.what() << std::endl;
      code = 1;
    }
    std::cout.flush();
    std::fflush(nullptr);
    return code;
  }

  pid_t spawn() {
    std::vector<std::string> argv{"gripfarm",
                                  "worker",
                                  "--connect",
                                  endpoint_,
                                  "--slots",
                                  std::to_string(slots_),
                                  "--heartbeat-ms",
                                  std::to_string(heartbeat_ms_),
                                  "--liveness",
                                  std::to_string(options_.liveness),
                                  "--max-message-bytes",
                                  std::to_string(options_.max_message_bytes),
                                  "--exit-when-finished"};
    if (!key_file_.empty()) {
      for (const char* a : {"--key", key_file_.c_str(), "--server-key", key_file_.c_str()})
        argv.emplace_back(a);
    }
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("cannot start a local worker: fork failed");
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // never outlive the run, even if it is SIGKILLed
      if (::getppid() != parent) ::_exit(0);
      std::signal(SIGINT, SIG_IGN);  // Ctrl-C goes to the run, which stops its workers itself
      ::execv("/proc/self/exe", args.data());
      ::_exit(127);
    }
    return pid;
  }

  std::string endpoint_;
  int slots_;
  CoordinatorOptions options_;
  int heartbeat_ms_;
  int max_restarts_;
  std::vector<Local> locals_;
  std::vector<int> endpoint_pipes_;  ///< write ends towards preforked workers not yet released
  std::optional<CurveClientKeys> curve_;
  std::string key_file_;
  int restarts_{0};
  std::chrono::milliseconds backoff_{kRestartBackoffInitial};
  std::chrono::steady_clock::time_point last_death_{};
};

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
  auto coordinator =
      std::make_unique<Coordinator>(std::move(scenario), options, std::move(optimizer));
  workers.release(coordinator->endpoint());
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
