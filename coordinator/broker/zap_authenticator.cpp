#include "coordinator/broker/zap_authenticator.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "common/curve_keys.hpp"

namespace gripfarm {

namespace {

using Clock = std::chrono::steady_clock;

constexpr auto kRecheckEvery = std::chrono::seconds(1);
constexpr auto kLogEvery = std::chrono::seconds(10);
constexpr const char* kMonitorEndpoint = "inproc://gripfarm.zap.monitor";

std::string frame_text(const zmq::message_t& m) { return m.to_string(); }

/// The numeric address of a TCP peer (as ZeroMQ's "Peer-Address" writes it), "" for any other
/// kind of descriptor (ipc, or one already closed).
std::string peer_address_of(int fd) {
  sockaddr_storage peer{};
  socklen_t length = sizeof peer;
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &length) != 0) return "";
  char text[INET6_ADDRSTRLEN] = "";
  if (peer.ss_family == AF_INET) {
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&peer)->sin_addr, text, sizeof text);
  } else if (peer.ss_family == AF_INET6) {
    ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&peer)->sin6_addr, text, sizeof text);
  }
  return text;
}

/// RFC 27's metadata frame (ZMTP property encoding) holding one property.
std::string metadata_frame(const std::string& name, const std::string& value) {
  const auto n = static_cast<std::uint32_t>(value.size());
  const char length[4] = {static_cast<char>(n >> 24), static_cast<char>(n >> 16),
                          static_cast<char>(n >> 8), static_cast<char>(n)};
  std::string out;
  out.push_back(static_cast<char>(name.size()));
  out.append(name).append(length, sizeof length).append(value);
  return out;
}

}  // namespace

ZapAuthenticator::ZapAuthenticator(zmq::context_t& context, zmq::socket_t* watched,
                                   std::string allow_list_path,
                                   std::vector<std::string> always_allowed, Logger log,
                                   ConnectionLimits limits)
    : path_(std::move(allow_list_path)),
      log_(std::move(log)),
      handler_(context, zmq::socket_type::rep),
      monitor_(context, zmq::socket_type::pair),
      connections_(limits),
      refusal_log_("connections", log_),
      connection_log_("connections", log_) {
  for (auto& k : always_allowed) always_.insert(std::move(k));
  if (!path_.empty()) reload_if_changed(/*force=*/true);  // throws for a bad list: nothing bound
  handler_.set(zmq::sockopt::linger, 0);
  monitor_.set(zmq::sockopt::linger, 0);
  try {
    handler_.bind("inproc://zeromq.zap.01");
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(std::string("cannot bind the ZAP handler: ") + e.what());
  }
  if (watched != nullptr) {
    const int events = ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
                       ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED;
    if (zmq_socket_monitor(static_cast<void*>(*watched), kMonitorEndpoint, events) == 0) {
      monitor_.connect(kMonitorEndpoint);
      monitoring_ = true;
      watched_ = watched;
    }
  }
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);  // without it, stopping waits out a poll
  thread_ = std::thread([this] { serve(); });
}

ZapAuthenticator::~ZapAuthenticator() {
  // The watched socket stops sending events first (from its own thread, as it started): an event
  // libzmq 4.3 sends after our end of the monitor is closed is never freed (LeakSanitizer saw its
  // 85-byte address frame when the socket closed after this thread had gone).
  if (watched_ != nullptr) (void)zmq_socket_monitor(static_cast<void*>(*watched_), nullptr, 0);
  stop_ = true;
  if (wake_fd_ >= 0) {
    const std::uint64_t one = 1;
    (void)!::write(wake_fd_, &one, sizeof one);
  }
  if (thread_.joinable()) thread_.join();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

void ZapAuthenticator::deny(const std::string& z85_key) {
  std::lock_guard lock(mutex_);
  denied_.insert(z85_key);
}

bool ZapAuthenticator::admits(const std::string& z85_key) const {
  std::lock_guard lock(mutex_);
  return !denied_.contains(z85_key) && (allowed_.contains(z85_key) || always_.contains(z85_key));
}

ZapAuthenticator::Counters ZapAuthenticator::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

void ZapAuthenticator::serve() {
  std::vector<zmq::pollitem_t> items{{static_cast<void*>(handler_), 0, ZMQ_POLLIN, 0}};
  if (monitoring_) items.push_back({static_cast<void*>(monitor_), 0, ZMQ_POLLIN, 0});
  // Last, so the indices above stay; readable once the destructor asks the thread to stop.
  if (wake_fd_ >= 0) items.push_back({nullptr, wake_fd_, ZMQ_POLLIN, 0});
  while (!stop_) {
    try {
      zmq::poll(items, std::chrono::milliseconds(100));
      if (items[0].revents & ZMQ_POLLIN) handle_request();
      if (monitoring_ && (items[1].revents & ZMQ_POLLIN)) handle_monitor_events();
      if (Clock::now() - last_check_ >= kRecheckEvery) {
        reload_if_changed(false);
        refusal_log_.flush(Clock::now());
        connection_log_.flush(Clock::now());
      }
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) break;
      if (e.num() != EINTR) log_(std::string("ZAP handler: ") + e.what());
    }
  }
  if (monitoring_) monitor_.close();
  handler_.close();
}

