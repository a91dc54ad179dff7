#pragma once
// The coordinator's ZAP handler (ZeroMQ RFC 27): a REP socket on inproc://zeromq.zap.01, served
// on its own thread, that libzmq asks about every handshake on the context's sockets that set a
// ZAP domain (CURVE, and NULL for a keyless coordinator). With keys it accepts the public keys of
// an allow-list file (re-read when the file changes: checked at every handshake and once a
// second) plus keys the coordinator allows itself, and refuses the rest and any key denied at run
// time (a worker caught forging results); without keys it accepts every NULL handshake. Either
// way each accepted connection gets a name the coordinator chooses, the "Connection" property of
// its messages (connection_property), on which bans fall. Refusals are logged with the peer's
// address and key, at most one line per address per 10 s; handshakes that fail before ZAP (a
// client without keys, or with the wrong server key) are logged from the socket's monitor, which
// also counts the connections per address and refuses those over the limits
// (connection_table.hpp). docs/security.md.

#include <atomic>
#include <cstdint>
#include <cstddef>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

#include "coordinator/broker/connection_table.hpp"
#include "coordinator/broker/log_limiter.hpp"

namespace gripfarm {

/// The message property (ZAP metadata) naming the connection a message came on: "c" and a
/// number, never reused in this process, chosen by the ZAP handler, not by the peer.
inline constexpr const char* kConnectionProperty = "Connection";

class ZapAuthenticator {
 public:
  using Logger = std::function<void(const std::string&)>;

  /// Binds the ZAP endpoint in `context` (before any socket of it binds: libzmq lets every
  /// client in while no handler is bound) and, if `watched` is given, monitors that socket's
  /// connections and failed handshakes, refusing connections over `limits`. Reads
  /// `allow_list_path` now: throws CurveKeyError for a bad one; "" for a keyless coordinator
  /// (NULL handshakes accepted, CURVE ones refused). `always_allowed`: keys accepted whatever
  /// the file says (e.g. the coordinator's own, which `gripfarm run`'s local workers use). `log`
  /// is called from the handler's thread.
  ZapAuthenticator(zmq::context_t& context, zmq::socket_t* watched, std::string allow_list_path,
                   std::vector<std::string> always_allowed, Logger log,
                   ConnectionLimits limits = {0, 0});
  ~ZapAuthenticator();
  ZapAuthenticator(const ZapAuthenticator&) = delete;
  ZapAuthenticator& operator=(const ZapAuthenticator&) = delete;

  /// Refuses `z85_key` from now on, whatever the allow-list says (the rest of this run).
  void deny(const std::string& z85_key);

  /// Whether a handshake with `z85_key` would be accepted now (the list as last reloaded): the
  /// coordinator cuts off connected workers whose key a reload removed.
  bool admits(const std::string& z85_key) const;

  struct Counters {
    std::size_t accepted{0}, refused{0}, reloads{0}, failed_handshakes{0};
    std::size_t connections_refused{0};  ///< over the per-address or descriptor limit
    std::size_t connections_open{0};
  };
  Counters counters() const;

 private:
  void serve();
  void handle_request();
  void handle_monitor_events();
  void on_accepted(int fd, bool closed_already);
  void note_failed_handshake(std::uint16_t id, std::uint32_t value, const std::string& endpoint);
  void answer(const zmq::message_t& request_id, bool ok, const std::string& why,
              const std::string& user_id);
  void reload_if_changed(bool force);
  void note_refusal(const std::string& key, const std::string& address, const std::string& why);

  std::string path_;
  Logger log_;
  zmq::socket_t handler_;
  zmq::socket_t monitor_;
  bool monitoring_{false};
  zmq::socket_t* watched_{nullptr};  ///< the monitored socket (it outlives this object)
  std::atomic<bool> stop_{false};
  int wake_fd_{-1};  ///< eventfd the destructor writes: the thread stops at once, not after its poll
  mutable std::mutex mutex_;  ///< guards the key sets and counters
  std::set<std::string> allowed_, always_, denied_;
  Counters counters_;
  struct FileStamp {
    long long mtime_ns{-1}, size{-1}, inode{-1};
    bool operator==(const FileStamp&) const = default;
  } stamp_;
  std::chrono::steady_clock::time_point last_check_{};
  long long next_connection_{0};  ///< the last connection name given ("c1", "c2", ...)
  ConnectionTable connections_;
  std::set<int> refused_fds_;  ///< shut down here, their disconnection not yet reported
  LogLimiter refusal_log_;     ///< ZAP refusals, per peer address
  LogLimiter connection_log_;  ///< connections refused over the limits, per peer address
  std::chrono::steady_clock::time_point last_handshake_log_{};
  long long handshakes_unlogged_{0};
  std::thread thread_;
};

}  // namespace gripfarm
