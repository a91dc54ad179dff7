#include "coordinator/broker/router.hpp"

#include <cerrno>
#include <iostream>
#include <stdexcept>
#include <vector>

namespace gripfarm {

namespace {

/// A string property of a received frame (ZeroMQ metadata), "" when it has none.
std::string frame_property(const zmq::message_t& frame, const char* name) {
  const char* value = zmq_msg_gets(frame.handle(), name);
  return value == nullptr ? std::string() : std::string(value);
}

}  // namespace

Router::Router(RouterOptions options) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.set(zmq::sockopt::router_mandatory, 1);
  socket_.set(zmq::sockopt::sndhwm, 100000);
  socket_.set(zmq::sockopt::rcvhwm, 100000);
  // libzmq drops the connection of a peer sending more than this; the tighter application
  // limit (max_message_bytes) is checked on every payload and logged.
  socket_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(2 * options.max_message_bytes + 65536));
  if (!options.curve) return;
  if (options.allow_list.empty())
    throw std::invalid_argument("--key needs --allow FILE: the workers' public keys");
  zap_ = std::make_unique<ZapAuthenticator>(
      context_, &socket_, options.allow_list,
      std::vector<std::string>{options.curve->own.public_key},
      [](const std::string& text) { std::cerr << "gripfarm coordinator: " + text + "\n"; });
  apply_server_security(socket_, *options.curve);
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
