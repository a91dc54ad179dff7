#pragma once
// Who may take part in the run (docs/security.md): hellos refused (a banned key, another build's
// physics, an unknown protocol, an old protocol whose physics is unchecked), messages too large for
// a connection not yet admitted, workers banned for a wrong answer (their connection, as the ZAP
// handler named it, and their key), keys cut off when the allow-list drops them, and the give-up
// rule when nobody usable is left (docs/farm.md). What it logs about peers not admitted is limited
// per address.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "common/protocol.hpp"
#include "coordinator/broker/bans.hpp"
#include "coordinator/broker/log_limiter.hpp"
#include "coordinator/broker/router.hpp"
#include "coordinator/broker/worker_pool.hpp"
#include "coordinator/run/run_ledger.hpp"

namespace gripfarm {

struct GatekeeperOptions {
  std::string allow_list;  ///< the workers' public keys (CURVE), named in a revoked key's reason
  std::chrono::milliseconds heartbeat{1000};
  int give_up_heartbeats{60};  ///< 0: wait for ever
  /// Serve protocol 1 and 2 hellos (no build id, so their physics cannot be checked).
  bool allow_old_protocol{false};
};

/// What the gatekeeper needs done by the coordinator, which owns the workers' connections.
struct GatekeeperHooks {
  std::function<void(const std::string& text)> log;
  /// Sends a payload; false (and the worker removed) when the peer is gone.
  std::function<bool(const std::string& identity, const std::string& payload)> send;
  /// Forgets a worker (its jobs re-queued); `reason` goes to workers.jsonl.
  std::function<void(const std::string& identity, const char* reason, const std::string& detail)>
      remove_worker;
};

/// The most a connection not yet admitted may send in one message (a hello is about 1 kB), checked
/// before anything parses it (docs/security.md, "Before authentication").
inline constexpr std::size_t kMaxUnadmittedMessageBytes = 64 * 1024;
/// Messages per second a connection not yet admitted gets answered; the rest are dropped unread
/// (a worker says hello once and waits for the answer).
inline constexpr int kMaxUnadmittedMessagesPerSecond = 20;

class Gatekeeper {
 public:
  Gatekeeper(GatekeeperOptions options, WorkerPool& pool, RunLedger& ledger, Router& router,
             GatekeeperHooks hooks);

  const Bans& bans() const { return bans_; }
  /// Why a connection (Incoming::connection, named by the ZAP handler) is refused whatever it
  /// says (nullptr: it is not).
  const std::string* connection_ban(const std::string& connection) const {
    return bans_.connection_ban(connection);
  }

  /// A message from a connection not yet admitted is dropped unread beyond
  /// kMaxUnadmittedMessagesPerSecond, and refused by its size alone, unparsed, when larger than
  /// kMaxUnadmittedMessageBytes (or max_message_bytes if smaller). True when it was either.
  bool screen_unadmitted(const Incoming& in, std::size_t max_message_bytes);

  /// Whether a well-formed hello on `identity` with CURVE key `key` may join; when not, it was
  /// answered with `refused`. `address`: the connection's peer address; `connection`: its name.
  bool admit(const std::string& identity, const HelloMsg& hello, int version,
             const std::string& key, const std::string& address, const std::string& connection);
  /// Answers a hello (`hello` nullptr: a malformed one) with `refused` (the worker exits), logs
  /// it and records it in workers.jsonl (both at most once per address per 10 s, then a summary).
  void refuse(const std::string& identity, const HelloMsg* hello, int version,
              const std::string& reason, const std::string& address, const std::string& key);
  /// A worker caught with a wrong answer to `job_id` (the plausibility rule, or a lie
  /// --verify-share found): journaled as evidence (never as a result), logged, and the worker
  /// dropped for the rest of the run, its key refused at every later handshake.
  /// Takes its strings by value: they may be the dropped worker's own, which the pool frees.
  void ban_forger(std::string identity, std::string name, std::string key, std::uint64_t job_id,
                  double fitness, const std::string& problem);
  /// After an allow-list reload: a connected worker whose key the list no longer admits is cut
  /// off at once: told why (`refused`), its jobs re-queued, its connection refused from then on.
  void cut_off_revoked_keys();
  /// A line about a peer not admitted (e.g. a message before its hello), at most one per address
  /// per 10 s.
  void log_unadmitted(const std::string& address, const std::string& text);
  /// Writes the per-address summaries whose period ended; call about once a second.
  void flush_logs(Clock::time_point now);

  /// The give-up rule: no usable worker for give_up_heartbeats heartbeats while every worker
  /// that called meanwhile was refused or banned (at least one). True once the run should stop.
  bool nobody_usable_left(Clock::time_point now);

 private:
  GatekeeperOptions options_;
  WorkerPool& pool_;
  RunLedger& ledger_;
  Router& router_;
  GatekeeperHooks hooks_;
  Bans bans_;
  LogLimiter refusal_log_;     ///< refused hellos and messages, per peer address
  LogLimiter unadmitted_log_;  ///< other lines about peers not admitted, per peer address
  /// Messages from each connection not admitted in the current second (cleared every second).
  std::map<std::string, int> unadmitted_messages_;
  Clock::time_point unadmitted_second_{};
  std::size_t seen_reloads_{0};  ///< allow-list reloads handled by cut_off_revoked_keys()
  long long refusals_at_last_usable_{0};
  Clock::time_point last_usable_{Clock::now()};
};

}  // namespace gripfarm
