#include "worker/service/worker_service.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <deque>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include <zmq.hpp>

#include "common/scenario.hpp"
#include "worker/service/eval_child.hpp"
#include "worker/service/result_messages.hpp"

namespace gripfarm {

namespace {

using Clock = std::chrono::steady_clock;

struct Task {
  std::uint64_t job_id{0};
  std::vector<double> genes;
  std::string scenario_hash;
  /// Run alone: it was in a batch whose child died or hung, so which task did it is unknown.
  bool isolate{false};
};

struct KnownScenario {
  Scenario scenario;
  std::string text;  ///< the document as sent to children
};

/// One evaluation slot: a child and the tasks it holds, in the order it runs them.
struct Slot {
  std::unique_ptr<EvalChild> child;
  std::deque<Task> running;
  Clock::time_point current_started;  ///< when running.front() started (at the latest)
};

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

class Worker {
 public:
  Worker(const WorkerOptions& options, const std::atomic<bool>& stop)
      : options_(options), stop_(stop), slots_(static_cast<std::size_t>(options.slots)) {
    heartbeat_ = options.heartbeat;
    liveness_ = options.liveness;
    max_message_bytes_ = options.max_message_bytes;
    for (auto& s : slots_) s.child = std::make_unique<EvalChild>();
  }

  int run() {
    connect();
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
        log("coordinator silent for " + std::to_string(liveness_) +
            " heartbeats; reconnecting in " + std::to_string(backoff.count()) + " ms");
        drop_all_work();
        socket_.reset();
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
  void log(const std::string& text) const {
    std::cerr << "gripfarm worker " << ::getpid() << ": " << text << std::endl;
  }

  void connect() {
    socket_ = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::dealer);
    socket_->set(zmq::sockopt::linger, 0);
    socket_->set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(options_.max_message_bytes));
    // Retry soon when the coordinator is not there yet (libzmq doubles it up to the maximum).
    socket_->set(zmq::sockopt::reconnect_ivl, 10);
    socket_->set(zmq::sockopt::reconnect_ivl_max, 2000);
    if (is_ipv6_endpoint(options_.endpoint)) socket_->set(zmq::sockopt::ipv6, 1);
    if (options_.curve) apply_client_security(*socket_, *options_.curve);
    try {
      socket_->connect(options_.endpoint);
    } catch (const zmq::error_t& e) {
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
      socket_.reset();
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
    for (auto& s : slots_)
      items.push_back({nullptr, s.child ? s.child->output_fd() : -1, ZMQ_POLLIN, 0});
    try {
      zmq::poll(items, next_timeout());
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      return;
    }
    if (items[0].revents & ZMQ_POLLIN) receive_all();
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      if (items[i + 1].revents & (ZMQ_POLLIN | ZMQ_POLLERR)) collect(slots_[i]);
    }
    check_deadlines();
    feed_slots();
    flush_results();
  }

  std::chrono::milliseconds next_timeout() const {
    auto wait = heartbeat_ / 2;
    const auto now = Clock::now();
    for (const auto& s : slots_) {
      if (s.running.empty()) continue;
      const auto deadline = s.current_started + limit_of(s.running.front());
      wait = std::min(wait, std::chrono::ceil<std::chrono::milliseconds>(
                                std::max(deadline - now, Clock::duration::zero())) +
                                std::chrono::milliseconds(1));
    }
    return std::max(wait, std::chrono::milliseconds(1));
  }

