#pragma once
// The coordinator's one socket: a ZeroMQ ROUTER, with CURVE and the ZAP handler when keyed
// (docs/security.md). Receives and sends whole messages as values; knows nothing of jobs or
// workers.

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
};

/// One message as received: who sent it (the connection's routing id) and what.
struct Incoming {
  std::string identity;
  std::size_t frames{0};  ///< payload frames (1 for every message of the protocol)
  zmq::message_t first;   ///< the first payload frame (empty if none)
  std::string_view payload() const { return first.to_string_view(); }
  std::string peer_address;  ///< ZeroMQ "Peer-Address" ("" for ipc)
  std::string key_id;        ///< the CURVE key the ZAP handler named ("User-Id"), "" without
};

class Router {
 public:
  /// Sets the socket up and, with CURVE, starts the ZAP handler (before any bind: libzmq lets
  /// every client in while no ZAP handler is bound). Throws std::invalid_argument for CURVE
  /// without an allow-list.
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

  /// With CURVE: who may connect; nullptr without.
  ZapAuthenticator* zap() { return zap_.get(); }

 private:
  zmq::context_t context_{1};
  zmq::socket_t socket_{context_, zmq::socket_type::router};
  std::unique_ptr<ZapAuthenticator> zap_;
  std::vector<zmq::message_t> frames_;  ///< receive()'s, reused
};

}  // namespace gripfarm
