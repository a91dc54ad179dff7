#include "coordinator/coordinator.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include <zmq.hpp>

#include "common/lift_verdict.hpp"
#include "common/robust_objective.hpp"
#include "coordinator/checkpoint.hpp"
#include "coordinator/gene_key.hpp"
#include "coordinator/journal.hpp"
#include "coordinator/membership.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "coordinator/plausibility.hpp"
#include "coordinator/result_cache.hpp"
#include "coordinator/robust_designs.hpp"
#include "coordinator/robust_result.hpp"
#include "coordinator/run_lock.hpp"
#include "coordinator/run_record.hpp"
#include "coordinator/verification.hpp"
#include "coordinator/zap_authenticator.hpp"

namespace gripfarm {

namespace {

using Clock = std::chrono::steady_clock;

struct JobState {
  std::uint64_t id{0};
  GeneVector genes;
  GeneKey key;
  std::string genes_json;
  int dispatches{0};
  int crash_attempts{0};               ///< crashed results received (one retry is allowed)
  int requeues{0};                     ///< deadlines passed (then "lost", options.max_requeues)
  std::set<std::string> excluded;      ///< workers it crashed or expired on: retry elsewhere
  std::set<std::string> assignees;     ///< every worker it was ever given to
  std::string holder;                  ///< the worker whose capacity it occupies now ("" none)
  std::uint64_t holder_incarnation{0};  ///< which hello of `holder` it was given to
  Clock::time_point deadline;
  bool queued{false};
  bool done{false};
  bool journaled{false};  ///< its genes are in the journal (written with its first dispatch)
  std::uint64_t answered_in_message{0};  ///< serial of the last results message that answered it
  /// --verify-share: answers held back until another worker's agrees (docs/security.md).
  struct HeldAnswer {
    EvalResult result;
    std::string identity, name, key;
  };
  std::vector<HeldAnswer> held;
};

struct WorkerState {
  std::string identity;
  std::string name;  ///< host:pid, for logs and the journal
  std::string key;   ///< its CURVE public key (Z85; "" without CURVE)
  int slots{1};
  int protocol{kProtocolVersion};  ///< the version of its hello: it is answered in that version
  std::uint64_t incarnation{0};  ///< unique per hello: a second hello is a new worker
  int missed_deadlines{0};       ///< deadlines passed in a row, no result accepted in between
  bool last_resort{false};       ///< dropped for missed deadlines before: jobs only if no one else
  Clock::time_point last_heard, last_sent;
  bool knows_scenario{false};
  bool disabled{false};
  std::unordered_set<std::uint64_t> in_flight;
  MemberRecord member;  ///< what status.json and workers.jsonl show of it
};

std::string random_run_id() {
  std::random_device rd;
  std::uniform_int_distribution<std::uint64_t> d;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(d(rd)));
  return buf;
}

std::string printable_identity(const std::string& id) {
  std::string out;
  for (unsigned char c : id) {
    char b[3];
    std::snprintf(b, sizeof b, "%02x", c);
    out += b;
  }
  return out;
}

/// Bytes one entry of a jobs message's "jobs" array takes, {"job_id":N,"genes":[...]}, with its
/// comma; 16 for the digits of the largest job id.
std::size_t job_entry_bytes(std::string_view genes_json) {
  return genes_json.size() + std::string_view(R"({"job_id":,"genes":},)").size() + 16;
}

/// The longest shortest-round-trip text of a double, e.g. -2.2250738585072014e-308.
constexpr std::size_t kLongestNumberText = 24;

}  // namespace

std::size_t jobs_message_bytes_needed(const Scenario& scenario) {
  // A variant job carries its case index after the design's values (common/robust_objective.hpp).
  const std::size_t genes = gene_names(scenario).size() + (has_cases(scenario) ? 1 : 0);
  const std::size_t longest_genes = 2 + genes * kLongestNumberText + (genes > 0 ? genes - 1 : 0);
  const std::string header =
      encode_jobs(std::string(16, '0'), scenario_hash(scenario), &scenario.source, {});
  return header.size() + job_entry_bytes(std::string(longest_genes, '0'));
}

