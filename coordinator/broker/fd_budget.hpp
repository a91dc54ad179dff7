#pragma once
// File descriptors for connections, with a reserve kept for the run directory (docs/security.md,
// "Before authentication"): the journal, the checkpoint, status.json and workers.jsonl must never
// fail with "Too many open files" because peers hold every descriptor. libzmq's ZMQ_MAX_SOCKETS
// counts ZeroMQ sockets, not connections: each accepted TCP connection costs one descriptor of
// the process limit (RLIMIT_NOFILE), which is all that bounds them.

#include <cstddef>

namespace gripfarm {

struct FdBudget {
  std::size_t limit{0};        ///< RLIMIT_NOFILE's soft limit, after raising it
  std::size_t in_use{0};       ///< descriptors open when it was measured
  std::size_t reserve{0};      ///< kept free for files (journal, checkpoint, status, ...)
  /// Connections that may be open at once: limit - in_use - reserve (at least 1).
  std::size_t connections() const;
};

/// Descriptors kept free for the run directory and the coordinator's own needs, at least: the
/// reserve is an eighth of the limit above that, because connections are counted after libzmq
/// accepted them (socket monitor events), so a burst of connections overshoots the count by as
/// many as arrive while the count catches up (about 100 on loopback, measured by
/// tests/security/preauth_run.py fds).
inline constexpr std::size_t kFdReserve = 256;

/// Raises RLIMIT_NOFILE's soft limit to its hard limit (systemd starts services with a soft limit
/// of 1024 whatever LimitNOFILE's hard value; deploy/systemd sets both) and measures the budget,
/// keeping max(`reserve`, limit / 8) free.
FdBudget raise_fd_limit(std::size_t reserve = kFdReserve);

}  // namespace gripfarm
