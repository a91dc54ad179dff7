// `gripfarm run --scenario FILE --workers N --run-dir DIR`: one machine, one command — an
// in-process coordinator plus N local `gripfarm worker` processes, stopped together at the end
// or on Ctrl-C/SIGTERM (the run dir stays resumable).

#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <iostream>
#include <memory>
#include <thread>

#include "cli/farm_support.hpp"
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
    for (pid_t pid : pids_) {
      if (pid > 0) ::kill(pid, SIGTERM);
    }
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
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      pid = -1;
    }
  }

 private:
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
  Coordinator coordinator(std::move(scenario), args.options, std::move(optimizer));
  LocalWorkers workers(coordinator.endpoint(), args.slots, args.options, args.heartbeat_ms);
  workers.start(args.workers);
  const RunOutcome outcome = coordinator.run(g_stop_requested, [&workers] { workers.supervise(); });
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