class Coordinator::Impl {
 public:
  Impl(Scenario scenario, CoordinatorOptions options, std::unique_ptr<Optimizer> optimizer)
      : scenario_(std::move(scenario)),
        options_(std::move(options)),
        optimizer_(std::move(optimizer)),
        paths_{options_.run_dir},
        hash_(scenario_hash(scenario_)),
        hash_v1_(scenario_hash_for_protocol(scenario_, 1)),
        cache_(std::max<std::size_t>(options_.cache_designs, 1)) {
    if (options_.run_dir.empty()) throw std::runtime_error("--run-dir: required");
    if (!optimizer_) throw std::invalid_argument("coordinator: no optimiser");
    if (options_.repair && !options_.resume)
      throw std::invalid_argument("--repair: only with --resume");
    check_policy_options();
    // Bound before the run directory is touched, so a bad endpoint leaves nothing behind.
    router_.set(zmq::sockopt::linger, 0);
    router_.set(zmq::sockopt::router_mandatory, 1);
    router_.set(zmq::sockopt::sndhwm, 100000);
    router_.set(zmq::sockopt::rcvhwm, 100000);
    // libzmq drops the connection of a peer sending more than this; the tighter application
    // limit (max_message_bytes) is checked on every payload and logged.
    router_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(2 * options_.max_message_bytes + 65536));
    start_security();  // before the bind: libzmq lets every client in while no ZAP handler is bound
    // One coordinator per run directory, before anything in it is read or written: an existing
    // directory is locked before the bind (a second coordinator on the same endpoint is told who
    // holds the directory, not that the port is taken); a new one is made only after the bind.
    if (std::filesystem::is_directory(options_.run_dir))
      lock_ = std::make_unique<RunDirLock>(options_.run_dir);
    const std::string bind_to = bindable_endpoint(options_.bind_endpoint);
    if (is_ipv6_endpoint(bind_to)) router_.set(zmq::sockopt::ipv6, 1);  // e.g. tcp://[::1]:5555
    try {
      router_.bind(bind_to);
    } catch (const zmq::error_t& e) {
      throw std::runtime_error("--bind " + options_.bind_endpoint + ": " + e.what());
    }
    endpoint_ = router_.get(zmq::sockopt::last_endpoint);
    if (!lock_) lock_ = std::make_unique<RunDirLock>(options_.run_dir);
    JournalReplay replay;
    std::string snapshot_crc;
    bool restored = false, checkpoint_ignored = false;
    if (options_.resume) {
      snapshot_crc = scenario_snapshot_crc(paths_);
      JournalReadOptions read_options;
      read_options.repair = options_.repair;
      try {
        restored = restore_checkpoint(replay, read_options);
      } catch (const JournalError& e) {
        if (!options_.repair) throw;
        log(std::string("--repair: ignoring the checkpoint: ") + e.what());
        checkpoint_ignored = true;
        replay = JournalReplay{};
        read_options.offset = 0;
        read_options.run_id.clear();
        told_ = timeouts_ = crashes_ = lost_ = unique_designs_ = 0;
        checkpoint_figures_ = CheckpointState{};
        cache_.clear();
        optimizer_ = make_optimizer(scenario_.ga, scenario_.bounds, scenario_.seed);
      }
      read_journal(paths_.journal(), read_options, cache_, replay);
      if (run_id_.empty()) run_id_ = replay.run_id.empty() ? random_run_id() : replay.run_id;
      unique_designs_ += replay.results;
      replay_crashes_ = std::move(replay.crash_attempts);
      add_earlier_sessions(replay, restored);
      log("resuming run " + run_id_ + ": " +
          (restored ? "checkpoint at journal byte " + std::to_string(read_options.offset) + " (" +
                          std::to_string(optimizer_->history().size()) + " generations), "
                    : std::string("no checkpoint, ")) +
          std::to_string(replay.results) + " results read from the journal, " +
          std::to_string(replay.repaired_lines) + " damaged lines skipped");
    } else {
      prepare_fresh_run_dir(paths_);
      std::filesystem::remove(paths_.checkpoint());  // a stale one must never be restored
      snapshot_crc = write_scenario_snapshot(paths_, scenario_);
      run_id_ = random_run_id();
    }
    next_job_id_ = std::max(next_job_id_, replay.max_job_id + 1);
    // A restored optimiser may wait for individuals it asked before the checkpoint.
    if (restored) {
      for (Individual& ind : optimizer_->outstanding()) submit(std::move(ind));
    }
    // A finished run is left as it is: nothing appended, result.json and history untouched
    // (unless a repair skipped damage: its checkpoint must then be written past it).
    const bool repaired = replay.repaired_lines > 0 || checkpoint_ignored;
    if (options_.resume && !repaired && finished_before()) {
      lock_->restore_previous_holder();  // a finished run is left byte for byte as it was
      return;
    }
    journal_ = std::make_unique<Journal>(paths_.journal(), replay.valid_bytes);
    const std::string start =
        Journal::start_line(run_id_, hash_, snapshot_crc, scenario_.seed, options_.resume);
    session_start_ = Clock::now();
    session_start_t_ = Journal::now_t();
    journal_->append(start);
    journal_->sync();
    history_ = std::make_unique<HistoryWriter>(paths_, scenario_);
    workers_log_ = std::make_unique<WorkersLog>(paths_.dir + "/workers.jsonl");
    // Repaired: a checkpoint past the damage at once, so a later resume does not meet it again.
    if (repaired) write_checkpoint_now();
  }

  bool already_finished() const { return already_finished_; }

  std::string endpoint() const { return endpoint_; }
  std::size_t workers_alive() const { return workers_.size(); }

  RunOutcome run(const std::atomic<bool>& stop, const std::function<void()>& on_tick) {
    if (already_finished_) {
      log("run " + run_id_ + " in " + paths_.dir + " already finished (" + std::to_string(told_) +
          " evaluations, best " + format(optimizer_->best_fitness()) +
          "); nothing to do, its result is " + paths_.result() + " (unchanged)");
      return RunOutcome{true, finished_result_};
    }
    start_ = Clock::now();
    started_unix_ = unix_seconds_now();
    told_at_start_ = told_;
    generations_at_start_ = static_cast<int>(optimizer_->history().size());
    auto last_tick = start_;
    log("listening on " + endpoint_ + " (run " + run_id_ + ", scenario " + hash_ + ")");
    last_checkpoint_ = start_;
    while (!optimizer_->done() && !stop && !no_usable_worker_) {
      forget_finished_jobs();
      maybe_checkpoint();
      refill();
      // Dispatch before the per-generation fdatasync in write_new_generations(): workers start
      // on the next generation while the journal is being synced (the history line for a
      // generation is still written only after its journal lines are durable).
      if (!optimizer_->done()) dispatch();
      write_new_generations();
      if (optimizer_->done()) break;
      poll(std::chrono::milliseconds(std::clamp<long long>(options_.heartbeat.count() / 4, 1, 100)));
      receive_all();
      const auto now = Clock::now();
      check_workers(now);
      check_deadlines(now);
      cut_off_revoked_keys();
      check_usable_workers(now);
      maybe_write_status(now);
      if (options_.progress && console().tick_due())
        console().tick(progress_state(optimizer_->history().size()));
      if (on_tick && now - last_tick >= std::chrono::milliseconds(100)) {
        on_tick();
        last_tick = now;
      }
    }
    write_new_generations();
    console().finish();  // the live line's final newline
    journal_->sync();
    if (options_.checkpoint_s > 0 && told_ != checkpointed_told_) write_checkpoint_now();
    RunOutcome outcome;
    outcome.no_usable_worker = no_usable_worker_;
    if (!optimizer_->done()) {
      log("stopped before the end; resume with --resume (run dir " + paths_.dir + ")");
      end_membership("stopped", stop);
      return outcome;
    }
    outcome.finished = true;
    outcome.result = result_document();
    write_result(paths_, outcome.result);
    info("done: " + optimizer_->stop_reason() + ", best " + format(optimizer_->best_fitness()) +
         " after " + std::to_string(told_) + " evaluations; " + paths_.result());
    end_membership("finished", stop);
    return outcome;
  }

 private:
  /// Warnings, errors and the farm's events (the endpoint, a resume's summary, workers joining
  /// and leaving): written even under --quiet.
  void log(const std::string& text) const { console().log("gripfarm coordinator: " + text); }
  /// Routine lines (the run is done), dropped under --quiet.
  void info(const std::string& text) const { console().info("gripfarm coordinator: " + text); }

  /// The progress output's view of the run after `generations_done` generations.
  ProgressState progress_state(std::size_t generations_done) const {
    ProgressState s;
    s.generations_done = static_cast<int>(generations_done);
    s.budget = options_.progress_budget.value_or(progress_budget(scenario_.ga));
    const auto& history = optimizer_->history();
    if (generations_done > 0 && generations_done <= history.size()) {
      const GenerationRecord& r = history[generations_done - 1];
      s.best = r.best_fitness;
      s.best_so_far = r.best_so_far;
      s.mean = r.mean_fitness;
    }
    s.evaluations = told_;  // a generation's own line uses its record's count
    s.simulated = simulated_;
    s.timeouts = timeouts_;
    s.crashes = crashes_;
    s.workers = workers_.size();
    s.elapsed_s = std::chrono::duration<double>(Clock::now() - start_).count();
    s.evaluations_at_start = told_at_start_;
    s.generations_at_start = generations_at_start_;
    return s;
  }

  void check_policy_options() {
    if (options_.drop_after_deadlines < 1) {
      throw std::invalid_argument("--drop-after-deadlines " +
                                  std::to_string(options_.drop_after_deadlines) + ": must be >= 1");
    }
    if (options_.max_requeues < 0) {
      throw std::invalid_argument("--max-requeues " + std::to_string(options_.max_requeues) +
                                  ": must be >= 0");
    }
    const std::size_t needed = jobs_message_bytes_needed(scenario_);
    if (options_.max_message_bytes < needed) {
      throw std::invalid_argument(
          "--max-message-bytes " + std::to_string(options_.max_message_bytes) +
          ": too small for scenario \"" + scenario_.name +
          "\", whose first jobs message (the scenario document and one job) takes up to " +
          std::to_string(needed) + " bytes");
    }
    jobs_header_bytes_ = encode_jobs(std::string(16, '0'), hash_, nullptr, {}).size();
    scenario_bytes_ = scenario_.source.dump().size() + std::string_view(R"(,"scenario":)").size();
  }

  // ---- figures across sessions (docs/journal.md, "Figures across resumes") -----------------

  /// Folds what the checkpoint and the journal tail say about earlier sessions into the run's
  /// figures: results simulated, and each session's wall time from its start line to its last
  /// line with a time (a session that ended normally checkpointed its whole time).
  void add_earlier_sessions(const JournalReplay& replay, bool restored) {
    earlier_simulated_ = checkpoint_figures_.simulated + replay.simulated;
    const auto span = [](double from, double to) {
      return from >= 0 && to >= from ? to - from : 0.0;
    };
    double checkpointed_session = restored ? checkpoint_figures_.session_s : 0.0;
    std::size_t i = 0;
    if (!replay.sessions.empty() && replay.sessions[0].start_t < 0) {  // continues the checkpoint's
      checkpointed_session =
          std::max(checkpointed_session,
                   span(checkpoint_figures_.session_start_t, replay.sessions[0].last_t));
      i = 1;
    }
    earlier_sessions_s_ = checkpoint_figures_.earlier_sessions_s + checkpointed_session;
    for (; i < replay.sessions.size(); ++i)
      earlier_sessions_s_ += span(replay.sessions[i].start_t, replay.sessions[i].last_t);
  }

  double session_s() const {
    return journal_ ? std::chrono::duration<double>(Clock::now() - session_start_).count() : 0.0;
  }

  /// Whether the resumed run had already finished: result.json of this run exists and the journal
  /// (and checkpoint) answer every design the optimiser asks for until it is done.
  bool finished_before() {
    std::ifstream in(paths_.result());
    if (!in) return false;
    const nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
    if (!doc.is_object() || doc.value("run_id", std::string()) != run_id_) return false;
    refill();
    if (!optimizer_->done() || !queue_.empty()) return false;
    already_finished_ = true;
    finished_result_ = doc;
    return true;
  }

  // ---- checkpoints (coordinator/checkpoint.hpp) -------------------------------------------

  /// Restores the run dir's checkpoint, if any, and points `read_options` past what it covers.
  /// Throws JournalError for a damaged one or one that does not fit this run.
  bool restore_checkpoint(JournalReplay& replay, JournalReadOptions& read_options) {
    CheckpointState state;
    if (!read_checkpoint(paths_.checkpoint(), state, cache_)) return false;
    const std::string where = paths_.checkpoint() + ": ";
    if (state.scenario_hash != hash_) {
      throw JournalError(where + "written for scenario " + state.scenario_hash +
                         ", not this run's " + hash_);
    }
    if (const std::string journal_run = journal_head(paths_.journal()).run_id;
        state.run_id != journal_run) {
      throw JournalError(where + "written by run " + state.run_id + ", but " + paths_.journal() +
                         " is the journal of run " +
                         (journal_run.empty() ? std::string("(none: it is empty)") : journal_run) +
                         ": a checkpoint from another run directory; delete it, or resume with "
                         "--repair to ignore it and replay the whole journal");
    }
    std::error_code ec;
    const auto journal_size = std::filesystem::file_size(paths_.journal(), ec);
    if (ec || journal_size < state.journal_offset) {
      throw JournalError(where + "covers " + std::to_string(state.journal_offset) +
                         " journal bytes but " + paths_.journal() + " has " +
                         (ec ? std::string("none") : std::to_string(journal_size)));
    }
    try {
      StateReader in(state.optimizer_state);
      optimizer_->restore(in);
      in.finish();
    } catch (const std::runtime_error& e) {
      throw JournalError(where + "damaged checkpoint (" + e.what() + ")");
    }
    run_id_ = state.run_id;
    told_ = state.told;
    timeouts_ = state.timeouts;
    crashes_ = state.crashes;
    lost_ = state.lost;
    unique_designs_ = state.unique_designs;
    checkpoint_figures_.simulated = state.simulated;
    checkpoint_figures_.earlier_sessions_s = state.earlier_sessions_s;
    checkpoint_figures_.session_start_t = state.session_start_t;
    checkpoint_figures_.session_s = state.session_s;
    next_job_id_ = state.next_job_id;
    replay.open_jobs = std::move(state.open_jobs);
    replay.crash_attempts = std::move(state.crash_attempts);
    replay.max_job_id = next_job_id_ - 1;
    read_options.offset = state.journal_offset;
    read_options.run_id = state.run_id;
    checkpointed_told_ = told_;  // nothing new to checkpoint until something is told
    checkpointed_offset_ = state.journal_offset;
    return true;
  }

  /// Journal bytes after which a checkpoint is due whatever checkpoint_s says: bounds what a
  /// resume replays (about 1.5 s of replay on the development VM).
  static constexpr std::uint64_t kCheckpointJournalBytes = 32ULL << 20;

  /// At the top of the loop, where every received result has been told: a checkpoint once a
  /// generation ended and checkpoint_s passed or kCheckpointJournalBytes were journaled since
  /// the last one.
  void maybe_checkpoint() {
    if (options_.checkpoint_s <= 0 || optimizer_->history().size() <= checkpointed_generations_)
      return;
    if (std::chrono::duration<double>(Clock::now() - last_checkpoint_).count() <
            options_.checkpoint_s &&
        journal_->size() - checkpointed_offset_ < kCheckpointJournalBytes)
      return;
    write_checkpoint_now();
  }

  void write_checkpoint_now() {
    journal_->sync();  // the checkpoint never covers journal bytes a power cut could lose
    CheckpointState state;
    state.run_id = run_id_;
    state.scenario_hash = hash_;
    state.journal_offset = journal_->size();
    state.next_job_id = next_job_id_;
    state.told = told_;
    state.timeouts = timeouts_;
    state.crashes = crashes_;
    state.lost = lost_;
    state.unique_designs = unique_designs_;
    state.simulated = earlier_simulated_ + simulated_;
    state.earlier_sessions_s = earlier_sessions_s_;
    state.session_start_t = session_start_t_;
    state.session_s = session_s();
    StateWriter out;
    optimizer_->checkpoint(out);
    state.optimizer_state = out.text();
    for (const auto& [id, job] : jobs_) {
      if (job.done) continue;
      state.open_jobs.emplace(id, job.key);
      if (job.crash_attempts > 0) state.crash_attempts[job.key] = job.crash_attempts;
    }
    for (const auto& [key, attempts] : replay_crashes_) state.crash_attempts.emplace(key, attempts);
    try {
      write_checkpoint(paths_.checkpoint(), state, cache_);
    } catch (const std::exception& e) {  // the journal alone still resumes the run
      log(std::string("checkpoint not written: ") + e.what());
    }
    checkpointed_generations_ = optimizer_->history().size();
    checkpointed_told_ = told_;
    checkpointed_offset_ = state.journal_offset;
    last_checkpoint_ = Clock::now();
  }

  static std::string format(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
  }

  std::string worker_name(const std::string& identity) const {
    const auto it = workers_.find(identity);
    return it == workers_.end() ? "unknown peer " + printable_identity(identity) : it->second.name;
  }

  // ---- optimiser side ---------------------------------------------------------------------

  /// Mean evaluation time (s) from recent results; negative until the first one.
  int auto_batch() const {
    if (eval_time_s_ < 0) return 1;
    // Aim for about 2 ms of work per message, so messaging cost vanishes for quick objectives.
    return static_cast<int>(std::clamp(0.002 / std::max(eval_time_s_, 1e-7), 1.0, 512.0));
  }
  bool quick_evaluations() const { return eval_time_s_ >= 0 && eval_time_s_ < 0.02; }

  std::size_t limit_of(const WorkerState& w) const {
    const std::size_t per_message = static_cast<std::size_t>(std::max(scenario_.ga.batch_size, auto_batch()));
    // Quick evaluations: two messages in flight per slot, so a worker never waits for the next.
    return static_cast<std::size_t>(w.slots) * per_message * (quick_evaluations() ? 2 : 1);
  }

  std::size_t total_capacity() const {
    std::size_t c = 0;
    for (const auto& [id, w] : workers_) {
      if (!w.disabled) c += limit_of(w);
    }
    return c;
  }

  /// Asks the optimiser for individuals until enough are outstanding; journaled and cached
  /// genes are answered at once (that is how a resume replays), the rest become jobs.
  void refill() {
    const bool steady = scenario_.ga.algorithm == "steady_state";
    while (!optimizer_->done()) {
      const std::size_t capacity = total_capacity();
      const std::size_t target =
          steady ? std::max<std::size_t>(capacity, 1)
                 : std::max(capacity, static_cast<std::size_t>(scenario_.ga.population_size));
      if (active_by_key_.size() >= target) return;
      std::vector<Individual> asked = optimizer_->ask(target - active_by_key_.size());
      if (asked.empty()) return;
      for (auto& ind : asked) submit(std::move(ind));
    }
  }

  void submit(Individual ind) {
    if (robust()) {
      submit_robust_design(std::move(ind));
    } else {
      submit_job(std::move(ind.genes), ind.id);
    }
  }

  /// A job for `genes` (a design, or one variant of it), answered to `waiter` (an optimiser
  /// individual or a robust design's variant slot): at once from the cache, by a job already
  /// under way for the same genes, or by a new job.
  void submit_job(GeneVector genes, std::uint64_t waiter) {
    GeneKey key = gene_key(genes);
    if (const CachedResult* hit = cache_.find(key)) {
      tell(waiter, *hit);
      return;
    }
    if (const auto active = active_by_key_.find(key); active != active_by_key_.end()) {
      waiting_[active->second].push_back(waiter);
      return;
    }
    JobState job;
    job.id = next_job_id_++;
    job.genes_json = genes_to_json_text(genes);
    job.genes = std::move(genes);
    if (const auto c = replay_crashes_.find(key); c != replay_crashes_.end()) {
      job.crash_attempts = c->second;  // the crash limit survives a resume
      job.dispatches = c->second;
    }
    job.key = key;
    active_by_key_.emplace(std::move(key), job.id);
    waiting_[job.id].push_back(waiter);
    const std::uint64_t id = job.id;
    jobs_.emplace(id, std::move(job));
    enqueue(jobs_.at(id), /*front=*/false);
  }

  void tell(std::uint64_t waiter, const CachedResult& result) {
    if (result.penalised && result.reason == Reason::kTimeout) ++timeouts_;
    if (result.penalised && result.reason == Reason::kCrashed) ++crashes_;
    if (result.penalised && result.reason == Reason::kLost) ++lost_;
    if (RobustDesigns::is_case_waiter(waiter)) {
      on_variant_result(waiter, result);
      return;
    }
    optimizer_->tell(waiter, result.fitness);
    ++told_;
  }

  // ---- the robust objective and several objects: a design is several jobs (docs/robust.md) --

  /// Robust variants or several objects: a design is several jobs (common/robust_objective.hpp).
  bool robust() const { return has_cases(scenario_); }

  void submit_robust_design(Individual ind) {
    GeneKey key = gene_key(ind.genes);
    if (const CachedResult* hit = cache_.find(key)) {  // its score, once every case was in
      tell(ind.id, *hit);
      return;
    }
    const auto waiters = robust_designs_.add(key, ind.id, cases_per_design(scenario_));
    if (!waiters) return;  // already waiting: told with it
    // Cases answered from the cache (a resume) can complete the design inside this loop.
    for (std::size_t k = 0; k < waiters->size(); ++k)
      submit_job(variant_job_inputs(ind.genes, static_cast<int>(k)), (*waiters)[k]);
  }

  void on_variant_result(std::uint64_t waiter, const CachedResult& result) {
    const auto done = robust_designs_.record(waiter, outcome_of(scenario_, result));
    if (!done) return;
    const CachedResult cached = CachedResult::of(design_score(scenario_, done->outcomes).result);
    cache_.insert(done->key, cached);
    for (std::uint64_t individual : done->individuals) tell(individual, cached);
  }

  /// What each variant of `design` gave, from the cache (nullopt if one is missing).
  std::optional<std::vector<VariantOutcome>> cached_variant_outcomes(const GeneVector& design) const {
    std::vector<VariantOutcome> outcomes;
    for (int k = 0; k < cases_per_design(scenario_); ++k) {
      const CachedResult* hit = cache_.find(gene_key(variant_job_inputs(design, k)));
      if (hit == nullptr) return std::nullopt;
      outcomes.push_back(outcome_of(scenario_, *hit));
    }
    return outcomes;
  }


  /// The plausibility rule of a job's answer; a variant job's against its variant's scenario.
  std::string implausibility_of(const JobState& job, const EvalResult& r) const {
    if (!robust()) return implausibility(scenario_, job.genes, r);
    const VariantCase c = variant_case(scenario_, job.genes);
    const auto genes = c.genes.to_array();
    return implausibility(c.scenario, genes, r);
  }

  void write_new_generations() {
    const auto& history = optimizer_->history();
    if (history.size() <= generations_written_) return;
    journal_->sync();  // durable at least once per generation
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    for (; generations_written_ < history.size(); ++generations_written_) {
      const GenerationRecord& r = history[generations_written_];
      history_->write(r, timeouts_, crashes_, elapsed, simulated_);
      if (options_.progress) {
        ProgressState state = progress_state(generations_written_ + 1);
        state.evaluations = r.evaluations;
        console().generation(state);
      }
    }
  }

  nlohmann::json result_document() const {
    const GeneVector best = optimizer_->best_genes();
    const auto names = gene_names(scenario_);
    nlohmann::json genes = nlohmann::json::object();
    for (std::size_t i = 0; i < best.size() && i < names.size(); ++i) genes[names[i]] = best[i];
    const CachedResult* hit = cache_.find(gene_key(best));
    const double fitness = optimizer_->best_fitness();
    const double session = session_s();
    nlohmann::json doc{
        {"run_id", run_id_},
        {"scenario", scenario_.name},
        {"scenario_hash", hash_},
        {"objective", scenario_.objective},
        {"algorithm", scenario_.ga.algorithm},
        {"seed", scenario_.seed},
        {"best_genes", genes},
        {"best_fitness", fitness},
        {"status", hit == nullptr ? "unknown" : (hit->penalised ? "penalty" : "ok")},
        {"reason", hit == nullptr || !hit->penalised ? nlohmann::json(nullptr)
                                                     : nlohmann::json(reason_code(hit->reason))},
        {"lift", best_lifts(hit, fitness)},
        {"lift_threshold", scenario_.lift_threshold},
        {"generations", optimizer_->history().size()},
        {"evaluations", told_},
        {"simulated", earlier_simulated_ + simulated_},
        {"unique_designs", unique_designs_},
        {"timeouts", timeouts_},
        {"crashes", crashes_},
        {"lost", lost_},
        {"resumed", options_.resume},
        {"wall_time_s", earlier_sessions_s_ + session},
        {"this_session", {{"simulated", simulated_}, {"wall_time_s", session}}},
        {"stop_reason", optimizer_->stop_reason()},
    };
    if (scenario_.is_gripper()) {
      doc["fitness_kind"] = to_string(scenario_.fitness_kind);
      doc["lift_safety"] = scenario_.lift_safety;
      if (hit != nullptr && hit->simulated) {
        // What the best design holds, whichever fitness the run minimised (docs/model.md).
        const CachedResult& r = *hit;
        doc["f_hold_n"] = r.f_hold_n;
        doc["safety_factor"] = r.safety_factor;
        doc["holds_2d"] = r.holds_2d;
        doc["thesis_fitness"] = r.thesis_fitness;
      }
      if (robust()) add_case_documents(doc, scenario_, cached_variant_outcomes(best));
    }
    return doc;
  }

  /// The lift verdict of the best design (common/lift_verdict.hpp, from its cached figures).
  bool best_lifts(const CachedResult* hit, double fitness) const {
    if (hit == nullptr) return !scenario_.is_gripper() && fitness <= scenario_.lift_threshold;
    return lifts(scenario_, hit->penalised, hit->safety_factor, fitness);
  }

  // ---- job bookkeeping --------------------------------------------------------------------

  void enqueue(JobState& job, bool front) {
    if (job.done || job.queued || !job.holder.empty()) return;
    job.queued = true;
    if (front) {
      queue_.push_front(job.id);
    } else {
      queue_.push_back(job.id);
    }
  }

  /// Frees the capacity a job occupies on its current worker.
  void release(JobState& job) {
    if (job.holder.empty()) return;
    if (const auto w = workers_.find(job.holder); w != workers_.end()) w->second.in_flight.erase(job.id);
    job.holder.clear();
    job.holder_incarnation = 0;
  }

  void finish(JobState& job, const EvalResult& result) {
    job.done = true;
    finished_jobs_.push_back(job.id);
    release(job);
    const CachedResult cached = CachedResult::of(result);
    if (cache_.insert(job.key, cached)) ++unique_designs_;
    active_by_key_.erase(job.key);
    const auto waiting = waiting_.find(job.id);
    if (waiting != waiting_.end()) {
      for (std::uint64_t individual : waiting->second) tell(individual, cached);
      waiting_.erase(waiting);
    }
  }

  /// Drops finished jobs' state (at the top of the loop, where no JobState& is held): it is the
  /// farm's largest per-design memory (450 MB for 900,000 jobs when kept), and the cache holds
  /// their results. The last kRememberedFinished ids are kept to tell a late duplicate as such.
  void forget_finished_jobs() {
    constexpr std::size_t kRememberedFinished = 1 << 16;
    for (std::uint64_t id : finished_jobs_) {
      jobs_.erase(id);
      recently_finished_.push_back(id);
      recently_finished_set_.insert(id);
      if (recently_finished_.size() > kRememberedFinished) {
        recently_finished_set_.erase(recently_finished_.front());
        recently_finished_.pop_front();
      }
    }
    finished_jobs_.clear();
  }

  // ---- dispatch: load-balancing broker ----------------------------------------------------

  bool someone_else_can_take(const JobState& job, const std::string& identity) const {
    for (const auto& [id, w] : workers_) {
      if (id != identity && !w.disabled && !job.excluded.contains(id)) return true;
    }
    return false;
  }

  void dispatch() {
    if (queue_.empty() || workers_.empty()) return;
    // Workers dropped for unanswered deadlines before get jobs only when no other worker can.
    const bool regular = std::any_of(workers_.begin(), workers_.end(), [](const auto& e) {
      return !e.second.disabled && !e.second.last_resort;
    });
    const auto skipped = [regular](const WorkerState& w) {
      return w.disabled || (w.last_resort && regular);
    };
    std::size_t total_slots = 0, in_flight = 0;
    for (const auto& [id, w] : workers_) {
      if (skipped(w)) continue;
      total_slots += static_cast<std::size_t>(w.slots);
      in_flight += w.in_flight.size();
    }
    if (total_slots == 0) return;
    bool progress = true;
    while (!queue_.empty() && progress) {
      progress = false;
      // Least recently served first, one message each per round, so the queue spreads evenly.
      for (std::size_t i = 0, n = lru_.size(); i < n && !queue_.empty() && !lru_.empty(); ++i) {
        const std::string identity = lru_.front();
        lru_.pop_front();
        lru_.push_back(identity);
        WorkerState& w = workers_.at(identity);
        if (skipped(w)) continue;
        const std::size_t limit = limit_of(w);
        if (w.in_flight.size() >= limit) continue;
        const std::size_t outstanding = queue_.size() + in_flight;
        const std::size_t fair_total = (outstanding * static_cast<std::size_t>(w.slots) + total_slots - 1) / total_slots;
        const std::size_t fair = fair_total > w.in_flight.size() ? fair_total - w.in_flight.size() : 1;
        const std::size_t free = limit - w.in_flight.size();
        // Slow evaluations: one job per free slot, but all of them in one message (the worker
        // starts each on its own idle child), instead of one message per job.
        const std::size_t per_message = quick_evaluations() ? static_cast<std::size_t>(auto_batch()) : free;
        std::size_t count = std::min(per_message, fair);
        count = std::max(count, static_cast<std::size_t>(scenario_.ga.batch_size));
        count = std::min(count, free);
        const std::size_t sent = send_jobs(w, std::max<std::size_t>(count, 1));
        in_flight += sent;
        progress = progress || sent > 0;
      }
    }
  }

  /// Sends up to `count` queued jobs to `w` in one message; returns how many.
  std::size_t send_jobs(WorkerState& w, std::size_t count) {
    std::vector<PreparedJob> msg_jobs;
    std::vector<std::uint64_t> kept;  // jobs that crashed on w wait for another worker
    std::vector<Journal::Dispatch> journaled;
    // Exact size of the message so far: it must fit max_message_bytes with the scenario in it.
    std::size_t bytes = jobs_header_bytes_ + (w.knows_scenario ? 0 : scenario_bytes_);
    const auto now = Clock::now();
    const auto deadline_step = std::chrono::duration<double>(scenario_.timeout_s);
    while (!queue_.empty() && msg_jobs.size() < count) {
      const std::uint64_t id = queue_.front();
      queue_.pop_front();
      const auto found = jobs_.find(id);
      if (found == jobs_.end()) continue;  // finished and forgotten
      JobState& job = found->second;
      job.queued = false;
      if (job.done || !job.holder.empty()) continue;
      // A held answer waits for a worker that has not answered it (docs/security.md).
      if ((job.excluded.contains(w.identity) && someone_else_can_take(job, w.identity)) ||
          (!job.held.empty() && (job.excluded.contains(w.identity) || answered_by(job, w)))) {
        kept.push_back(id);
        job.queued = true;
        continue;
      }
      const std::size_t entry = job_entry_bytes(job.genes_json);
      if (!msg_jobs.empty() && bytes + entry > options_.max_message_bytes) {
        queue_.push_front(id);
        job.queued = true;
        break;
      }
      bytes += entry;
      const std::size_t ahead = w.in_flight.size() / static_cast<std::size_t>(w.slots);
      job.deadline = now + std::chrono::duration_cast<Clock::duration>(
                               deadline_step * static_cast<double>(ahead + 1) +
                               std::chrono::duration<double>(options_.deadline_slack_s));
      job.holder = w.identity;
      job.holder_incarnation = w.incarnation;
      job.assignees.insert(w.identity);
      ++job.dispatches;
      w.in_flight.insert(id);
      journaled.push_back(Journal::Dispatch{id, job.genes_json, job.dispatches, !job.journaled});
      job.journaled = true;
      msg_jobs.push_back(PreparedJob{id, job.genes_json});
    }
    for (auto it = kept.rbegin(); it != kept.rend(); ++it) queue_.push_front(*it);
    if (msg_jobs.empty()) return 0;
    journal_->append(
        Journal::dispatch_line(run_id_, w.name, journaled));  // on disk before the worker can answer
    const std::size_t sent = msg_jobs.size();
    const std::string payload =
        encode_jobs(run_id_, w.protocol == 1 ? hash_v1_ : hash_,
                    w.knows_scenario ? nullptr : &scenario_.source, msg_jobs, w.protocol);
    if (!send_payload(w.identity, payload)) return 0;
    w.knows_scenario = true;
    return sent;
  }

  // ---- messaging --------------------------------------------------------------------------

  /// False (and the worker removed) when the peer is gone.
  bool send_to(const std::string& identity, const Message& message, int version = 0) {
    if (version == 0) {
      const auto w = workers_.find(identity);
      version = w == workers_.end() ? kProtocolVersion : w->second.protocol;
    }
    return send_payload(identity, encode(message, version));
  }

  bool send_payload(const std::string& identity, const std::string& payload) {
    try {
      router_.send(zmq::buffer(identity), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      router_.send(zmq::buffer(payload), zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      if (workers_.contains(identity)) {
        log("cannot reach " + worker_name(identity) + " (" + e.what() + "); dropping it");
        // EHOSTUNREACH: its connection is gone (the process died or closed it).
        if (e.num() == EHOSTUNREACH) {
          remove_worker(identity, "dead", "connection lost");
        } else {
          remove_worker(identity, "unreachable", e.what());
        }
      }
      return false;
    }
    if (const auto w = workers_.find(identity); w != workers_.end()) w->second.last_sent = Clock::now();
    return true;
  }

  void poll(std::chrono::milliseconds timeout) {
    std::vector<zmq::pollitem_t> items{{static_cast<void*>(router_), 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, timeout);
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
    }
  }

  void receive_all() {
    for (int budget = 0; budget < 10000; ++budget) {
      std::vector<zmq::message_t> frames;
      try {
        zmq::message_t first;
        if (!router_.recv(first, zmq::recv_flags::dontwait)) return;
        frames.push_back(std::move(first));
        while (frames.back().more()) {
          zmq::message_t next;
          (void)router_.recv(next, zmq::recv_flags::none);
          frames.push_back(std::move(next));
        }
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) return;
        throw;
      }
      const std::string identity = frames[0].to_string();
      if (frames.size() != 2) {
        log("dropped message from " + worker_name(identity) + ": expected 1 frame, got " +
            std::to_string(frames.size() - 1));
        continue;
      }
      peer_address_ = frame_property(frames[1], "Peer-Address");
      peer_key_id_ = frame_property(frames[1], "User-Id");
      // A banned connection (caught forging, or its key removed from the allow-list): whatever
      // it says is refused, and it is told why.
      if (const auto ban = banned_identities_.find(identity); ban != banned_identities_.end()) {
        send_payload(identity, encode(RefusedMsg{ban->second}, kProtocolVersion));
        continue;
      }
      handle(identity, frames[1].to_string_view(), peer_key_id_);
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
        refuse(identity, nullptr, version, "malformed hello: " + *problem);
        return;
      }
      log("dropped message from " + worker_name(identity) + ": " + e.what());
      return;
    }
    const auto now = Clock::now();
    if (std::holds_alternative<StatusRequestMsg>(message)) {  // a `gripfarm status` client
      send_payload(identity, encode(StatusMsg{status_now()}, version));
      return;
    }
    if (finished_) {  // the run is over: every worker hears so, whatever it says
      if (workers_.contains(identity)) remove_worker(identity, "finished");
      send_payload(identity, encode(FinishedMsg{run_id_}, version));
      return;
    }
    if (const auto* hello = std::get_if<HelloMsg>(&message)) {
      if (const auto ban = key.empty() ? untrusted_keys_.end() : untrusted_keys_.find(key);
          ban != untrusted_keys_.end()) {
        banned_identities_.emplace(identity, ban->second);
        refuse(identity, hello, version, ban->second);
        return;
      }
      if (const auto why = hello_refusal(*hello)) {
        refuse(identity, hello, version, *why);
        return;
      }
      register_worker(identity, *hello, now, version);
      // The welcome can fail (the peer already gone) and remove the worker again.
      if (const auto joined = workers_.find(identity); joined != workers_.end())
        joined->second.key = key;
      return;
    }
    const auto it = workers_.find(identity);
    if (it == workers_.end()) {
      log("message (" + message_type(message) + ") from " + worker_name(identity) + "; asking it to say hello");
      send_to(identity, ReconnectMsg{}, version);
      return;
    }
    WorkerState& w = it->second;
    w.last_heard = now;
    w.member.last_seen_unix = unix_seconds_now();
    if (const auto* results = std::get_if<ResultsMsg>(&message)) {
      on_results(w, *results);
    } else if (const auto* reject = std::get_if<RejectMsg>(&message)) {
      on_reject(w, *reject);
    } else if (std::holds_alternative<ByeMsg>(message)) {
      log(w.name + " said bye");
      remove_worker(identity, "bye");
    } else if (!std::holds_alternative<HeartbeatMsg>(message)) {
      log("dropped message from " + w.name + ": unexpected type " + message_type(message));
    }
  }

  void register_worker(const std::string& identity, const HelloMsg& hello, Clock::time_point now,
                       int version) {
    if (workers_.contains(identity)) remove_worker(identity, "restarted");  // its jobs are gone
    WorkerState w;
    w.identity = identity;
    w.name = hello.host + ":" + std::to_string(hello.pid);
    w.slots = hello.slots;
    w.protocol = version;
    w.incarnation = ++incarnations_;
    w.last_resort = dropped_names_.contains(w.name);
    w.last_heard = now;
    w.member = member_of(hello, version, peer_address_, peer_key_id_);
    w.member.id = "w" + std::to_string(w.incarnation);
    w.member.name = w.name;
    workers_log_->join(w.member);
    workers_.emplace(identity, std::move(w));
    lru_.push_front(identity);
    log(workers_.at(identity).name + " joined with " + std::to_string(hello.slots) + " slot(s); " +
        std::to_string(workers_.size()) + " worker(s)" +
        (version == kProtocolVersion
             ? std::string()
             : "; it speaks protocol " + std::to_string(version) + " (scenario hash " +
                   scenario_hash_for_protocol(scenario_, version) +
                   "; it sends no build id, so its physics cannot be checked)"));
    send_to(identity, WelcomeMsg{run_id_, static_cast<int>(options_.heartbeat.count()), options_.liveness,
                                 options_.max_message_bytes});
  }

  /// Forgets a worker (its jobs are re-queued); `reason` goes to workers.jsonl (docs/farm.md).
  /// `identity` by value: callers pass the worker's own `w.identity`, which erasing the worker
  /// frees (ASan caught the lru_ removal below reading it afterwards).
  void remove_worker(const std::string identity, const char* reason,
                     const std::string& detail = "") {
    const auto it = workers_.find(identity);
    if (it == workers_.end()) return;
    record_departure(it->second, reason, detail);
    std::vector<std::uint64_t> ids(it->second.in_flight.begin(), it->second.in_flight.end());
    std::sort(ids.rbegin(), ids.rend());  // keep ask order when pushing to the front
    for (std::uint64_t id : ids) {
      JobState& job = jobs_.at(id);
      job.holder.clear();
      enqueue(job, /*front=*/true);
    }
    if (!ids.empty()) log("re-queued " + std::to_string(ids.size()) + " job(s) of " + it->second.name);
    workers_.erase(it);
    lru_.erase(std::remove(lru_.begin(), lru_.end(), identity), lru_.end());
  }

  /// The job if `w` (this connection, since its last hello) holds it now; otherwise logs why not.
  JobState* job_held_by(const WorkerState& w, std::uint64_t job_id, const char* what) {
    const auto it = jobs_.find(job_id);
    if (it == jobs_.end() && recently_finished_set_.contains(job_id)) {
      log(std::string("ignored late duplicate ") + what + " for job " + std::to_string(job_id) +
          " from " + w.name + " (the job is finished)");
      return nullptr;
    }
    if (it == jobs_.end() || !it->second.assignees.contains(w.identity)) {
      log(std::string("dropped ") + what + " for job " + std::to_string(job_id) + " from " + w.name +
          ": never given to it");
      return nullptr;
    }
    if (it->second.done) {
      log(std::string("ignored late duplicate ") + what + " for job " + std::to_string(job_id) + " from " + w.name);
      return nullptr;
    }
    // An answer from an earlier hello on this connection, or for a job re-queued since, may be
    // stale or forged: only the current holder answers.
    if (it->second.holder != w.identity || it->second.holder_incarnation != w.incarnation) {
      log(std::string("dropped ") + what + " for job " + std::to_string(job_id) + " from " +
          w.name + ": not assigned to this connection now (re-queued or given to another worker)");
      return nullptr;
    }
    return &it->second;
  }

  void on_results(WorkerState& w, const ResultsMsg& msg) {
    // Answers of another run (a worker still holding work of an earlier coordinator on this
    // endpoint, or forged): none of them counts; the worker starts afresh.
    if (!msg.run_id.empty() && msg.run_id != run_id_) {
      log("dropped " + std::to_string(msg.results.size()) + " result(s) from " + w.name +
          ": they answer run " + msg.run_id + ", not this run " + run_id_ +
          "; asking it to say hello again");
      const std::string identity = w.identity;
      remove_worker(identity, "other_run", "results of run " + msg.run_id);
      send_to(identity, ReconnectMsg{});
      return;
    }
    // Journal first, then act: a result the optimiser has seen is always on disk.
    ++message_serial_;
    std::vector<std::pair<JobState*, EvalResult>> finals;
    std::vector<JobState*> retries;
    std::vector<Journal::Result> journaled;  // points into msg and finals: no reallocation
    std::vector<Liar> liars;                 // caught by --verify-share
    finals.reserve(msg.results.size());
    for (const auto& r : msg.results) {
      JobState* job = job_held_by(w, r.job_id, "result");
      if (job == nullptr) continue;
      w.missed_deadlines = 0;
      if (job->answered_in_message == message_serial_) {
        log("ignored duplicate result for job " + std::to_string(r.job_id) + " within one message from " + w.name);
        continue;
      }
      job->answered_in_message = message_serial_;
      if (std::string problem = implausibility_of(*job, r.result); !problem.empty()) {
        // Nothing of this message counts; the worker goes, its jobs go to others.
        drop_forger(w.identity, w.name, w.key, job->id, r.result.fitness, problem);
        return;
      }
      if (verification_takes(w, *job, r.result, liars)) continue;
      const bool crashed = r.result.penalised && r.result.reason == Reason::kCrashed;
      count_result(w.member, r.result);
      if (!crashed && r.result.reason != Reason::kTimeout) {
        eval_time_s_ = eval_time_s_ < 0 ? r.result.wall_time_s : 0.9 * eval_time_s_ + 0.1 * r.result.wall_time_s;
      }
      if (crashed && job->crash_attempts < 1) {
        journaled.push_back(Journal::Result{job->id, /*final=*/false, &r.result});
        retries.push_back(job);
        continue;
      }
      EvalResult result = r.result;
      if (crashed) {
        result = penalty_result(Reason::kCrashed, scenario_.penalties.crashed);
        result.wall_time_s = r.result.wall_time_s;
      }
      finals.emplace_back(job, std::move(result));
      journaled.push_back(Journal::Result{job->id, /*final=*/true, &finals.back().second});
    }
    if (!liars.empty() && drop_liars(liars, w.identity)) return;  // w lied: nothing of it counts
    if (!journaled.empty()) journal_->append(Journal::result_line(run_id_, w.name, journaled));
    for (JobState* job : retries) {
      ++job->crash_attempts;
      job->excluded.insert(w.identity);
      release(*job);
      log("job " + std::to_string(job->id) + " crashed on " + w.name + "; retrying once elsewhere");
      enqueue(*job, /*front=*/true);
    }
    for (auto& [job, result] : finals) {
      ++simulated_;
      finish(*job, result);
    }
  }

  void on_reject(WorkerState& w, const RejectMsg& msg) {
    for (std::uint64_t id : msg.job_ids) {
      JobState* job = job_held_by(w, id, "reject");
      if (job == nullptr) continue;
      if (msg.error == "unknown_scenario") {
        w.knows_scenario = false;
        release(*job);
        enqueue(*job, /*front=*/true);
      } else if (msg.error == "bad_scenario") {
        if (!w.disabled) log(w.name + " cannot use the scenario (" + msg.detail + "); no more jobs for it");
        w.disabled = true;
        release(*job);
        enqueue(*job, /*front=*/true);
      } else {  // bad_job: the evaluation threw; counts like a crash
        log("job " + std::to_string(id) + " rejected by " + w.name + ": " + msg.detail);
        EvalResult crashed = penalty_result(Reason::kCrashed, scenario_.penalties.crashed);
        ResultsMsg as_result;
        as_result.results.push_back(JobResult{id, crashed});
        on_results(w, as_result);
      }
    }
  }

  // ---- security (docs/security.md) --------------------------------------------------------

  /// CURVE on the ROUTER and the ZAP handler that admits the allow-list's keys.
  void start_security() {
    if (!options_.curve) return;
    if (options_.allow_list.empty())
      throw std::invalid_argument("--key needs --allow FILE: the workers' public keys");
    zap_ = std::make_unique<ZapAuthenticator>(
        context_, &router_, options_.allow_list,
        std::vector<std::string>{options_.curve->own.public_key},
        [](const std::string& text) { std::cerr << "gripfarm coordinator: " + text + "\n"; });
    apply_server_security(router_, *options_.curve);
  }


  /// A result that breaks the plausibility rule: journaled as evidence (never as a result),
  /// logged, and its worker dropped for the rest of the run (its key refused at the next
  /// handshake); its jobs, this one included, are re-queued for the others.
  /// Takes its strings by value: they may be the dropped worker's own, which remove_worker frees.
  void drop_forger(std::string identity, std::string name, std::string key, std::uint64_t job_id,
                   double fitness, const std::string& problem) {
    journal_->append(Journal::implausible_line(run_id_, name, key, job_id, fitness, problem));
    log("implausible result for job " + std::to_string(job_id) + " from " + name +
        (key.empty() ? "" : " (key " + key + ")") + ": " + problem +
        "; dropping the worker for the rest of the run, its jobs go to others");
    // Banned by what the peer cannot choose: its CURVE key, and this connection; never by the
    // host:pid it announced (an impersonator could get an honest worker banned).
    const std::string reason = "banned for the rest of run " + run_id_ + ": its result for job " +
                               std::to_string(job_id) + " broke the plausibility rule (" +
                               problem + ")";
    if (!key.empty()) {
      untrusted_keys_.emplace(key, reason);
      if (zap_) zap_->deny(key);
    }
    banned_identities_.emplace(identity, reason);
    ++refusals_;
    const auto w = workers_.find(identity);
    send_payload(identity,
                 encode(RefusedMsg{reason}, w == workers_.end() ? kProtocolVersion : w->second.protocol));
    remove_worker(identity, "implausible", problem);  // if still connected
  }

  /// After an allow-list reload: a connected worker whose key the list no longer admits is cut
  /// off at once: told why (`refused`), its jobs re-queued, its connection refused from then on.
  void cut_off_revoked_keys() {
    if (!zap_) return;
    const std::size_t reloads = zap_->counters().reloads;
    if (reloads == seen_reloads_) return;
    seen_reloads_ = reloads;
    std::vector<std::string> revoked;
    for (const auto& [id, w] : workers_)
      if (!w.key.empty() && !zap_->admits(w.key)) revoked.push_back(id);
    for (const std::string& id : revoked) {
      const WorkerState& w = workers_.at(id);
      const std::string reason =
          "key " + w.key + " is no longer in the allow-list " + options_.allow_list;
      log("cutting off " + w.name + ": " + reason + "; its jobs go to others");
      banned_identities_.emplace(id, reason);
      ++refusals_;
      send_payload(id, encode(RefusedMsg{reason}, w.protocol));
      remove_worker(id, "revoked", reason);
    }
  }

  /// The give-up rule (docs/farm.md): no usable worker for options.give_up_heartbeats heartbeats
  /// while every worker that called meanwhile was refused or banned (at least one): the run
  /// stops, resumable, instead of waiting for ever.
  void check_usable_workers(Clock::time_point now) {
    const bool usable = std::any_of(workers_.begin(), workers_.end(),
                                    [](const auto& e) { return !e.second.disabled; });
    if (usable || options_.give_up_heartbeats <= 0) {
      last_usable_ = now;
      refusals_at_last_usable_ = refusals_;
      return;
    }
    if (refusals_ == refusals_at_last_usable_) return;  // nobody refused: workers may yet come
    if (now - last_usable_ < options_.heartbeat * options_.give_up_heartbeats) return;
    no_usable_worker_ = true;
    log("error: no usable worker for " + std::to_string(options_.give_up_heartbeats) +
        " heartbeats, and every worker that called meanwhile was refused or banned (" +
        std::to_string(refusals_ - refusals_at_last_usable_) +
        " refusal(s), see workers.jsonl); stopping with a checkpoint: fix or replace the "
        "workers and resume with --resume (run dir " + paths_.dir + ")");
  }

  // ---- --verify-share (coordinator/verification.hpp) --------------------------------------

  struct Liar {
    JobState::HeldAnswer answer;
    std::uint64_t job_id{0};
    double agreed_fitness{0};
  };

  /// Holds a chosen design's answer until another worker's agrees; a disagreement goes to a
  /// third. True when it took the answer (nothing more is done with it here).
  bool verification_takes(WorkerState& w, JobState& job, const EvalResult& r,
                          std::vector<Liar>& liars) {
    if (job.held.empty() &&
        (options_.verify_share <= 0 || !comparable(r) ||
         !chosen_for_verification(scenario_.seed, job.genes, options_.verify_share)))
      return false;
    if (answered_by(job, w)) {  // the same worker again (send_jobs avoids it): no evidence
      release(job);
      enqueue(job, /*front=*/true);
      return true;
    }
    job.held.push_back({r, w.identity, w.name, w.key});
    std::vector<EvalResult> answers;
    for (const auto& h : job.held) answers.push_back(h.result);
    const VerifyDecision d = decide(answers);
    if (d.verdict == Verdict::kNeedAnother || job.held.size() == 1) {
      if (job.held.size() == 2) {
        log("job " + std::to_string(job.id) + ": " + job.held[0].name + " and " + w.name +
            " disagree (fitness " + format(job.held[0].result.fitness) + " vs " +
            format(r.fitness) + "); a third worker decides");
      }
      if (job.held.size() == 3) job.held.pop_back();  // not comparable: ask yet another
      release(job);
      job.excluded.insert(w.identity);
      enqueue(job, /*front=*/true);
      return true;
    }
    for (const std::size_t i : d.liars)
      liars.push_back({job.held[i], job.id, job.held[d.accepted].result.fitness});
    accept_held(job, d.accepted);
    return true;
  }

  /// True when `w` (this connection, its key or its host:pid) gave one of the job's held answers.
  static bool answered_by(const JobState& job, const WorkerState& w) {
    return std::any_of(job.held.begin(), job.held.end(), [&](const JobState::HeldAnswer& h) {
      return h.identity == w.identity || h.name == w.name || (!w.key.empty() && h.key == w.key);
    });
  }

  void accept_held(JobState& job, std::size_t index) {
    const JobState::HeldAnswer h = job.held[index];
    job.held.clear();
    journal_->append(Journal::result_line(run_id_, h.name, {Journal::Result{job.id, true, &h.result}}));
    ++simulated_;
    finish(job, h.result);
  }

  /// Drops the workers caught lying; true when `sender` is one of them.
  bool drop_liars(const std::vector<Liar>& liars, const std::string& sender) {
    bool sender_lied = false;
    for (const Liar& l : liars) {
      sender_lied = sender_lied || l.answer.identity == sender;
      if (banned_identities_.contains(l.answer.identity)) continue;  // caught twice in one message
      char text[160];
      std::snprintf(text, sizeof text,
                    "--verify-share: its answer (fitness %.17g) differs bit for bit from the one "
                    "two other workers gave (fitness %.17g)",
                    l.answer.result.fitness, l.agreed_fitness);
      drop_forger(l.answer.identity, l.answer.name, l.answer.key, l.job_id, l.answer.result.fitness,
                  text);
      // Its other held answers are no evidence: those designs are verified afresh.
      for (auto& [id, job] : jobs_) {
        std::erase_if(job.held, [&](const JobState::HeldAnswer& h) {
          return h.identity == l.answer.identity;
        });
      }
    }
    return sender_lied;
  }

  // ---- timers -----------------------------------------------------------------------------

  /// Paranoid Pirate: heartbeat idle workers, bury the ones silent for `liveness` beats.
  void check_workers(Clock::time_point now) {
    std::vector<std::string> dead, idle;
    for (const auto& [id, w] : workers_) {
      if (now - w.last_heard > options_.heartbeat * options_.liveness) {
        dead.push_back(id);
      } else if (now - w.last_sent >= options_.heartbeat) {
        idle.push_back(id);
      }
    }
    for (const auto& id : idle) send_to(id, HeartbeatMsg{});  // may remove the worker: not while iterating
    for (const auto& id : dead) {
      if (!workers_.contains(id)) continue;
      log(worker_name(id) + " missed " + std::to_string(options_.liveness) + " heartbeats; declared dead");
      remove_worker(id, "dead", "silent for " + std::to_string(options_.liveness) + " heartbeats");
    }
  }

  void check_deadlines(Clock::time_point now) {
    if (now - last_deadline_check_ < std::chrono::milliseconds(50)) return;
    last_deadline_check_ = now;
    std::vector<std::uint64_t> late;
    for (const auto& [id, w] : workers_) {
      for (std::uint64_t job_id : w.in_flight) {
        if (jobs_.at(job_id).deadline < now) late.push_back(job_id);
      }
    }
    std::sort(late.rbegin(), late.rend());
    std::vector<std::string> to_drop;
    for (std::uint64_t job_id : late) {
      JobState& job = jobs_.at(job_id);
      WorkerState& w = workers_.at(job.holder);
      release(job);
      job.excluded.insert(w.identity);
      if (++w.missed_deadlines == options_.drop_after_deadlines) to_drop.push_back(w.identity);
      if (++job.requeues > options_.max_requeues) {
        lose(job, w.name);
        continue;
      }
      log("job " + std::to_string(job_id) + " on " + w.name + " passed its deadline; re-queued (" +
          std::to_string(job.requeues) + " of " + std::to_string(options_.max_requeues) +
          " re-queues)");
      enqueue(job, /*front=*/true);
    }
    for (const std::string& identity : to_drop) {
      log(worker_name(identity) + " let " + std::to_string(options_.drop_after_deadlines) +
          " job deadlines pass in a row without answering; dropped (if it joins again, it"
          " gets jobs only when no other worker can take them)");
      dropped_names_.insert(worker_name(identity));
      remove_worker(identity, "deadlines");
    }
  }

  /// A job no worker answered in time, max_requeues + 1 times: final, scored like a timeout.
  void lose(JobState& job, const std::string& last_worker) {
    if (job.held.size() == 1) {  // the re-evaluation never came back: the first answer stands
      log("job " + std::to_string(job.id) + " not verified: its re-evaluation was never answered");
      accept_held(job, 0);
      return;
    }
    EvalResult result =
        penalty_result(Reason::kLost, scenario_.penalties.timeout);
    log("job " + std::to_string(job.id) + " on " + last_worker + " passed its deadline " +
        std::to_string(job.requeues) + " times; scored lost (penalties.timeout " +
        format(result.fitness) + ")");
    journal_->append(Journal::result_line(run_id_, last_worker, {Journal::Result{job.id, true, &result}}));
    finish(job, result);
  }

  // ---- membership (coordinator/membership.hpp) --------------------------------------------

  /// Answers a hello with `refused` (the worker exits), logs it and records it in workers.jsonl.
  void refuse(const std::string& identity, const HelloMsg* hello, int version,
              const std::string& reason) {
    MemberRecord m =
        hello != nullptr ? member_of(*hello, version, peer_address_, peer_key_id_) : MemberRecord{};
    if (hello == nullptr) {
      m.address = peer_address_;
      m.key_id = peer_key_id_;
      m.protocol = version;
    }
    const std::string who =
        hello != nullptr ? m.name : "unknown peer " + printable_identity(identity);
    log("refused " + who + (m.address.empty() ? "" : " at " + m.address) + ": " + reason);
    ++refusals_;
    workers_log_->refused(m, reason);
    if (workers_.contains(identity)) remove_worker(identity, "refused");
    send_payload(identity, encode(RefusedMsg{reason}, version));
  }

  void record_departure(WorkerState& w, const char* reason, const std::string& detail) {
    w.member.left_reason = reason;
    w.member.left_detail = detail;
    w.member.left_unix = unix_seconds_now();
    workers_log_->leave(w.member);
    departed_.push_back(w.member);
    if (departed_.size() > 256) departed_.pop_front();
  }

  /// A string property of a received frame (ZeroMQ metadata), "" when it has none.
  static std::string frame_property(const zmq::message_t& frame, const char* name) {
    const char* value = zmq_msg_gets(frame.handle(), name);
    return value == nullptr ? std::string() : std::string(value);
  }

  nlohmann::json status_now() const {
    RunStatus run;
    run.state = finished_ ? "finished" : (ended_state_.empty() ? "running" : ended_state_);
    run.run_id = run_id_;
    run.scenario = scenario_.name;
    run.endpoint = endpoint_;
    run.run_dir = paths_.dir;
    run.pid = ::getpid();
    char host[256] = {};
    if (::gethostname(host, sizeof host - 1) == 0) run.host = host;
    const auto& history = optimizer_->history();
    run.generation = static_cast<int>(history.size());
    run.generations = scenario_.ga.generations;
    if (!history.empty()) run.best_fitness = history.back().best_so_far;
    run.evaluations = told_;
    run.simulated = simulated_;
    run.timeouts = timeouts_;
    run.crashes = crashes_;
    run.lost = lost_;
    run.started_unix = started_unix_;
    run.elapsed_s = std::chrono::duration<double>(Clock::now() - start_).count();
    std::vector<MemberRecord> connected;
    for (const auto& [id, w] : workers_) {
      connected.push_back(w.member);
      connected.back().in_flight = w.in_flight.size();
    }
    std::sort(connected.begin(), connected.end(), [](const MemberRecord& a, const MemberRecord& b) {
      return a.joined_unix < b.joined_unix;
    });
    return status_document(run, connected, departed_);
  }

  void write_status() {
    try {
      write_status_file(paths_.dir + "/status.json", status_now());
    } catch (const std::exception& e) {
      if (!status_failed_) log(std::string("cannot write the status file: ") + e.what());
      status_failed_ = true;
    }
  }

  void maybe_write_status(Clock::time_point now) {
    if (now - last_status_ < std::chrono::seconds(1)) return;
    last_status_ = now;
    write_status();
  }

  /// The run ended ("finished" or "stopped"): tell every worker (a finished run) and record
  /// their departure; a finished coordinator then answers `finished` for
  /// options.finished_linger_s to any worker that still calls.
  void end_membership(const char* state, const std::atomic<bool>& stop) {
    ended_state_ = state;
    finished_ = ended_state_ == "finished";
    std::vector<std::string> ids;
    for (const auto& [id, w] : workers_) ids.push_back(id);
    for (const auto& id : ids) {
      if (finished_) send_to(id, FinishedMsg{run_id_});
      remove_worker(id, state);
    }
    // Closing the socket with linger 0 would discard `finished` messages not yet on the wire.
    if (finished_ && !ids.empty()) router_.set(zmq::sockopt::linger, 200);
    write_status();
    if (!finished_ || options_.finished_linger_s <= 0) return;
    const auto until =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options_.finished_linger_s));
    while (!stop && Clock::now() < until) {
      poll(std::chrono::milliseconds(50));
      receive_all();
    }
  }

  /// Held from before the run dir is touched until every other member is gone (declared first,
  /// destroyed last: the journal is closed and synced before another coordinator may take over).
  std::unique_ptr<RunDirLock> lock_;
  std::unique_ptr<WorkersLog> workers_log_;
  std::deque<MemberRecord> departed_;       ///< the last 256 workers that left, oldest first
  std::string peer_address_, peer_key_id_;  ///< of the message being handled
  Clock::time_point last_status_{};
  double started_unix_{unix_seconds_now()};
  bool status_failed_{false};
  bool finished_{false};     ///< the run finished: every message is answered with `finished`
  std::string ended_state_;  ///< "finished" or "stopped" once the loop ended

  Scenario scenario_;
  CoordinatorOptions options_;
  std::unique_ptr<Optimizer> optimizer_;
  RunPaths paths_;
  std::string hash_;
  std::string hash_v1_;  ///< what protocol-1 workers expect (docs/protocol.md, "Version 1 peers")
  std::string run_id_;
  std::unique_ptr<Journal> journal_;
  std::unique_ptr<HistoryWriter> history_;

  ResultCache cache_;
  /// Designs entered into the cache (one evicted and simulated again counts twice).
  long long unique_designs_{0};
  std::size_t checkpointed_generations_{0};
  long long checkpointed_told_{-1};
  std::uint64_t checkpointed_offset_{0};
  Clock::time_point last_checkpoint_{};
  std::unordered_map<GeneKey, int, GeneKeyHash> replay_crashes_;
  std::unordered_map<std::uint64_t, JobState> jobs_;
  std::unordered_map<GeneKey, std::uint64_t, GeneKeyHash> active_by_key_;
  std::unordered_map<std::uint64_t, std::vector<std::uint64_t>> waiting_;  ///< job -> waiters
  RobustDesigns robust_designs_;  ///< designs awaiting their cases' results
  std::deque<std::uint64_t> queue_;
  std::vector<std::uint64_t> finished_jobs_;  ///< finished since the loop's last turn
  std::deque<std::uint64_t> recently_finished_;
  std::unordered_set<std::uint64_t> recently_finished_set_;
  std::map<std::string, WorkerState> workers_;
  std::deque<std::string> lru_;
  std::uint64_t next_job_id_{1};

  zmq::context_t context_{1};
  zmq::socket_t router_{context_, zmq::socket_type::router};
  std::string endpoint_;
  std::unique_ptr<ZapAuthenticator> zap_;  ///< with CURVE: who may connect (docs/security.md)
  /// Workers caught forging, by CURVE key, and connections banned (forgers, revoked keys): what
  /// they send is refused with the reason (docs/security.md).
  std::map<std::string, std::string> untrusted_keys_, banned_identities_;
  std::size_t seen_reloads_{0};  ///< allow-list reloads handled by cut_off_revoked_keys()
  /// The give-up rule: refusals and bans this session, and when a usable worker was last seen.
  long long refusals_{0}, refusals_at_last_usable_{0};
  Clock::time_point last_usable_{Clock::now()};
  bool no_usable_worker_{false};

  double eval_time_s_{-1};
  long long told_{0}, timeouts_{0}, crashes_{0}, simulated_{0};
  /// The run's figures before this session (docs/journal.md, "Figures across resumes").
  CheckpointState checkpoint_figures_;  ///< only its simulated / session fields are used
  long long earlier_simulated_{0};
  double earlier_sessions_s_{0};
  Clock::time_point session_start_{Clock::now()};  ///< when this session's start line was written
  double session_start_t_{-1};
  bool already_finished_{false};
  nlohmann::json finished_result_;
  std::size_t generations_written_{0};
  std::uint64_t message_serial_{0};
  std::uint64_t incarnations_{0};
  std::set<std::string> dropped_names_;  ///< host:pid of workers dropped for missed deadlines
  long long lost_{0};
  std::size_t jobs_header_bytes_{0};  ///< a jobs message with no job and no scenario
  std::size_t scenario_bytes_{0};     ///< what the scenario document adds to it
  Clock::time_point start_{Clock::now()};
  long long told_at_start_{0};   ///< told_ when run() began (a resume's replay excluded)
  int generations_at_start_{0};  ///< generations restored when run() began
  Clock::time_point last_deadline_check_{};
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
