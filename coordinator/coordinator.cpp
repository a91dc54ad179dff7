#include "coordinator/coordinator.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <string_view>

#include "coordinator/broker/dispatcher.hpp"
#include "coordinator/broker/gatekeeper.hpp"
#include "coordinator/broker/membership.hpp"
#include "coordinator/broker/result_intake.hpp"
#include "coordinator/broker/router.hpp"
#include "coordinator/broker/worker_pool.hpp"
#include "coordinator/checked_options.hpp"
#include "coordinator/run/design_feed.hpp"
#include "coordinator/run/job_table.hpp"
#include "coordinator/run/run_ledger.hpp"
#include "coordinator/run_view.hpp"

// The coordinator is the run record (coordinator/run/: the jobs, the optimiser's feed, the run
// directory) and the broker (coordinator/broker/: the socket, the workers, dispatch, answers),
// wired together here around one loop. docs/architecture.md draws the parts and their seam.

namespace gripfarm {

class Coordinator::Impl {
 public:
  Impl(Scenario scenario, CoordinatorOptions options, std::unique_ptr<Optimizer> optimizer)
      : scenario_(std::move(scenario)),
        options_(checked(std::move(options), optimizer)),
        optimizer_(std::move(optimizer)),
        hash_v1_(scenario_hash_for_protocol(scenario_, 1)),
        cache_(std::max<std::size_t>(options_.cache_designs, 1)),
        ledger_(scenario_,
                LedgerOptions{options_.run_dir, options_.resume, options_.repair,
                              options_.checkpoint_s},
                [this](const std::string& text) { log(text); }),
        dispatcher_(checked_policy(scenario_, options_)),
        // CURVE and its ZAP handler before the bind: libzmq lets every client in while none is
        // bound.
        router_(RouterOptions{options_.max_message_bytes, options_.curve, options_.allow_list,
                              options_.max_connections_per_address}),
        gatekeeper_(GatekeeperOptions{options_.allow_list, options_.heartbeat,
                                      options_.give_up_heartbeats, options_.allow_old_protocol},
                    pool_, ledger_, router_, gatekeeper_hooks()),
        feed_(scenario_, optimizer_, cache_, jobs_, ledger_.figures(), ledger_.replayed_crashes()),
        intake_(scenario_, options_.verify_share, jobs_, pool_, dispatcher_, ledger_, feed_,
                gatekeeper_.bans(), intake_hooks()),
        view_(scenario_, options_.progress, options_.progress_budget, optimizer_, ledger_, pool_) {
    // One coordinator per run directory, before anything in it is read or written: an existing
    // directory is locked before the bind (a second coordinator on the same endpoint is told who
    // holds the directory, not that the port is taken); a new one is made only after the bind.
    ledger_.lock_if_it_exists();
    endpoint_ = router_.bind(options_.bind_endpoint);
    view_.set_endpoint(endpoint_);
    if (options_.on_listening) options_.on_listening(endpoint_);
    ledger_.lock();
    const RunLedger::Opened opened = ledger_.open(optimizer_, cache_, [this] {
      return make_optimizer(scenario_.ga, scenario_.bounds, scenario_.seed);
    });
    jobs_.set_next_id(opened.next_job_id);
    // A restored optimiser may wait for individuals it asked before the checkpoint.
    if (opened.restored) {
      for (Individual& ind : optimizer_->outstanding()) feed_.submit(std::move(ind));
    }
    // A finished run is left as it is: nothing appended, result.json and history untouched
    // (unless a repair skipped damage: its checkpoint must then be written past it).
    if (options_.resume && !opened.repaired && finished_before()) {
      ledger_.leave_untouched();  // a finished run is left byte for byte as it was
      return;
    }
    ledger_.start_session();
    ledger_.journal().set_policy(options_.journal_sync);
    ledger_.journal().set_max_hold_s(options_.journal_hold_s);
    pool_.open_log(ledger_.paths().dir + "/workers.jsonl");
    // Repaired: a checkpoint past the damage at once, so a later resume does not meet it again.
    if (opened.repaired) ledger_.write_checkpoint(*optimizer_, jobs_, cache_);
  }

