#include "coordinator/broker/zap_authenticator.hpp"

#include <sys/stat.h>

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

}  // namespace

ZapAuthenticator::ZapAuthenticator(zmq::context_t& context, zmq::socket_t* watched,
                                   std::string allow_list_path,
                                   std::vector<std::string> always_allowed, Logger log)
    : path_(std::move(allow_list_path)),
      log_(std::move(log)),
      handler_(context, zmq::socket_type::rep),
      monitor_(context, zmq::socket_type::pair) {
  for (auto& k : always_allowed) always_.insert(std::move(k));
  reload_if_changed(/*force=*/true);  // throws for a bad list: nothing is bound yet
  handler_.set(zmq::sockopt::linger, 0);
  monitor_.set(zmq::sockopt::linger, 0);
  try {
    handler_.bind("inproc://zeromq.zap.01");
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(std::string("cannot bind the ZAP handler: ") + e.what());
  }
  if (watched != nullptr) {
    const int events = ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL;
    if (zmq_socket_monitor(static_cast<void*>(*watched), kMonitorEndpoint, events) == 0) {
      monitor_.connect(kMonitorEndpoint);
      monitoring_ = true;
    }
  }
  thread_ = std::thread([this] { serve(); });
}

ZapAuthenticator::~ZapAuthenticator() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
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
  while (!stop_) {
    try {
      zmq::poll(items, std::chrono::milliseconds(100));
      if (items[0].revents & ZMQ_POLLIN) handle_request();
      if (monitoring_ && (items[1].revents & ZMQ_POLLIN)) handle_monitor_event();
      if (Clock::now() - last_check_ >= kRecheckEvery) reload_if_changed(false);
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
    handler_.send(zmq::str_buffer("1.0"), zmq::send_flags::sndmore);
    handler_.send(
        frames.size() > 1 ? zmq::buffer(frames[1].data(), frames[1].size()) : zmq::const_buffer{},
        zmq::send_flags::sndmore);
    handler_.send(zmq::str_buffer("500"), zmq::send_flags::sndmore);
    handler_.send(zmq::str_buffer("malformed request"), zmq::send_flags::sndmore);
    handler_.send(zmq::const_buffer{}, zmq::send_flags::sndmore);
    handler_.send(zmq::const_buffer{}, zmq::send_flags::none);
    return;
  }
  const std::string address = frame_text(frames[3]);
  const std::string mechanism = frame_text(frames[5]);
  reload_if_changed(false);  // a key just added is honoured at once
  std::string key, why;
  bool ok = false;
  if (mechanism != "CURVE" || frames.size() < 7) {
    why = "mechanism " + mechanism + " (only CURVE is accepted)";
  } else {
    key = z85_of_binary_key(frames[6].data(), frames[6].size());
    std::lock_guard lock(mutex_);
    if (denied_.contains(key)) {
      why = "key denied for the rest of the run (its results failed the plausibility check)";
    } else if (allowed_.contains(key) || always_.contains(key)) {
      ok = true;
      ++counters_.accepted;
    } else {
      why = "key not in the allow-list " + path_;
    }
  }
  if (!ok) note_refusal(key, address, why);
  handler_.send(zmq::str_buffer("1.0"), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(frames[1].data(), frames[1].size()), zmq::send_flags::sndmore);
  handler_.send(ok ? zmq::str_buffer("200") : zmq::str_buffer("400"), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(ok ? std::string("OK") : why), zmq::send_flags::sndmore);
  handler_.send(zmq::buffer(ok ? key : std::string()), zmq::send_flags::sndmore);  // User-Id
  handler_.send(zmq::const_buffer{}, zmq::send_flags::none);                       // metadata
}

void ZapAuthenticator::note_refusal(const std::string& key, const std::string& address,
                                    const std::string& why) {
  const auto now = Clock::now();
  {
    std::lock_guard lock(mutex_);
    ++counters_.refused;
  }
  auto& [last, unlogged] = refusal_log_[key];
  if (unlogged > 0 && now - last < kLogEvery) {
    ++unlogged;
    return;
  }
  const std::string repeats =
      unlogged > 1 ? " (" + std::to_string(unlogged - 1) + " more refusals since the last line)"
                   : "";
  last = now;
  unlogged = 1;
  log_("refused a connection from " + address + " with key " +
       (key.empty() ? std::string("(none)") : key + " [" + short_key_id(key) + "]") + ": " + why +
       repeats);
}

void ZapAuthenticator::handle_monitor_event() {
  zmq::message_t event, address;
  if (!monitor_.recv(event, zmq::recv_flags::dontwait)) return;
  if (event.more()) (void)monitor_.recv(address, zmq::recv_flags::none);
  if (event.size() < 6) return;
  std::uint16_t id = 0;
  std::uint32_t value = 0;
  std::memcpy(&id, event.data(), sizeof id);
  std::memcpy(&value, static_cast<const char*>(event.data()) + 2, sizeof value);
  {
    std::lock_guard lock(mutex_);
    ++counters_.failed_handshakes;
  }
  const auto now = Clock::now();
  ++handshakes_unlogged_;
  if (now - last_handshake_log_ < kLogEvery && last_handshake_log_ != Clock::time_point{}) return;
  char code[16];
  std::snprintf(code, sizeof code, "0x%08x", value);
  log_("a peer failed the CURVE handshake on " + address.to_string() + " (" +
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