  Clock::duration limit_of(const Task& task) const {
    const auto it = scenarios_.find(task.scenario_hash);
    const double limit_s = it == scenarios_.end() ? 10.0 : it->second.scenario.timeout_s;
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limit_s));
  }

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
      if (options_.verbose) log("joined run " + w->run_id);
    } else if (const auto* j = std::get_if<JobsMsg>(&message)) {
      on_jobs(*j);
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

  void on_jobs(const JobsMsg& m) {
    std::vector<std::uint64_t> ids;
    for (const auto& job : m.jobs) ids.push_back(job.job_id);
    if (!scenarios_.contains(m.scenario_hash)) {
      if (!m.scenario) {
        send(RejectMsg{ids, "unknown_scenario", "send the scenario for hash " + m.scenario_hash});
        return;
      }
      try {
        Scenario s = parse_scenario(*m.scenario);
        const std::string actual = scenario_hash(s);
        if (actual != m.scenario_hash) {
          send(RejectMsg{ids, "bad_scenario",
                         "hash " + m.scenario_hash + " announced, document hashes to " + actual});
          return;
        }
        if (scenarios_.size() >= 4) scenarios_.erase(scenarios_.begin());
        std::string text = s.source.dump();
        scenarios_.emplace(m.scenario_hash, KnownScenario{std::move(s), std::move(text)});
      } catch (const std::exception& e) {
        send(RejectMsg{ids, "bad_scenario", e.what()});
        return;
      }
    }
    for (const auto& job : m.jobs) queue_.push_back(Task{job.job_id, job.genes, m.scenario_hash});
  }

  /// Hands queued tasks to idle children: a fair share each, never more than the pipe holds.
  void feed_slots() {
    for (auto& s : slots_) {
      if (queue_.empty()) return;
      if (!s.running.empty()) continue;
      if (!s.child) {
        try {
          s.child = std::make_unique<EvalChild>();
        } catch (const std::exception& e) {
          log(std::string("cannot start evaluation child: ") + e.what());
          continue;
        }
      }
      const std::string hash = queue_.front().scenario_hash;
      const auto known = scenarios_.find(hash);
      if (known == scenarios_.end()) {  // evicted meanwhile: ask again
        send(RejectMsg{{queue_.front().job_id}, "unknown_scenario", "evicted"});
        queue_.pop_front();
        continue;
      }
      if (s.child->scenario_hash() != hash) s.child->load_scenario(hash, known->second.text);
      const std::size_t share =
          std::max<std::size_t>(1, (queue_.size() + slots_.size() - 1) / slots_.size());
      std::vector<ChildTask> batch;
      std::size_t bytes = 0;
      const std::size_t limit = queue_.front().isolate ? 1 : share;
      while (!queue_.empty() && batch.size() < limit && queue_.front().scenario_hash == hash &&
             (batch.empty() || !queue_.front().isolate)) {
        ChildTask t{queue_.front().job_id, queue_.front().genes};
        bytes += EvalChild::encoded_size(t);
        if (!batch.empty() && bytes > EvalChild::kMaxPipeBytes) break;
        batch.push_back(std::move(t));
        s.running.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
      s.child->submit(batch);
      s.current_started = Clock::now();
    }
  }

  const KnownScenario* scenario_of(const Task& t) const {
    const auto it = scenarios_.find(t.scenario_hash);
    return it == scenarios_.end() ? nullptr : &it->second;
  }

  void add_penalty(const Task& t, Reason reason, double wall_s) {
    const KnownScenario* k = scenario_of(t);
    const double fitness = k == nullptr                 ? 40.0
                           : reason == Reason::kTimeout ? k->scenario.penalties.timeout
                                                        : k->scenario.penalties.crashed;
    EvalResult r = penalty_result(reason, fitness);
    r.wall_time_s = wall_s;
    outgoing_.push_back(JobResult{t.job_id, r});
  }

  void collect(Slot& s) {
    if (!s.child) return;
    std::vector<ChildOutput> outputs;
    const bool open = s.child->read_available(outputs);
    for (auto& o : outputs) {
      const auto it = std::find_if(s.running.begin(), s.running.end(),
                                   [&](const Task& t) { return t.job_id == o.job_id; });
      if (it == s.running.end()) continue;  // a task dropped on reconnect
      if (o.is_error) {
        rejects_.push_back(RejectMsg{{o.job_id}, "bad_job", o.error});
      } else {
        outgoing_.push_back(JobResult{o.job_id, std::move(o.result)});
      }
      s.running.erase(it);
      s.current_started = Clock::now();
    }
    if (!open) {
      const std::string how = s.child->kill_and_reap();
      if (s.running.size() == 1) {
        const double wall = std::chrono::duration<double>(Clock::now() - s.current_started).count();
        log("evaluation child " + std::to_string(s.child->pid()) + " died (" + how + ") on job " +
            std::to_string(s.running.front().job_id) + "; reporting crashed");
        add_penalty(s.running.front(), Reason::kCrashed, wall);
        s.running.pop_front();
      } else if (!s.running.empty()) {
        log("evaluation child " + std::to_string(s.child->pid()) + " died (" + how + ") with " +
            std::to_string(s.running.size()) + " jobs unanswered; running them one by one");
        isolate_running(s);
      }
      requeue_running(s);
      s.child.reset();
      restart_child(s);
    }
  }

  static void isolate_running(Slot& s) {
    for (auto& t : s.running) t.isolate = true;
  }

  void requeue_running(Slot& s) {
    while (!s.running.empty()) {
      queue_.push_front(std::move(s.running.back()));
      s.running.pop_back();
    }
  }

  void restart_child(Slot& s) {
    try {
      s.child = std::make_unique<EvalChild>();
    } catch (const std::exception& e) {
      log(std::string("cannot start evaluation child: ") + e.what());
    }
  }

  void check_deadlines() {
    const auto now = Clock::now();
    for (auto& s : slots_) {
      if (s.running.empty() || !s.child) continue;
      const Task& t = s.running.front();
      if (now - s.current_started < limit_of(t)) continue;
      // Collect what finished just before the limit, then kill the child's whole group.
      collect(s);
      if (s.running.empty() || !s.child || s.running.front().job_id != t.job_id) continue;
      const double wall = std::chrono::duration<double>(now - s.current_started).count();
      s.child->kill_and_reap();
      if (s.running.size() == 1) {
        log("job " + std::to_string(t.job_id) + " exceeded timeout_s; killed its child after " +
            std::to_string(wall) + " s");
        add_penalty(s.running.front(), Reason::kTimeout, wall);
        s.running.pop_front();
      } else {
        // Quick results are sent back in bulk, so any unanswered task of the batch may be the one.
        log("a batch of " + std::to_string(s.running.size()) +
            " jobs exceeded timeout_s; killed its child, running them one by one");
        isolate_running(s);
      }
      requeue_running(s);
      s.child.reset();
      restart_child(s);
    }
  }

  void flush_results() {
    if (!outgoing_.empty()) {
      PackedResults packed = pack_results(std::move(outgoing_), max_message_bytes_, run_id_);
      for (auto& refused : packed.refused) {
        log("job " + std::to_string(refused.job_ids.front()) + ": " + refused.detail +
            "; answering it as an error");
        rejects_.push_back(std::move(refused));
      }
      for (const auto& payload : packed.payloads) send_payload(payload);
    }
    outgoing_.clear();
    for (auto& r : rejects_) send(r);
    rejects_.clear();
  }

  /// Forgets every job of the current connection; busy children are killed and replaced.
  void drop_all_work() {
    queue_.clear();
    outgoing_.clear();
    rejects_.clear();
    for (auto& s : slots_) {
      if (s.running.empty()) continue;
      s.running.clear();
      s.child.reset();
      restart_child(s);
    }
  }

  WorkerOptions options_;
  const std::atomic<bool>& stop_;
  zmq::context_t context_{1};
  std::unique_ptr<zmq::socket_t> socket_;
  std::vector<Slot> slots_;
  std::deque<Task> queue_;
  std::vector<JobResult> outgoing_;
  std::vector<RejectMsg> rejects_;
  std::map<std::string, KnownScenario> scenarios_;
  std::chrono::milliseconds heartbeat_{1000};
  int liveness_{3};
  std::size_t max_message_bytes_{kDefaultMaxMessageBytes};
  std::string run_id_;  ///< the welcome's: every results message names the run it answers
  Clock::time_point last_heard_{}, last_sent_{};
  bool heard_since_connect_{false};
  bool finished_{false};          ///< the coordinator said the run is over: idle
  std::optional<int> exit_code_;  ///< set when the worker must return (refused, finished)
};

}  // namespace

int run_worker(const WorkerOptions& options, const std::atomic<bool>& stop) {
  if (options.slots < 1)
    throw std::runtime_error("--slots " + std::to_string(options.slots) + ": must be >= 1");
  if (options.endpoint.empty()) throw std::runtime_error("--connect: endpoint required");
  Worker worker(options, stop);
  return worker.run();
}

}  // namespace gripfarm