  bool already_finished() const { return already_finished_; }
  std::string endpoint() const { return endpoint_; }
  std::size_t workers_alive() const { return pool_.size(); }

  RunOutcome run(const std::atomic<bool>& stop, const std::function<void()>& on_tick) {
    if (already_finished_) {
      log("run " + ledger_.run_id() + " in " + ledger_.paths().dir + " already finished (" +
          std::to_string(ledger_.figures().told) + " evaluations, best " +
          six_digits(optimizer_->best_fitness()) + "); nothing to do, its result is " +
          ledger_.paths().result() + " (unchanged)");
      return RunOutcome{true, finished_result_};
    }
    view_.start();
    auto last_tick = Clock::now();
    log("listening on " + endpoint_ + " (run " + ledger_.run_id() + ", scenario " +
        ledger_.scenario_hash() + ")");
    ledger_.restart_checkpoint_clock();
    const Dispatcher::Deliver deliver = [this](WorkerState& w, const std::vector<JobState*>& jobs) {
      return deliver_jobs(w, jobs);
    };
    // A withdrawal can come with the results that complete the optimiser: it is rebuilt first.
    while ((!optimizer_->done() || withdrawal_pending_) && !stop && !no_usable_worker_) {
      if (withdrawal_pending_) undo_withdrawn_results();
      jobs_.forget_finished();  // at the top of the loop, where no JobState& is held
      ledger_.maybe_checkpoint(*optimizer_, jobs_, cache_);
      feed_.refill(dispatcher_.total_capacity(pool_));
      // Dispatch before the per-generation fdatasync in write_new_generations(): workers start
      // on the next generation while the journal is being synced (the history line for a
      // generation is still written only after its journal lines are durable).
      if (!optimizer_->done()) dispatcher_.dispatch(pool_, jobs_, Clock::now(), deliver);
      send_planned();  // the turn's one journal write, then the jobs it names
      write_new_generations();
      if (optimizer_->done()) break;
      router_.poll(
          std::chrono::milliseconds(std::clamp<long long>(options_.heartbeat.count() / 4, 1, 100)));
      receive_all();
      const auto now = Clock::now();
      check_workers(now);
      check_deadlines(now);
      gatekeeper_.cut_off_revoked_keys();
      gatekeeper_.flush_logs(now);
      if (gatekeeper_.nobody_usable_left(now)) no_usable_worker_ = true;
      view_.write_status(state(), /*now_anyway=*/false);
      view_.tick();
      if (on_tick && now - last_tick >= std::chrono::milliseconds(100)) {
        on_tick();
        last_tick = now;
      }
    }
    // Stopped before the rebuild: the final checkpoint must not hold the withdrawn results.
    if (withdrawal_pending_) undo_withdrawn_results();
    // Local workers exit on `finished`: they wind down while the last records are written.
    if (optimizer_->done()) tell_workers_finished();
    write_new_generations();
    console().finish();  // the live line's final newline
    ledger_.journal().sync();
    if (ledger_.checkpoint_due_at_end(optimizer_->done()))
      ledger_.write_checkpoint(*optimizer_, jobs_, cache_);
    RunOutcome outcome;
    outcome.no_usable_worker = no_usable_worker_;
    if (!optimizer_->done()) {
      log("stopped before the end; resume with --resume (run dir " + ledger_.paths().dir + ")");
      end_membership("stopped", stop);
      return outcome;
    }
    outcome.finished = true;
    const GeneVector best = optimizer_->best_genes();
    outcome.result = ledger_.result_document(
        *optimizer_, cache_.find(gene_key(best)),
        feed_.robust() ? feed_.cached_variant_outcomes(best) : std::nullopt);
    write_result(ledger_.paths(), outcome.result);
    info("done: " + optimizer_->stop_reason() + ", best " + six_digits(optimizer_->best_fitness()) +
         " after " + std::to_string(ledger_.figures().told) + " evaluations; " +
         ledger_.paths().result());
    end_membership("finished", stop);
    return outcome;
  }

 private:
  /// Warnings, errors and the farm's events (the endpoint, a resume's summary, workers joining
  /// and leaving): written even under --quiet.
  void log(const std::string& text) const { console().log("gripfarm coordinator: " + text); }
  /// Routine lines (the run is done), dropped under --quiet.
  void info(const std::string& text) const { console().info("gripfarm coordinator: " + text); }

