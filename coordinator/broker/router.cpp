#include "coordinator/broker/router.hpp"

#include <cerrno>
#include <cstdlib>
#include <random>
#include <iostream>
#include <stdexcept>
#include <vector>

#include "coordinator/broker/fd_budget.hpp"

namespace gripfarm {

namespace {

/// A string property of a received frame (ZeroMQ metadata), "" when it has none.
std::string frame_property(const zmq::message_t& frame, const char* name) {
  const char* value = zmq_msg_gets(frame.handle(), name);
  return value == nullptr ? std::string() : std::string(value);
}

}  // namespace

Router::UnpredictableRoutingIds::UnpredictableRoutingIds() {
  std::random_device entropy;
  std::srand(entropy());
}

Router::Router(RouterOptions options) {
  if (options.curve && options.allow_list.empty())
    throw std::invalid_argument("--key needs --allow FILE: the workers' public keys");
  socket_.set(zmq::sockopt::linger, 0);
  socket_.set(zmq::sockopt::router_mandatory, 1);
  socket_.set(zmq::sockopt::sndhwm, 100000);
  socket_.set(zmq::sockopt::rcvhwm, 100000);
  // libzmq drops the connection of a peer that announces a frame larger than this, at the
  // frame's header, before it allocates the frame (v2_decoder's size check): the most one
  // connection can make it hold. It is one value for the whole socket (each listener copies the
  // socket's options when it binds), so it must fit an admitted worker's results; the slack lets
  // a message just above max_message_bytes reach the application, which logs it. What a
  // connection not yet admitted may send is checked against a smaller limit before anything
  // parses it (Gatekeeper::screen_unadmitted).
  socket_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(options.max_message_bytes + 65536));
  const std::string allow_list = options.curve ? options.allow_list : std::string();
  std::vector<std::string> always;
  if (options.curve) always.push_back(options.curve->own.public_key);
  // Measured after this process's own sockets and files are open; libzmq's internal descriptors
  // for the ZAP handler are covered by the reserve.
  const FdBudget fds = raise_fd_limit();
  connection_cap_ = fds.connections();
  zap_ = std::make_unique<ZapAuthenticator>(
      context_, &socket_, allow_list, std::move(always),
      [](const std::string& text) { std::cerr << "gripfarm coordinator: " + text + "\n"; },
      ConnectionLimits{options.max_connections_per_address, connection_cap_});
  if (options.curve) {
    apply_server_security(socket_, *options.curve);
  } else {
    // A ZAP domain makes libzmq ask the handler about NULL handshakes too, so that keyless
    // connections are named by the coordinator.
    socket_.set(zmq::sockopt::zap_domain, "gripfarm");
  }
}

Router::~Router() = default;

std::string Router::bind(const std::string& endpoint) {
  const std::string bind_to = bindable_endpoint(endpoint);
  if (is_ipv6_endpoint(bind_to)) socket_.set(zmq::sockopt::ipv6, 1);  // e.g. tcp://[::1]:5555
  try {
    socket_.bind(bind_to);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error("--bind " + endpoint + ": " + e.what());
  }
  return socket_.get(zmq::sockopt::last_endpoint);
}

void Router::poll(std::chrono::milliseconds timeout) {
  zmq::pollitem_t items[1]{{static_cast<void*>(socket_), 0, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, 1, timeout);
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) throw;
  }
}

std::optional<Incoming> Router::receive() {
  std::vector<zmq::message_t>& frames = frames_;  // kept: no allocation per message
  frames.clear();
  try {
    zmq::message_t first;
    if (!socket_.recv(first, zmq::recv_flags::dontwait)) return std::nullopt;
    frames.push_back(std::move(first));
    while (frames.back().more()) {
      zmq::message_t next;
      (void)socket_.recv(next, zmq::recv_flags::none);
      frames.push_back(std::move(next));
    }
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return std::nullopt;
    throw;
  }
  Incoming in;
  in.identity = frames[0].to_string();
  in.frames = frames.size() - 1;
  if (frames.size() >= 2) {
    in.peer_address = frame_property(frames[1], "Peer-Address");
    in.key_id = frame_property(frames[1], "User-Id");
    in.connection = frame_property(frames[1], kConnectionProperty);
    in.first = std::move(frames[1]);
  }
  return in;
}

std::optional<Router::SendError> Router::send(const std::string& identity,
                                              const std::string& payload) {
  try {
    socket_.send(zmq::buffer(identity), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
    socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait);
  } catch (const zmq::error_t& e) {
    return SendError{e.num(), e.what()};
  }
  return std::nullopt;
}

void Router::set_linger(int ms) { socket_.set(zmq::sockopt::linger, ms); }

}  // namespace gripfarm