void ZapAuthenticator::reload_if_changed(bool force) {
  last_check_ = Clock::now();
  if (path_.empty()) return;
  struct stat st {};
  FileStamp stamp;
  if (::stat(path_.c_str(), &st) == 0) {
    stamp = {static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec,
             static_cast<long long>(st.st_size), static_cast<long long>(st.st_ino)};
  }
  if (!force && stamp == stamp_) return;
  std::vector<std::string> keys;
  try {
    keys = read_allow_list(path_);
  } catch (const CurveKeyError& e) {
    if (force) throw;
    stamp_ = stamp;  // log once per change, not every second
    log_(std::string("allow-list not reloaded, keeping the previous one: ") + e.what());
    return;
  }
  std::lock_guard lock(mutex_);
  stamp_ = stamp;
  allowed_ = std::set<std::string>(keys.begin(), keys.end());
  if (!force) {
    ++counters_.reloads;
    log_("allow-list " + path_ + " reloaded: " + std::to_string(allowed_.size()) + " key(s)");
  }
}

void ZapAuthenticator::answer(const zmq::message_t& request_id, bool ok, const std::string& why,
                              const std::string& user_id) {
  handler_.send(zmq::str_buffer("1.0"), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(request_id.data(), request_id.size()), zmq::send_flags::sndmore);
  handler_.send(ok ? zmq::str_buffer("200") : zmq::str_buffer("400"), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(ok ? std::string("OK") : why), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(ok ? user_id : std::string()), zmq::send_flags::sndmore);
  // The connection's name, chosen here: a peer sets its ROUTER routing id itself
  // (ZMQ_ROUTING_ID), so a ban on that could fall on an honest worker that takes the id later.
  std::string connection = "c";
  connection += std::to_string(++next_connection_);
  const std::string metadata = ok ? metadata_frame(kConnectionProperty, connection) : "";
  handler_.send(zmq::buffer(metadata), zmq::send_flags::none);
}

void ZapAuthenticator::handle_request() {
  std::vector<zmq::message_t> frames;
  while (true) {
    zmq::message_t frame;
    if (!handler_.recv(frame, zmq::recv_flags::none)) return;
    const bool more = frame.more();
    frames.push_back(std::move(frame));
    if (!more) break;
  }
  // RFC 27: version, request id, domain, address, routing id, mechanism, credentials...
  if (frames.size() < 6 || frame_text(frames[0]) != "1.0") {
    log_("ZAP handler: malformed request ignored");
    // A REP socket must answer before it can receive again.
    const zmq::message_t none;
    answer(frames.size() > 1 ? frames[1] : none, false, "malformed request", "");
    return;
  }
  const std::string address = frame_text(frames[3]);
  const std::string mechanism = frame_text(frames[5]);
  reload_if_changed(false);  // a key just added is honoured at once
  std::string key, why;
  bool ok = false;
  if (path_.empty()) {  // keyless: who the peer is cannot be known, only its connection
    ok = mechanism == "NULL";
    if (!ok) why = "mechanism " + mechanism + " (this coordinator has no keys)";
  } else if (mechanism != "CURVE" || frames.size() < 7) {
    why = "mechanism " + mechanism + " (only CURVE is accepted)";
  } else {
    key = z85_of_binary_key(frames[6].data(), frames[6].size());
    std::lock_guard lock(mutex_);
    if (denied_.contains(key)) {
      why = "key denied for the rest of the run (its results failed the plausibility check)";
    } else if (allowed_.contains(key) || always_.contains(key)) {
      ok = true;
    } else {
      why = "key not in the allow-list " + path_;
    }
  }
  {
    std::lock_guard lock(mutex_);
    if (ok) ++counters_.accepted;
  }
  if (!ok) note_refusal(key, address, why);
  answer(frames[1], ok, why, key);  // User-Id: the CURVE key, "" without
}

