#pragma once
// What the worker's DEALER saw of its CURVE handshakes, from a ZeroMQ socket monitor: without
// it a worker whose key the coordinator does not list, or that pins another server key, could
// only report "coordinator silent" (docs/security.md, "What the worker sees").

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace zmq {
class context_t;
class socket_t;
}  // namespace zmq

namespace gripfarm {

struct CurveClientKeys;

/// One failed handshake: the monitor event (ZMQ_EVENT_HANDSHAKE_FAILED_*) and its value (the
/// ZAP status code for _AUTH, a ZMQ_PROTOCOL_ERROR_* code for _PROTOCOL, an errno otherwise).
struct HandshakeFailure {
  int event{0};
  std::uint32_t value{0};
};

class HandshakeMonitor {
 public:
  /// Starts monitoring `socket`'s handshakes (before it connects). Throws zmq::error_t.
  HandshakeMonitor(zmq::context_t& context, zmq::socket_t& socket);
  /// Stops the monitor; must run before `socket` is closed.
  ~HandshakeMonitor();
  HandshakeMonitor(const HandshakeMonitor&) = delete;
  HandshakeMonitor& operator=(const HandshakeMonitor&) = delete;

  /// Reads every event waiting, without blocking.
  void drain();
  /// Handshakes failed since the last one that succeeded (or since the start).
  int failures_in_a_row() const { return failures_in_a_row_; }
  /// The coordinator's ZAP handler refused this worker's key: definitive, the worker exits.
  bool refused_by_coordinator() const;
  /// The last failure, if any handshake failed since the last success.
  const std::optional<HandshakeFailure>& last_failure() const { return last_failure_; }

 private:
  zmq::socket_t& watched_;
  std::unique_ptr<zmq::socket_t> events_;
  int failures_in_a_row_{0};
  std::optional<HandshakeFailure> last_failure_;
};

/// The log line for `failure` seen by a worker with `keys` connecting to `endpoint`, e.g. "the
/// coordinator refused this worker's key KEY (ZAP status 400): ...".
std::string describe_handshake_failure(const HandshakeFailure& failure, const CurveClientKeys& keys,
                                       const std::string& endpoint);

}  // namespace gripfarm
