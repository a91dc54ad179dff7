#include "worker/service/worker_service.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <memory>
#include <optional>
#include <thread>

#include <zmq.hpp>

#include "worker/service/evaluation_slots.hpp"
#include "worker/service/handshake_monitor.hpp"
#include "worker/service/result_messages.hpp"
#include "worker/service/worker_log.hpp"

namespace gripfarm {

namespace {

using Clock = std::chrono::steady_clock;

/// CURVE handshakes the coordinator closes in a row (no ZAP answer, e.g. another server key)
/// before the worker gives up as refused: libzmq retries within milliseconds, so a silence
/// period holds several, while a network break fails to connect instead.
constexpr int kHandshakeFailuresToGiveUp = 3;

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

class Worker {
 public:
  Worker(const WorkerOptions& options, const std::atomic<bool>& stop)
      : options_(options),
        stop_(stop),
        slots_(options.slots, [this](const Message& message) { send(message); }) {
    heartbeat_ = options.heartbeat;
    liveness_ = options.liveness;
    max_message_bytes_ = options.max_message_bytes;
  }

  int run() {
    if (options_.await_endpoint) {
      open_socket();  // ZeroMQ starts its I/O thread here, while the coordinator starts up
      std::optional<std::string> endpoint = options_.await_endpoint();
      if (!endpoint || stop_) return 0;
      options_.endpoint = std::move(*endpoint);
      dial();
    } else {
      connect();
    }
    auto backoff = options_.reconnect_initial;
    while (!stop_ && !exit_code_) {
      poll_once();
      if (stop_ || exit_code_) break;
      if (finished_) {
        idle_after_finished();
        continue;
      }
      const auto now = Clock::now();
      if (now - last_heard_ > heartbeat_ * liveness_) {
        // Paranoid Pirate worker: the coordinator went silent; drop its work and reconnect.
        // Silent because every CURVE handshake failed: say why, and give up once it repeats.
        const std::optional<HandshakeFailure> failure =
            monitor_ ? monitor_->last_failure() : std::nullopt;
        if (failure && monitor_->failures_in_a_row() >= kHandshakeFailuresToGiveUp) {
          log(describe_handshake_failure(*failure, *options_.curve, options_.endpoint) + "; " +
              std::to_string(monitor_->failures_in_a_row()) +
              " handshakes failed in a row: exiting with status " +
              std::to_string(kRefusedExitCode));
          exit_code_ = kRefusedExitCode;
          break;
        }
        log((failure ? describe_handshake_failure(*failure, *options_.curve, options_.endpoint)
                     : "coordinator silent for " + std::to_string(liveness_) + " heartbeats") +
            "; reconnecting in " + std::to_string(backoff.count()) + " ms");
        drop_all_work();
        close_socket();
        const auto until = Clock::now() + backoff;
        while (!stop_ && Clock::now() < until)
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        backoff = std::min(backoff * 2, options_.reconnect_max);
        if (stop_) break;
        connect();
        continue;
      }
      if (heard_since_connect_) backoff = options_.reconnect_initial;
      if (now - last_sent_ >= heartbeat_) send(HeartbeatMsg{});
    }
    if (exit_code_) return *exit_code_;  // refused, or finished: the coordinator forgot us
    if (socket_) send(ByeMsg{});
    return 0;
  }

 private:
  static void log(const std::string& text) { worker_log(text); }

  /// Stops the handshake monitor first: libzmq needs it stopped before its socket closes.
  void close_socket() {
    monitor_.reset();
    socket_.reset();
  }

  /// A fresh socket, then the connection and the hello.
  void connect() {
    open_socket();
    dial();
  }

  void open_socket() {
    close_socket();
    socket_ = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::dealer);
    socket_->set(zmq::sockopt::linger, 0);
    socket_->set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(options_.max_message_bytes));
    // Retry soon when the coordinator is not there yet (libzmq doubles it up to the maximum).
    socket_->set(zmq::sockopt::reconnect_ivl, 10);
    socket_->set(zmq::sockopt::reconnect_ivl_max, 2000);
    if (options_.curve) {
      apply_client_security(*socket_, *options_.curve);
      monitor_ = std::make_unique<HandshakeMonitor>(context_, *socket_);
    }
  }