  IntakeHooks intake_hooks() {
    IntakeHooks h;
    h.log = [this](const std::string& text) { log(text); };
    h.remove_worker = [this](const std::string& identity, const char* reason,
                             const std::string& detail) { remove_worker(identity, reason, detail); };
    h.ask_hello = [this](const std::string& identity) { send_to(identity, ReconnectMsg{}); };
    h.ban_forger = [this](const std::string& identity, const std::string& name,
                          const std::string& key, std::uint64_t job_id, double fitness,
                          const std::string& problem) {
      gatekeeper_.ban_forger(identity, name, key, job_id, fitness, problem);
    };
    h.withdraw = [this](JournalWithdrawal w) {
      log("withdrawing the " + std::to_string(w.job_ids.size()) + " result(s) " + w.worker +
          (w.key.empty() ? "" : " (key " + w.key + ")") +
          " gave; the run is rebuilt without them and their designs go to other workers");
      pool_.log().withdrawal(w.worker, w.key, w.job_ids.size(), w.reason);
      ledger_.withdraw(std::move(w));
      withdrawal_pending_ = true;
    };
    return h;
  }

  /// A caught liar's results are out of the journal's replay: the run is rebuilt from it as a
  /// resume would be (a fresh optimiser seeded the same, the cache re-read), so it continues
  /// exactly as an honest run; the designs whose results were withdrawn are simulated again.
  /// At the top of the loop, where no JobState& is held.
  void undo_withdrawn_results() {
    withdrawal_pending_ = false;
    for (auto& [id, job] : jobs_.all())
      if (!job.done) pool_.release(job);  // answers still under way are ignored as late
    feed_.restart();
    ledger_.replay_without_withdrawn(optimizer_, cache_, [this] {
      return make_optimizer(scenario_.ga, scenario_.bounds, scenario_.seed);
    });
  }

  GatekeeperHooks gatekeeper_hooks() {
    GatekeeperHooks h;
    h.log = [this](const std::string& text) { log(text); };
    h.send = [this](const std::string& identity, const std::string& payload) {
      return send_payload(identity, payload);
    };
    h.remove_worker = [this](const std::string& identity, const char* reason,
                             const std::string& detail) { remove_worker(identity, reason, detail); };
    return h;
  }

  void write_new_generations() {
    ledger_.write_new_generations(*optimizer_, view_.elapsed_s(),
                                  [this](std::size_t done) { view_.generation(done); });
  }

  /// "running", then "finished" or "stopped" once the loop ended.
  std::string state() const {
    return finished_ ? "finished" : (ended_state_.empty() ? "running" : ended_state_);
  }

  /// Whether the resumed run had already finished: result.json of this run exists and the journal
  /// (and checkpoint) answer every design the optimiser asks for until it is done.
  bool finished_before() {
    std::optional<nlohmann::json> doc = ledger_.finished_result();
    if (!doc) return false;
    feed_.refill(dispatcher_.total_capacity(pool_));
    if (!optimizer_->done() || !jobs_.queue_empty()) return false;
    already_finished_ = true;
    finished_result_ = std::move(*doc);
    return true;
  }

  // ---- messaging ------------------------------------------------------------------------

  /// One planned jobs message: journaled, encoded and kept for send_planned().
  bool deliver_jobs(WorkerState& w, const std::vector<JobState*>& jobs) {
    journaled_.clear();
    message_.clear();
    for (JobState* job : jobs) {
      journaled_.push_back(Journal::Dispatch{job->id, job->genes, job->dispatches, !job->journaled});
      job->journaled = true;
      message_.push_back(PreparedJob{job->id, job->genes_json});
    }
    const std::string& run_id = ledger_.run_id();
    ledger_.journal().add_dispatches(w.name, journaled_);
    planned_.push_back(PlannedSend{
        w.identity, encode_jobs(run_id, w.protocol == 1 ? hash_v1_ : ledger_.scenario_hash(),
                                w.knows_scenario ? nullptr : &scenario_.source, message_, w.protocol)});
    w.knows_scenario = true;  // a failed send removes the worker, and with it this flag
    return true;
  }