void ZapAuthenticator::note_refusal(const std::string& key, const std::string& address,
                                    const std::string& why) {
  {
    std::lock_guard lock(mutex_);
    ++counters_.refused;
  }
  // Per address, not per key: a peer can make a new key for every attempt.
  refusal_log_.line(address,
                    "refused a connection from " + address + " with key " +
                        (key.empty() ? std::string("(none)")
                                     : key + " [" + short_key_id(key) + "]") +
                        ": " + why,
                    Clock::now());
}

void ZapAuthenticator::handle_monitor_events() {
  // Every event waiting, read before any is acted on: a descriptor accepted and already closed
  // (its number maybe reused since) must not be shut down.
  struct Event {
    std::uint16_t id{0};
    std::uint32_t value{0};
    std::string address;
  };
  std::vector<Event> events;
  for (int budget = 0; budget < 100000; ++budget) {
    zmq::message_t event, address;
    if (!monitor_.recv(event, zmq::recv_flags::dontwait)) break;
    if (event.more()) (void)monitor_.recv(address, zmq::recv_flags::none);
    if (event.size() < 6) continue;
    Event e;
    std::memcpy(&e.id, event.data(), sizeof e.id);
    std::memcpy(&e.value, static_cast<const char*>(event.data()) + 2, sizeof e.value);
    e.address = address.to_string();
    events.push_back(std::move(e));
  }
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    const int fd = static_cast<int>(e.value);
    if (e.id == ZMQ_EVENT_ACCEPTED) {
      bool closed_already = false;
      for (std::size_t j = i + 1; j < events.size() && !closed_already; ++j)
        closed_already = events[j].id == ZMQ_EVENT_DISCONNECTED && events[j].value == e.value;
      on_accepted(fd, closed_already);
    } else if (e.id == ZMQ_EVENT_DISCONNECTED) {
      connections_.closed(fd);
      refused_fds_.erase(fd);
    } else {
      // libzmq reports a failed handshake just before the disconnection of its descriptor: one
      // of the connections refused here is not news.
      const bool ours = i + 1 < events.size() && events[i + 1].id == ZMQ_EVENT_DISCONNECTED &&
                        refused_fds_.contains(static_cast<int>(events[i + 1].value));
      if (!ours && !path_.empty()) note_failed_handshake(e.id, e.value, e.address);
    }
  }
  std::lock_guard lock(mutex_);
  counters_.connections_open = connections_.open();
}

void ZapAuthenticator::on_accepted(int fd, bool closed_already) {
  const std::string address = closed_already ? std::string() : peer_address_of(fd);
  const ConnectionTable::Verdict verdict = connections_.accepted(fd, address);
  if (verdict == ConnectionTable::Verdict::admitted || closed_already) return;
  // libzmq owns the descriptor: shutting it down (not closing it) makes libzmq see the peer
  // leave and close it itself, before the peer's greeting or handshake costs anything.
  ::shutdown(fd, SHUT_RDWR);
  refused_fds_.insert(fd);
  {
    std::lock_guard lock(mutex_);
    ++counters_.connections_refused;
  }
  const ConnectionLimits& limits = connections_.limits();
  const std::string why =
      verdict == ConnectionTable::Verdict::too_many_from_address
          ? std::to_string(limits.per_address) +
                " connections from it are open (--max-connections-per-address)"
          : std::to_string(limits.total) +
                " connections are open, all the file descriptors allow with a reserve for the "
                "run directory";
  // Refusals for the descriptor limit are one story whatever the address: one line per period.
  connection_log_.line(
      verdict == ConnectionTable::Verdict::too_many_in_all ? "any address" : address,
      "refused a connection from " + address + ": " + why, Clock::now());
}

void ZapAuthenticator::note_failed_handshake(std::uint16_t id, std::uint32_t value,
                                             const std::string& endpoint) {
  {
    std::lock_guard lock(mutex_);
    ++counters_.failed_handshakes;
  }
  const auto now = Clock::now();
  ++handshakes_unlogged_;
  if (now - last_handshake_log_ < kLogEvery && last_handshake_log_ != Clock::time_point{}) return;
  char code[16];
  std::snprintf(code, sizeof code, "0x%08x", value);
  log_("a peer failed the CURVE handshake on " + endpoint + " (" +
       (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL
            ? std::string("protocol error ") + code
            : std::string("error ") + std::strerror(static_cast<int>(value))) +
       ": a client without keys, or with another server key" +
       (handshakes_unlogged_ > 1
            ? "; " + std::to_string(handshakes_unlogged_) + " such failures since the last line"
            : std::string()) +
       ")");
  last_handshake_log_ = now;
  handshakes_unlogged_ = 0;
}

}  // namespace gripfarm