  /// Connects the open socket to options_.endpoint and says hello.
  void dial() {
    if (is_ipv6_endpoint(options_.endpoint)) socket_->set(zmq::sockopt::ipv6, 1);
    try {
      socket_->connect(options_.endpoint);
    } catch (const zmq::error_t& e) {
      // SIGTERM while connecting (e.g. idling after a finished run): stop as from any other wait.
      if (e.num() == EINTR && stop_) {
        close_socket();
        return;
      }
      throw std::runtime_error("--connect " + options_.endpoint + ": " + e.what());
    }
    last_heard_ = Clock::now();
    heard_since_connect_ = false;
    send(hello());
  }

  HelloMsg hello() const {
    HelloMsg h{host_name(), static_cast<long long>(::getpid()), options_.slots};
    if (!options_.test_physics.empty()) h.build->physics = options_.test_physics;
    return h;
  }

  /// After `finished`: calls again after the heartbeat period, doubling up to
  /// finished_backoff_max, quietly, until a coordinator welcomes it (back to serving) or refuses
  /// it. Each call waits liveness x heartbeat for an answer.
  void idle_after_finished() {
    auto backoff = heartbeat_;
    while (!stop_ && !exit_code_) {
      close_socket();
      const auto until = Clock::now() + backoff;
      while (!stop_ && Clock::now() < until)
        std::this_thread::sleep_for(
            std::min<Clock::duration>(until - Clock::now(), std::chrono::milliseconds(20)));
      if (stop_) return;
      backoff = std::min(backoff * 2, std::max(options_.finished_backoff_max, heartbeat_));
      connect();
      const auto answer_by = Clock::now() + heartbeat_ * liveness_;
      while (!stop_ && Clock::now() < answer_by) {
        std::vector<zmq::pollitem_t> items{{static_cast<void*>(*socket_), 0, ZMQ_POLLIN, 0}};
        try {
          zmq::poll(items, std::chrono::milliseconds(20));
        } catch (const zmq::error_t& e) {
          if (e.num() != EINTR) throw;
        }
        if (!(items[0].revents & ZMQ_POLLIN)) continue;
        zmq::message_t part;
        if (!socket_->recv(part, zmq::recv_flags::dontwait) || part.more()) continue;
        Message m;
        try {
          m = decode(part.to_string_view(), max_message_bytes_);
        } catch (const ProtocolError&) {
          continue;
        }
        if (std::holds_alternative<FinishedMsg>(m)) break;  // still over: keep idling
        if (const auto* w = std::get_if<WelcomeMsg>(&m)) {
          log("a coordinator welcomed us again (run " + w->run_id + "); serving");
          finished_ = false;
          last_heard_ = Clock::now();
          heard_since_connect_ = true;
          handle(m);
          return;
        }
        if (std::holds_alternative<RefusedMsg>(m)) {
          handle(m);
          return;
        }
      }
    }
  }

  void send(const Message& message) { send_payload(encode(message)); }

  void send_payload(const std::string& payload) {
    try {
      socket_->send(zmq::buffer(payload), zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      log(std::string("send failed: ") + e.what());
    }
    last_sent_ = Clock::now();
  }

  /// Waits for the socket or a child, up to the next timer, then handles everything ready.
  void poll_once() {
    std::vector<zmq::pollitem_t> items;
    items.push_back({static_cast<void*>(*socket_), 0, ZMQ_POLLIN, 0});
    for (std::size_t i = 0; i < slots_.size(); ++i)
      items.push_back({nullptr, slots_.output_fd(i), ZMQ_POLLIN, 0});
    try {
      zmq::poll(items, next_timeout());
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      return;
    }
    if (monitor_) {
      monitor_->drain();
      if (monitor_->refused_by_coordinator()) {  // its ZAP handler said no: definitive
        log(describe_handshake_failure(*monitor_->last_failure(), *options_.curve,
                                       options_.endpoint) +
            "; exiting with status " + std::to_string(kRefusedExitCode));
        drop_all_work();
        exit_code_ = kRefusedExitCode;
        return;
      }
    }
    if (items[0].revents & ZMQ_POLLIN) receive_all();
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      if (items[i + 1].revents & (ZMQ_POLLIN | ZMQ_POLLERR)) slots_.collect(i);
    }
    slots_.check_deadlines();
    slots_.feed();
    flush_results();
  }

  std::chrono::milliseconds next_timeout() const { return slots_.next_timeout(heartbeat_ / 2); }

