#include "worker/service/handshake_monitor.hpp"

#include <atomic>
#include <cstdio>
#include <cstring>

#include <zmq.hpp>

#include "common/curve_keys.hpp"

namespace gripfarm {

namespace {

constexpr int kHandshakeEvents = ZMQ_EVENT_HANDSHAKE_SUCCEEDED | ZMQ_EVENT_HANDSHAKE_FAILED_AUTH |
                                 ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                                 ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL;

std::string monitor_address() {
  static std::atomic<unsigned> serial{0};
  return "inproc://gripfarm-worker-handshakes-" + std::to_string(++serial);
}

std::string hex(std::uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08x", value);
  return text;
}

}  // namespace

HandshakeMonitor::HandshakeMonitor(zmq::context_t& context, zmq::socket_t& socket)
    : watched_(socket) {
  const std::string address = monitor_address();
  if (zmq_socket_monitor(static_cast<void*>(socket), address.c_str(), kHandshakeEvents) != 0)
    throw zmq::error_t();
  events_ = std::make_unique<zmq::socket_t>(context, zmq::socket_type::pair);
  events_->set(zmq::sockopt::linger, 0);
  events_->connect(address);
}

HandshakeMonitor::~HandshakeMonitor() {
  (void)zmq_socket_monitor(static_cast<void*>(watched_), nullptr, 0);
}

void HandshakeMonitor::drain() {
  while (true) {
    zmq::message_t event, address;
    if (!events_->recv(event, zmq::recv_flags::dontwait)) return;
    if (event.more()) (void)events_->recv(address, zmq::recv_flags::none);
    if (event.size() < 6) continue;
    std::uint16_t id = 0;
    std::uint32_t value = 0;
    std::memcpy(&id, event.data(), sizeof id);
    std::memcpy(&value, static_cast<const char*>(event.data()) + 2, sizeof value);
    if (id == ZMQ_EVENT_HANDSHAKE_SUCCEEDED) {
      failures_in_a_row_ = 0;
      last_failure_.reset();
    } else {
      ++failures_in_a_row_;
      last_failure_ = HandshakeFailure{id, value};
    }
  }
}

bool HandshakeMonitor::refused_by_coordinator() const {
  return last_failure_ && last_failure_->event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;
}

std::string describe_handshake_failure(const HandshakeFailure& failure, const CurveClientKeys& keys,
                                       const std::string& endpoint) {
  const std::string key = keys.own.public_key + " [" + short_key_id(keys.own.public_key) + "]";
  if (failure.event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) {
    return "the coordinator at " + endpoint + " refused this worker's key " + key +
           " (ZAP status " + std::to_string(failure.value) +
           "): it is not in the coordinator's allow-list (or was banned); add this worker's "
           ".pub to the allow-list";
  }
  const std::string detail =
      failure.event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL
          ? "protocol error " + hex(failure.value)
          : "closed during the handshake" +
                (failure.value != 0
                     ? std::string(": ") + std::strerror(static_cast<int>(failure.value))
                     : std::string());
  return "the CURVE handshake with " + endpoint + " failed (" + detail +
         "): the coordinator holds another key than the one --server-key pins (" +
         short_key_id(keys.server_public_key) + "), or it uses no CURVE keys";
}

}  // namespace gripfarm