  /// Group commit: the journal writes what it holds once it is due (journal.hpp: a second,
  /// 256 KiB, or before anything outside the process depends on it); then the planned messages
  /// go out. A job sent before its dispatch line is written is harmless: if the coordinator dies
  /// first, no result of it is ever accepted, and the resume asks for the design again. A send
  /// that fails removes its worker and re-queues its jobs.
  void send_planned() {
    ledger_.journal().flush_if_due();
    for (PlannedSend& p : planned_) send_payload(p.identity, p.payload);
    planned_.clear();
  }

  /// False (and the worker removed) when the peer is gone.
  bool send_to(const std::string& identity, const Message& message, int version = 0) {
    if (version == 0) {
      const WorkerState* w = pool_.find(identity);
      version = w == nullptr ? kProtocolVersion : w->protocol;
    }
    return send_payload(identity, encode(message, version));
  }

  bool send_payload(const std::string& identity, const std::string& payload) {
    if (const auto error = router_.send(identity, payload)) {
      if (pool_.contains(identity)) {
        log("cannot reach " + pool_.name_of(identity) + " (" + error->what + "); dropping it");
        // EHOSTUNREACH: its connection is gone (the process died or closed it).
        if (error->number == EHOSTUNREACH) {
          remove_worker(identity, "dead", "connection lost");
        } else {
          remove_worker(identity, "unreachable", error->what);
        }
      }
      return false;
    }
    if (WorkerState* w = pool_.find(identity)) w->last_sent = Clock::now();
    return true;
  }

  void receive_all() {
    for (int budget = 0; budget < 10000; ++budget) {
      std::optional<Incoming> in = router_.receive();
      if (!in) return;
      if (in->frames != 1) {
        log("dropped message from " + pool_.name_of(in->identity) + ": expected 1 frame, got " +
            std::to_string(in->frames));
        continue;
      }
      peer_address_ = in->peer_address;
      peer_key_id_ = in->key_id;
      peer_connection_ = in->connection;
      // A banned connection (caught forging, or its key removed from the allow-list): whatever
      // it says is refused, and it is told why.
      if (const std::string* ban = gatekeeper_.connection_ban(in->connection)) {
        send_payload(in->identity, encode(RefusedMsg{*ban}, kProtocolVersion));
        continue;
      }
      if (gatekeeper_.screen_unadmitted(*in, options_.max_message_bytes)) continue;
      handle(in->identity, in->payload(), peer_key_id_);
    }
  }

  void handle(const std::string& identity, std::string_view payload, const std::string& key) {
    Message message;
    int version = kProtocolVersion;
    try {
      message = decode(payload, options_.max_message_bytes, &version);
    } catch (const ProtocolError& e) {
      // A bad hello is answered, so its worker does not wait for ever; anything else is dropped.
      if (auto problem = hello_problem(payload, options_.max_message_bytes, &version)) {
        gatekeeper_.refuse(identity, nullptr, version, "malformed hello: " + *problem,
                           peer_address_, peer_key_id_);
        return;
      }
      const std::string line = "dropped message from " + pool_.name_of(identity) + ": " + e.what();
      pool_.contains(identity) ? log(line) : gatekeeper_.log_unadmitted(peer_address_, line);
      return;
    }
    const auto now = Clock::now();
    if (std::holds_alternative<StatusRequestMsg>(message)) {  // a `gripfarm status` client
      send_payload(identity, encode(StatusMsg{view_.status(state())}, version));
      return;
    }
    if (finished_) {  // the run is over: every worker hears so, whatever it says
      if (pool_.contains(identity)) remove_worker(identity, "finished");
      send_payload(identity, encode(FinishedMsg{ledger_.run_id()}, version));
      return;
    }
    if (const auto* hello = std::get_if<HelloMsg>(&message)) {
      if (!gatekeeper_.admit(identity, *hello, version, key, peer_address_, peer_connection_))
        return;
      register_worker(identity, *hello, now, version);
      // The welcome can fail (the peer already gone) and remove the worker again.
      if (WorkerState* joined = pool_.find(identity)) joined->key = key;
      return;
    }
    WorkerState* w = pool_.find(identity);
    if (w == nullptr) {
      gatekeeper_.log_unadmitted(peer_address_, "message (" + message_type(message) + ") from " +
                                                    pool_.name_of(identity) +
                                                    "; asking it to say hello");
      send_to(identity, ReconnectMsg{}, version);
      return;
    }
    w->last_heard = now;
    w->member.last_seen_unix = unix_seconds_now();
    if (const auto* results = std::get_if<ResultsMsg>(&message)) {
      intake_.on_results(*w, *results);
    } else if (const auto* reject = std::get_if<RejectMsg>(&message)) {
      intake_.on_reject(*w, *reject);
    } else if (std::holds_alternative<ByeMsg>(message)) {
      log(w->name + " said bye");
      remove_worker(identity, "bye");
    } else if (!std::holds_alternative<HeartbeatMsg>(message)) {
      log("dropped message from " + w->name + ": unexpected type " + message_type(message));
    }
  }

