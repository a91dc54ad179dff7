#pragma once
// A worker double speaking the protocol by hand over a real DEALER: it evaluates the sphere
// itself, so a test decides what it answers, when, and whether at all.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "common/objectives.hpp"
#include "common/protocol.hpp"

namespace gripfarm::test {

using namespace std::chrono_literals;

class FakeWorker {
 public:
  explicit FakeWorker(const std::string& endpoint) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.connect(endpoint);
  }
  void send_raw(const std::string& payload) {
    socket_.send(zmq::buffer(payload), zmq::send_flags::none);
  }
  void send(const Message& m) { send_raw(encode(m)); }
  void send_two_frames() {
    socket_.send(zmq::str_buffer("{}"), zmq::send_flags::sndmore);
    socket_.send(zmq::str_buffer("{}"), zmq::send_flags::none);
  }
  /// The next valid message within `timeout`.
  std::optional<Message> receive(std::chrono::milliseconds timeout) {
    std::vector<zmq::pollitem_t> items{{static_cast<void*>(socket_), 0, ZMQ_POLLIN, 0}};
    if (zmq::poll(items, timeout) <= 0) return std::nullopt;
    zmq::message_t msg;
    if (!socket_.recv(msg, zmq::recv_flags::dontwait)) return std::nullopt;
    return decode(msg.to_string_view());
  }
  std::optional<JobsMsg> wait_for_jobs(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      auto m = receive(100ms);
      if (m && std::holds_alternative<JobsMsg>(*m)) return std::get<JobsMsg>(*m);
    }
    return std::nullopt;
  }
  static ResultsMsg answer(const JobsMsg& jobs) {
    ResultsMsg out;
    for (const auto& job : jobs.jobs) {
      EvalResult r;
      r.penalised = false;
      r.reason = Reason::kNone;
      r.fitness = sphere(job.genes);
      out.results.push_back(JobResult{job.job_id, r});
    }
    return out;
  }

 private:
  zmq::context_t context_{1};
  zmq::socket_t socket_{context_, zmq::socket_type::dealer};
};

}  // namespace gripfarm::test
