#pragma once
// The local worker processes of `gripfarm run` (and `gripfarm robustness`): preforked before the
// coordinator exists, told the endpoint once it listens, restarted with a back-off when one dies
// mid-run, stopped at the end (docs/farm.md).

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "common/child_process.hpp"
#include "common/curve_keys.hpp"
#include "coordinator/coordinator.hpp"

namespace gripfarm::cli {

/// Restart back-off for local workers: first wait, doubled per restart up to the maximum; back to
/// the first after a quiet spell with no death.
inline constexpr std::chrono::milliseconds kRestartBackoffInitial{250};
inline constexpr std::chrono::milliseconds kRestartBackoffMax{8000};
inline constexpr std::chrono::seconds kRestartBackoffReset{60};

class LocalWorkers {
 public:
  LocalWorkers(std::string endpoint, int slots, const CoordinatorOptions& options, int heartbeat_ms,
               int max_restarts);
  ~LocalWorkers() { stop_all(); }
  LocalWorkers(const LocalWorkers&) = delete;
  LocalWorkers& operator=(const LocalWorkers&) = delete;

  /// With CURVE the local workers use the coordinator's own key pair (which its ZAP handler
  /// admits), from memory or, for replacements, from `key_file`.
  void use_curve(const CurveKeyPair& keys, std::string key_file);

  /// Forks `count` workers now, while this process has no threads yet (before the
  /// coordinator's ZeroMQ context exists), without exec: they open their socket and start their
  /// evaluation children while the coordinator starts, then wait for the endpoint from
  /// release(). Saves an exec + dynamic linking per worker at start-up. Replacements for
  /// workers that die later are started with fork + exec (spawn()). Throws std::runtime_error
  /// when one cannot be started.
  void prefork(int count);
  /// Tells the preforked workers where to connect.
  void release(const std::string& endpoint);
  /// First half of stop_all(): SIGTERM to every worker, without waiting.
  void signal_all();
  /// Restarts workers that died (a crashed or killed worker must not stall a local run), each
  /// after the current back-off, at most max_restarts times per run. False once every local
  /// worker is gone and none will be restarted.
  bool supervise();
  /// signal_all(), then waits up to 3 s for each worker before SIGKILLing it.
  void stop_all();

 private:
  struct Local {
    std::optional<ChildProcess> process;  ///< running until reaped
    bool restart_pending{false};          ///< waiting out the back-off
    std::chrono::steady_clock::time_point restart_at;
    bool running() const { return process && !process->reaped(); }
  };

  void on_death(Local& local, int status, std::chrono::steady_clock::time_point now);
  /// A preforked worker: starts its socket and evaluation children, reads the endpoint (until
  /// end of file), then serves like `gripfarm worker`.
  int preforked_worker_main(int endpoint_fd);
  /// fork + exec of `gripfarm worker`.
  ChildProcess spawn();

  std::string endpoint_;
  int slots_;
  CoordinatorOptions options_;
  int heartbeat_ms_;
  int max_restarts_;
  std::vector<Local> locals_;
  std::optional<CurveClientKeys> curve_;
  std::string key_file_;
  int restarts_{0};
  std::chrono::milliseconds backoff_{kRestartBackoffInitial};
  std::chrono::steady_clock::time_point last_death_{};
};

}  // namespace gripfarm::cli
