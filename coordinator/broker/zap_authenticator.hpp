#pragma once
// The coordinator's ZAP handler (ZeroMQ RFC 27): a REP socket on inproc://zeromq.zap.01, served
// on its own thread, that libzmq asks about every CURVE handshake on the context's sockets. It
// accepts the public keys of an allow-list file (re-read when the file changes: checked at every
// handshake and once a second) plus keys the coordinator allows itself, and refuses the rest and
// any key denied at run time (a worker caught forging results). Refusals are logged with the
// peer's address and key; handshakes that fail before ZAP (a client without keys, or with the
// wrong server key) are logged from the socket's monitor. docs/security.md.

#include <atomic>
#include <cstddef>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

namespace gripfarm {

class ZapAuthenticator {
 public:
  using Logger = std::function<void(const std::string&)>;

  /// Binds the ZAP endpoint in `context` (before any CURVE socket of it binds: libzmq lets every
  /// client in while no handler is bound) and, if `watched` is given, monitors that socket's
  /// failed handshakes. Reads `allow_list_path` now: throws CurveKeyError for a bad one.
  /// `always_allowed`: keys accepted whatever the file says (e.g. the coordinator's own, which
  /// `gripfarm run`'s local workers use). `log` is called from the handler's thread.
  ZapAuthenticator(zmq::context_t& context, zmq::socket_t* watched, std::string allow_list_path,
                   std::vector<std::string> always_allowed, Logger log);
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
  };
  Counters counters() const;

 private:
  void serve();
  void handle_request();
  void handle_monitor_event();
  void reload_if_changed(bool force);
  void note_refusal(const std::string& key, const std::string& address, const std::string& why);

  std::string path_;
  Logger log_;
  zmq::socket_t handler_;
  zmq::socket_t monitor_;
  bool monitoring_{false};
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;  ///< guards the key sets and counters
  std::set<std::string> allowed_, always_, denied_;
  Counters counters_;
  struct FileStamp {
    long long mtime_ns{-1}, size{-1}, inode{-1};
    bool operator==(const FileStamp&) const = default;
  } stamp_;
  std::chrono::steady_clock::time_point last_check_{};
  /// Per refused key: when it was last logged and refusals since (logs at most every 10 s).
  std::map<std::string, std::pair<std::chrono::steady_clock::time_point, long long>> refusal_log_;
  std::chrono::steady_clock::time_point last_handshake_log_{};
  long long handshakes_unlogged_{0};
  std::thread thread_;
};

}  // namespace gripfarm
