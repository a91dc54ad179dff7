#pragma once
// The coordinator's one socket: a ZeroMQ ROUTER behind the ZAP handler, with CURVE when keyed
// (docs/security.md); its connections limited per address and by the file descriptors left after
// a reserve for the run directory ("Before authentication"). Receives and sends whole messages as
// values; knows nothing of jobs or workers.

#include <chrono>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "common/curve_keys.hpp"
#include "coordinator/broker/zap_authenticator.hpp"

namespace gripfarm {

struct RouterOptions {
  std::size_t max_message_bytes{0};  ///< the application's limit (libzmq's is set above it)
  std::optional<CurveServerKeys> curve;  ///< unset: no CURVE
  std::string allow_list;                ///< the workers' public keys (required with curve)
  std::size_t max_connections_per_address{8};  ///< 0: no limit
};

/// One message as received: who sent it (the connection's routing id) and what.
struct Incoming {
  std::string identity;
  std::size_t frames{0};  ///< payload frames (1 for every message of the protocol)
  zmq::message_t first;   ///< the first payload frame (empty if none)
  std::string_view payload() const { return first.to_string_view(); }
  std::string peer_address;  ///< ZeroMQ "Peer-Address" ("" for ipc)
  std::string key_id;        ///< the CURVE key the ZAP handler named ("User-Id"), "" without
  /// The connection's name, chosen by the ZAP handler (kConnectionProperty): what bans fall on,
  /// since a peer chooses its routing id itself.
  std::string connection;
};

class Router {
 public:
  /// Raises the descriptor limit (fd_budget.hpp), starts the ZAP handler (before any bind: libzmq
  /// lets every client in while no ZAP handler is bound) and sets the socket up, with CURVE when
  /// keyed. Throws std::invalid_argument for CURVE without an allow-list.
  explicit Router(RouterOptions options);
  ~Router();
  Router(const Router&) = delete;
  Router& operator=(const Router&) = delete;

  /// Binds; returns the endpoint bound (the port resolved). Throws std::runtime_error naming it.
  std::string bind(const std::string& endpoint);

  /// Waits up to `timeout` for a message (a signal only cuts the wait short).
  void poll(std::chrono::milliseconds timeout);
  /// The next message waiting, if any (nullopt too when a signal interrupted the read).
  std::optional<Incoming> receive();

  struct SendError {
    int number{0};  ///< errno, e.g. EHOSTUNREACH when the peer's connection is gone
    std::string what;
  };
  /// Sends without blocking; the error when the peer cannot be reached.
  std::optional<SendError> send(const std::string& identity, const std::string& payload);

  /// Keeps unsent messages this long at close (0 by default).
  void set_linger(int ms);

  /// Who may connect (keyless too: it names each connection).
  ZapAuthenticator* zap() { return zap_.get(); }
  /// Connections that may be open at once (the descriptors' limit less the reserve).
  std::size_t connection_cap() const { return connection_cap_; }

 private:
  /// libzmq 4.3 names a peer that sends no routing id "\0" + a counter started from rand(),
  /// which it never seeds: 006b8b4567 in every process. A peer that takes the next name itself
  /// (ZMQ_ROUTING_ID) makes libzmq abort (an assertion in add_out_pipe) when the next anonymous
  /// peer connects; seeding rand() before the socket exists makes the name unguessable.
  struct UnpredictableRoutingIds {
    UnpredictableRoutingIds();
  } unpredictable_routing_ids_;
  zmq::context_t context_{1};
  zmq::socket_t socket_{context_, zmq::socket_type::router};
  std::unique_ptr<ZapAuthenticator> zap_;
  std::vector<zmq::message_t> frames_;  ///< receive()'s, reused
  std::size_t connection_cap_{0};
};

}  // namespace gripfarm
