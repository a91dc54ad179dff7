// `gripfarm run --scenario FILE --workers N --run-dir DIR`: one machine, one command — an
// in-process coordinator plus N local `gripfarm worker` processes, stopped together at the end
// or on Ctrl-C/SIGTERM (the run dir stays resumable).

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>

#include "cli/farm_support.hpp"
#include "coordinator/coordinator.hpp"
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
  bool quiet{false};
};

/// The local worker processes: started, restarted if one dies mid-run, stopped at the end.
class LocalWorkers {
 public:
  LocalWorkers(std::string endpoint, int slots, const CoordinatorOptions& options, int heartbeat_ms)
      : endpoint_(std::move(endpoint)), slots_(slots), options_(options), heartbeat_ms_(heartbeat_ms) {}
  ~LocalWorkers() { stop_all(); }
  LocalWorkers(const LocalWorkers&) = delete;
  LocalWorkers& operator=(const LocalWorkers&) = delete;

  void start(int count) {
    for (int i = 0; i < count; ++i) pids_.push_back(spawn());
  }

  /// Forks `count` workers now, while this process has no threads yet (before the
  /// coordinator's ZeroMQ context exists), without exec: they wait for the endpoint from
  /// release(). Saves an exec + dynamic linking per worker at start-up. Replacements for
  /// workers that die later are started with fork + exec (spawn()).
  void prefork(int count) {
    std::cout.flush();
    std::fflush(nullptr);  // nothing buffered may be written twice
    for (int i = 0; i < count; ++i) {
      int fds[2];
      if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("cannot start a local worker: pipe failed");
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
      pids_.push_back(pid);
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
    for (pid_t pid : pids_) {
      if (pid > 0) ::kill(pid, SIGTERM);
    }
  }

  /// Restarts workers that died (a crashed or killed worker must not stall a local run).
  void supervise() {
    for (pid_t& pid : pids_) {
      int status = 0;
      if (pid > 0 && ::waitpid(pid, &status, WNOHANG) == pid) {
        if (restarts_ >= 4 * static_cast<int>(pids_.size()) + 8) {
          std::cerr << "gripfarm run: worker " << pid << " ended; too many restarts, not replacing it\n";
          pid = -1;
          continue;
        }
        ++restarts_;
        std::cerr << "gripfarm run: worker " << pid << " ended unexpectedly; starting another\n";
        pid = spawn();
      }
    }
  }

  void stop_all() {
    signal_all();
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    for (pid_t& pid : pids_) {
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
  /// A preforked worker: reads the endpoint (until end of file), then serves like `gripfarm worker`.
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
                                  std::to_string(options_.max_message_bytes)};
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
  std::vector<pid_t> pids_;
  std::vector<int> endpoint_pipes_;  ///< write ends towards preforked workers not yet released
  int restarts_{0};
};

int run_local(RunArgs& args) {
  const bool resume = !args.resume_dir.empty();
  if (resume && !args.run_dir.empty() && args.run_dir != args.resume_dir) {
    throw std::invalid_argument("--run-dir " + args.run_dir + " and --resume " + args.resume_dir + " disagree");
  }
  if (!resume && args.run_dir.empty()) throw std::invalid_argument("--run-dir is required (or --resume DIR)");
  args.options.run_dir = resume ? args.resume_dir : args.run_dir;
  args.options.resume = resume;
  args.options.heartbeat = std::chrono::milliseconds(args.heartbeat_ms);
  args.options.progress = !args.quiet;
  if (args.seed) args.overrides.push_back("seed=" + std::to_string(*args.seed));
  Scenario scenario = scenario_for_run(args.scenario_path, args.overrides, args.options.run_dir, resume);
  auto optimizer = make_optimizer(scenario.ga, scenario.bounds, scenario.seed);
  install_stop_handlers();
  LocalWorkers workers("", args.slots, args.options, args.heartbeat_ms);
  workers.prefork(args.workers);  // before any thread exists (the coordinator's ZeroMQ context)
  auto coordinator = std::make_unique<Coordinator>(std::move(scenario), args.options, std::move(optimizer));
  workers.release(coordinator->endpoint());
  const RunOutcome outcome = coordinator->run(g_stop_requested, [&workers] { workers.supervise(); });
  workers.signal_all();  // the workers wind down while the coordinator is torn down
  coordinator.reset();
  workers.stop_all();
  return outcome.finished ? 0 : stopped_exit_code();
}

}  // namespace

void register_run_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  args->options.bind_endpoint = "tcp://127.0.0.1:*";
  CLI::App* cmd = app.add_subcommand("run", "Optimise on this machine: a coordinator plus N local workers");
  cmd->add_option("--scenario", args->scenario_path, "Scenario file (JSON); optional with --resume")->check(CLI::ExistingFile);
  cmd->add_option("--workers", args->workers, "Local worker processes (default: number of cores)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  cmd->add_option("--slots", args->slots, "Evaluation slots per worker")->check(CLI::Range(1, 4096))->capture_default_str();
  cmd->add_option("--run-dir", args->run_dir, "Run directory (journal, history, result)");
  cmd->add_option("--resume", args->resume_dir, "Continue the run in this run directory");
  cmd->add_option("--seed", args->seed, "Override the scenario seed");
  cmd->add_option("--set", args->overrides, "Override a scenario key: dotted.key=value (repeatable)");
  cmd->add_option("--bind", args->options.bind_endpoint,
                  "Endpoint for the workers (remote ones may join too, e.g. tcp://*:5555)")
      ->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "No per-generation progress lines");
  add_coordinator_tuning(cmd, args->options, args->heartbeat_ms);
  cmd->callback([args, &exit_code] { exit_code = run_local(*args); });
}

}  // namespace gripfarm::cli