  // ---- membership (coordinator/broker/worker_pool.hpp) ----------------------------------

  void register_worker(const std::string& identity, const HelloMsg& hello, Clock::time_point now,
                       int version) {
    if (pool_.contains(identity)) remove_worker(identity, "restarted");  // its jobs are gone
    MemberRecord member = member_of(hello, version, peer_address_, peer_key_id_);
    member.connection = peer_connection_;
    const WorkerState& w = pool_.join(identity, hello, version, std::move(member), now);
    log(w.name + " joined with " + std::to_string(hello.slots) + " slot(s); " +
        std::to_string(pool_.size()) + " worker(s)" +
        (version == kProtocolVersion
             ? std::string()
             : "; it speaks protocol " + std::to_string(version) + " (scenario hash " +
                   scenario_hash_for_protocol(scenario_, version) +
                   "; it sends no build id, so its physics cannot be checked)"));
    send_to(identity, WelcomeMsg{ledger_.run_id(), static_cast<int>(options_.heartbeat.count()),
                                 options_.liveness, options_.max_message_bytes, w.incarnation});
  }

  /// Forgets a worker (its jobs are re-queued); `reason` goes to workers.jsonl (docs/farm.md).
  /// `identity` by value: callers pass the worker's own `w.identity`, which the pool frees.
  void remove_worker(const std::string identity, const char* reason,
                     const std::string& detail = "") {
    const WorkerState* w = pool_.find(identity);
    if (w == nullptr) return;
    const std::string name = w->name;
    const std::vector<std::uint64_t> held = pool_.leave(identity, reason, detail);
    for (std::uint64_t id : held) {  // highest id first: pushed to the front, they keep ask order
      JobState& job = jobs_.at(id);
      job.lease.holder.clear();
      jobs_.enqueue(job, /*front=*/true);
    }
    if (!held.empty()) log("re-queued " + std::to_string(held.size()) + " job(s) of " + name);
  }

  // ---- timers ---------------------------------------------------------------------------

  /// Paranoid Pirate: heartbeat idle workers, bury the ones silent for `liveness` beats.
  void check_workers(Clock::time_point now) {
    const WorkerPool::Silence silence = pool_.silence(now, options_.heartbeat, options_.liveness);
    for (const auto& id : silence.idle) send_to(id, HeartbeatMsg{});  // may remove the worker
    for (const auto& id : silence.dead) {
      if (!pool_.contains(id)) continue;
      log(pool_.name_of(id) + " missed " + std::to_string(options_.liveness) +
          " heartbeats; declared dead");
      remove_worker(id, "dead", "silent for " + std::to_string(options_.liveness) + " heartbeats");
    }
  }

  void check_deadlines(Clock::time_point now) {
    if (now - last_deadline_check_ < std::chrono::milliseconds(50)) return;
    last_deadline_check_ = now;
    const Dispatcher::Expiries expired = dispatcher_.expire(pool_, jobs_, now);
    for (const Dispatcher::Expired& e : expired.jobs) {
      JobState& job = jobs_.at(e.job_id);
      if (e.lost) {
        intake_.lose(job, e.worker);
        continue;
      }
      log("job " + std::to_string(e.job_id) + " on " + e.worker + " passed its deadline; re-queued (" +
          std::to_string(job.lease.requeues) + " of " + std::to_string(options_.max_requeues) +
          " re-queues)");
    }
    for (const std::string& identity : expired.to_drop) {
      log(pool_.name_of(identity) + " let " + std::to_string(options_.drop_after_deadlines) +
          " job deadlines pass in a row without answering; dropped (if it joins again, it"
          " gets jobs only when no other worker can take them)");
      pool_.mark_dropped(pool_.name_of(identity));
      remove_worker(identity, "deadlines");
    }
  }