  void receive_all() {
    while (true) {
      std::vector<zmq::message_t> parts;
      zmq::message_t part;
      try {
        if (!socket_->recv(part, zmq::recv_flags::dontwait)) return;
        parts.push_back(std::move(part));
        while (parts.back().more()) {
          zmq::message_t next;
          (void)socket_->recv(next, zmq::recv_flags::none);
          parts.push_back(std::move(next));
        }
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) return;
        throw;
      }
      last_heard_ = Clock::now();
      heard_since_connect_ = true;
      if (parts.size() != 1) {
        log("dropped message: expected 1 frame, got " + std::to_string(parts.size()));
        continue;
      }
      try {
        handle(decode(parts[0].to_string_view(), max_message_bytes_));
      } catch (const ProtocolError& e) {
        log(std::string("dropped message: ") + e.what());
      }
    }
  }

  void handle(const Message& message) {
    if (const auto* w = std::get_if<WelcomeMsg>(&message)) {
      heartbeat_ = std::chrono::milliseconds(w->heartbeat_ms);
      liveness_ = w->liveness;
      max_message_bytes_ = std::min<std::size_t>(options_.max_message_bytes, w->max_message_bytes);
      if (options_.max_message_bytes < w->max_message_bytes) {
        log("--max-message-bytes " + std::to_string(options_.max_message_bytes) +
            " is below the coordinator's " + std::to_string(w->max_message_bytes) +
            ": larger jobs messages from it will be dropped");
      }
      run_id_ = w->run_id;
      incarnation_ = w->incarnation;
      if (options_.verbose) log("joined run " + w->run_id);
    } else if (const auto* j = std::get_if<JobsMsg>(&message)) {
      slots_.accept(*j);
    } else if (std::holds_alternative<ReconnectMsg>(message)) {
      log("coordinator does not know us; saying hello again");
      drop_all_work();
      send(hello());
    } else if (const auto* r = std::get_if<RefusedMsg>(&message)) {
      log("refused by the coordinator: " + r->reason + "; exiting with status " +
          std::to_string(kRefusedExitCode));
      drop_all_work();
      exit_code_ = kRefusedExitCode;
    } else if (const auto* f = std::get_if<FinishedMsg>(&message)) {
      drop_all_work();
      if (options_.exit_when_finished) {
        if (options_.verbose) log("run " + f->run_id + " finished; exiting");
        exit_code_ = 0;
      } else if (!finished_) {
        log("run " + f->run_id + " finished; idling (calling again after " +
            std::to_string(heartbeat_.count()) + " ms, doubling up to " +
            std::to_string(std::max(options_.finished_backoff_max, heartbeat_).count()) +
            " ms, without logging)");
      }
      finished_ = !options_.exit_when_finished;
    } else if (!std::holds_alternative<HeartbeatMsg>(message)) {
      log("dropped message: unexpected type " + message_type(message));
    }
  }

  void flush_results() {
    SlotAnswers answers = slots_.take_answers();
    if (!answers.results.empty()) {
      PackedResults packed =
          pack_results(std::move(answers.results), max_message_bytes_, run_id_, incarnation_);
      for (auto& refused : packed.refused) {
        log("job " + std::to_string(refused.job_ids.front()) + ": " + refused.detail +
            "; answering it as an error");
        answers.rejects.push_back(std::move(refused));
      }
      for (const auto& payload : packed.payloads) send_payload(payload);
    }
    for (auto& r : answers.rejects) send(r);
  }

  void drop_all_work() { slots_.drop_all_work(); }

  WorkerOptions options_;
  const std::atomic<bool>& stop_;
  zmq::context_t context_{1};
  std::unique_ptr<zmq::socket_t> socket_;
  std::unique_ptr<HandshakeMonitor> monitor_;  ///< with CURVE; declared after socket_: closed first
  EvaluationSlots slots_;
  std::chrono::milliseconds heartbeat_{1000};
  int liveness_{3};
  std::size_t max_message_bytes_{kDefaultMaxMessageBytes};
  std::string run_id_;            ///< the welcome's: every results message names the run it answers
  std::uint64_t incarnation_{0};  ///< the welcome's: and the hello it answers
  Clock::time_point last_heard_{}, last_sent_{};
  bool heard_since_connect_{false};
  bool finished_{false};          ///< the coordinator said the run is over: idle
  std::optional<int> exit_code_;  ///< set when the worker must return (refused, finished)
};

}  // namespace

int run_worker(const WorkerOptions& options, const std::atomic<bool>& stop) {
  if (options.slots < 1)
    throw std::runtime_error("--slots " + std::to_string(options.slots) + ": must be >= 1");
  if (options.endpoint.empty() && !options.await_endpoint)
    throw std::runtime_error("--connect: endpoint required");
  Worker worker(options, stop);
  return worker.run();
}

}  // namespace gripfarm
