#pragma once
// `gripfarm worker`: connects a DEALER to the coordinator, announces its slots, and runs the
// jobs it receives in long-lived child processes (one per slot) under the scenario's wall-clock
// limit. A hung child is killed (reason "timeout"), a dead one replaced (reason "crashed"); the
// worker itself survives both and reconnects whenever the coordinator goes silent.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>

#include "common/curve_keys.hpp"
#include "common/protocol.hpp"

namespace gripfarm {

struct WorkerOptions {
  std::string endpoint;  ///< e.g. tcp://host:5555
  /// Set instead of `endpoint` when the coordinator is not listening yet (gripfarm run's
  /// preforked workers): called once the worker's socket and evaluation children are ready, so
  /// their start-up overlaps the coordinator's; returns the endpoint, or nullopt when the run
  /// ended before it started (run_worker then returns 0).
  std::function<std::optional<std::string>()> await_endpoint;
  int slots{1};          ///< evaluations at once, one child process each
  /// Heartbeat period and how many may be missed before the coordinator counts as lost
  /// (the coordinator's welcome overrides both).
  std::chrono::milliseconds heartbeat{1000};
  int liveness{3};
  /// Paranoid Pirate reconnect back-off: first wait, doubled up to the maximum.
  std::chrono::milliseconds reconnect_initial{250};
  std::chrono::milliseconds reconnect_max{8000};
  std::size_t max_message_bytes{kDefaultMaxMessageBytes};
  bool verbose{false};
  /// On `finished` (the run is over): return 0 at once (gripfarm run's local workers, SLURM)
  /// instead of idling: one log line, then a hello after the heartbeat period, doubling up to
  /// finished_backoff_max, without logging, until a coordinator welcomes it again.
  bool exit_when_finished{false};
  std::chrono::milliseconds finished_backoff_max{std::chrono::minutes(5)};
  /// Test only: the physics id the hello announces instead of this build's (docs/protocol.md).
  std::string test_physics;
  /// CURVE: the worker's key pair and the coordinator's pinned public key (docs/security.md).
  std::optional<CurveClientKeys> curve;
};

/// Serves jobs until `stop` turns true (then says bye and returns 0), the coordinator refuses it
/// (returns kRefusedExitCode) or, with exit_when_finished, the run is finished (returns 0).
/// Throws std::runtime_error for an unusable endpoint or option.
int run_worker(const WorkerOptions& options, const std::atomic<bool>& stop);

}  // namespace gripfarm
