#include "cli/local_workers.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <thread>

#include "cli/farm_support.hpp"
#include "coordinator/progress.hpp"
#include "worker/service/worker_service.hpp"

namespace gripfarm::cli {

namespace {

/// How every local worker starts: in the run's process group, never outliving the run, even if
/// it is SIGKILLed.
ChildOptions local_worker_options() {
  ChildOptions o;
  o.parent_death_signal = SIGTERM;
  o.orphan_exit_status = 0;
  return o;
}

/// A local worker that cannot be started, in the words the run has always used.
std::runtime_error start_failure(const ChildStartError& e) {
  return std::runtime_error(std::string("cannot start a local worker: ") + e.call() + " failed");
}

}  // namespace

LocalWorkers::LocalWorkers(std::string endpoint, int slots, const CoordinatorOptions& options,
                           int heartbeat_ms, int max_restarts)
    : endpoint_(std::move(endpoint)),
      slots_(slots),
      options_(options),
      heartbeat_ms_(heartbeat_ms),
      max_restarts_(max_restarts) {}

void LocalWorkers::use_curve(const CurveKeyPair& keys, std::string key_file) {
  curve_ = CurveClientKeys{keys, keys.public_key};
  key_file_ = std::move(key_file);
}

void LocalWorkers::prefork(int count) {
  std::cout.flush();
  std::fflush(nullptr);  // nothing buffered may be written twice
  for (int i = 0; i < count; ++i) {
    ChildOptions options = local_worker_options();
    options.pipe_to_child = true;
    for (const Local& local : locals_) {
      if (local.process && local.process->to_child_fd() >= 0)
        options.close_in_child.push_back(local.process->to_child_fd());
    }
    Local local;
    try {
      local.process.emplace(options, [this](const ChildEnds& ends) {
        std::signal(SIGINT, SIG_IGN);  // Ctrl-C goes to the run, which stops its workers itself
        return preforked_worker_main(ends.in);
      });
    } catch (const ChildStartError& e) {
      throw start_failure(e);
    }
    locals_.push_back(std::move(local));
  }
}

void LocalWorkers::release(const std::string& endpoint) {
  endpoint_ = endpoint;
  for (Local& local : locals_) {
    if (!local.process || local.process->to_child_fd() < 0) continue;
    (void)local.process->write_to_child(endpoint);
    local.process->close_to_child();
  }
}

void LocalWorkers::signal_all() {
  for (Local& local : locals_) {
    if (local.process) local.process->close_to_child();
  }
  for (const Local& local : locals_) {
    if (local.running()) local.process->signal(SIGTERM);
  }
}

bool LocalWorkers::supervise() {
  const auto now = std::chrono::steady_clock::now();
  for (Local& local : locals_) {
    if (local.running()) {
      if (const std::optional<int> status = local.process->try_reap())
        on_death(local, *status, now);
    } else if (local.restart_pending && now >= local.restart_at) {
      local.process = spawn();
      local.restart_pending = false;
      console().log("gripfarm run: started worker " + std::to_string(local.process->pid()));
    }
  }
  for (const Local& local : locals_) {
    if (local.running() || local.restart_pending) return true;
  }
  return locals_.empty();
}

void LocalWorkers::stop_all() {
  signal_all();
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  for (Local& local : locals_) {
    if (!local.running()) continue;
    while (!local.process->try_reap()) {
      if (std::chrono::steady_clock::now() > until) {
        local.process->kill_and_reap();
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
}

void LocalWorkers::on_death(Local& local, int status, std::chrono::steady_clock::time_point now) {
  const std::string pid = std::to_string(local.process->pid());
  const std::string how = describe_wait_status(status, ExitWording::kShort);
  if (restarts_ >= max_restarts_) {
    console().log("gripfarm run: worker " + pid + " ended (" + how + "); the restart budget (" +
                  std::to_string(max_restarts_) + ") is spent, not replacing it");
    return;
  }
  if (now - last_death_ > kRestartBackoffReset) backoff_ = kRestartBackoffInitial;
  last_death_ = now;
  ++restarts_;
  console().log("gripfarm run: worker " + pid + " ended (" + how + "); starting another in " +
                std::to_string(backoff_.count()) + " ms (restart " + std::to_string(restarts_) +
                " of " + std::to_string(max_restarts_) + ")");
  local.restart_pending = true;
  local.restart_at = now + backoff_;
  backoff_ = std::min(backoff_ * 2, kRestartBackoffMax);
}

int LocalWorkers::preforked_worker_main(int endpoint_fd) {
  WorkerOptions w;
  w.await_endpoint = [endpoint_fd]() -> std::optional<std::string> {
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
    if (endpoint.empty() || g_stop_requested) return std::nullopt;  // the run ended first
    return endpoint;
  };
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

ChildProcess LocalWorkers::spawn() {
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
  try {
    return ChildProcess(local_worker_options(), [&args](const ChildEnds&) {
      std::signal(SIGINT, SIG_IGN);  // Ctrl-C goes to the run, which stops its workers itself
      ::execv("/proc/self/exe", args.data());
      return 127;
    });
  } catch (const ChildStartError& e) {
    throw start_failure(e);
  }
}

}  // namespace gripfarm::cli