  /// The run ended ("finished" or "stopped"): tell every worker (a finished run) and record
  /// their departure; a finished coordinator then answers `finished` for
  /// options.finished_linger_s to any worker that still calls.
  void end_membership(const char* ended, const std::atomic<bool>& stop) {
    ended_state_ = ended;
    finished_ = ended_state_ == "finished";
    if (finished_) tell_workers_finished();
    std::vector<std::string> ids;
    for (const auto& [id, w] : pool_.all()) ids.push_back(id);
    for (const auto& id : ids) remove_worker(id, ended);
    // Closing the socket with linger 0 would discard `finished` messages not yet on the wire.
    if (finished_ && !ids.empty()) router_.set_linger(200);
    view_.write_status(state(), /*now_anyway=*/true);
    if (!finished_ || options_.finished_linger_s <= 0) return;
    const auto until =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options_.finished_linger_s));
    while (!stop && Clock::now() < until) {
      router_.poll(std::chrono::milliseconds(50));
      receive_all();
    }
  }

  /// `finished` to every worker, once (a failed send removes its worker).
  void tell_workers_finished() {
    if (told_finished_) return;
    told_finished_ = true;
    std::vector<std::string> ids;
    for (const auto& [id, w] : pool_.all()) ids.push_back(id);
    for (const auto& id : ids) send_to(id, FinishedMsg{ledger_.run_id()});
  }

  // Declared in dependency order: the ledger (holding the run directory's lock) outlives the
  // pool and the socket, so the journal is closed and synced before another coordinator may
  // take the directory over.
  Scenario scenario_;
  CoordinatorOptions options_;
  std::unique_ptr<Optimizer> optimizer_;
  std::string hash_v1_;  ///< what protocol-1 workers expect (docs/protocol.md, "Version 1 peers")
  ResultCache cache_;
  RunLedger ledger_;
  JobTable jobs_;
  WorkerPool pool_;
  Dispatcher dispatcher_;
  Router router_;
  Gatekeeper gatekeeper_;
  DesignFeed feed_;
  ResultIntake intake_;
  std::string endpoint_;

  RunView view_;
  struct PlannedSend {
    std::string identity, payload;
  };
  std::vector<PlannedSend> planned_;  ///< this turn's jobs messages, sent after the journal write
  std::vector<Journal::Dispatch> journaled_;  ///< deliver_jobs()'s, kept to reuse their memory
  std::vector<PreparedJob> message_;
  std::string peer_address_, peer_key_id_, peer_connection_;  ///< of the message being handled
  Clock::time_point last_deadline_check_{};
  bool already_finished_{false};
  nlohmann::json finished_result_;
  bool finished_{false};     ///< the run finished: every message is answered with `finished`
  bool told_finished_{false};  ///< the workers of the pool were sent `finished`
  std::string ended_state_;  ///< "finished" or "stopped" once the loop ended
  bool no_usable_worker_{false};  ///< the give-up rule stopped the run
  bool withdrawal_pending_{false};  ///< a liar's results were withdrawn: rebuild the run
};

Coordinator::Coordinator(Scenario scenario, CoordinatorOptions options, std::unique_ptr<Optimizer> optimizer)
    : impl_(std::make_unique<Impl>(std::move(scenario), std::move(options), std::move(optimizer))) {}

Coordinator::~Coordinator() = default;

std::string Coordinator::endpoint() const { return impl_->endpoint(); }

RunOutcome Coordinator::run(const std::atomic<bool>& stop, const std::function<void()>& on_tick) {
  return impl_->run(stop, on_tick);
}

std::size_t Coordinator::workers_alive() const { return impl_->workers_alive(); }

bool Coordinator::already_finished() const { return impl_->already_finished(); }

}  // namespace gripfarm
