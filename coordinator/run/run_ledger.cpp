#include "coordinator/run/run_ledger.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "common/lift_verdict.hpp"
#include "coordinator/optimizers/state_io.hpp"
#include "coordinator/run/robust_result.hpp"

namespace gripfarm {

std::string random_run_id() {
  std::random_device rd;
  std::uniform_int_distribution<std::uint64_t> d;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(d(rd)));
  return buf;
}

RunLedger::RunLedger(const Scenario& scenario, LedgerOptions options, Log log)
    : scenario_(scenario),
      options_(std::move(options)),
      log_(std::move(log)),
      paths_{options_.run_dir},
      hash_(gripfarm::scenario_hash(scenario_)) {}

RunLedger::~RunLedger() = default;

void RunLedger::lock_if_it_exists() {
  if (!lock_ && std::filesystem::is_directory(options_.run_dir))
    lock_ = std::make_unique<RunDirLock>(options_.run_dir);
}

void RunLedger::lock() {
  if (!lock_) lock_ = std::make_unique<RunDirLock>(options_.run_dir);
}

RunLedger::Opened RunLedger::open(std::unique_ptr<Optimizer>& optimizer, ResultCache& cache,
                                  const OptimizerFactory& fresh_optimizer) {
  JournalReplay replay;
  Opened opened;
  bool checkpoint_ignored = false;
  if (options_.resume) {
    snapshot_crc_ = scenario_snapshot_crc(paths_);
    JournalReadOptions read_options;
    read_options.repair = options_.repair;
    CheckpointState checkpointed;  // its figures and session fields, once restored
    // Back to an empty run replaying the whole journal (a fresh optimiser, an empty cache).
    const auto start_over = [&] {
      opened.restored = false;
      replay = JournalReplay{};
      read_options.offset = 0;
      read_options.run_id.clear();
      figures_ = RunFigures{};
      checkpointed = CheckpointState{};
      cache.clear();
      optimizer = fresh_optimizer();
    };
    try {
      opened.restored = restore_checkpoint(*optimizer, cache, checkpointed, replay, read_options);
      if (opened.restored)
        withdrawals_ = read_withdrawals(paths_.journal(), run_id_, read_options.offset);
    } catch (const JournalError& e) {
      if (!options_.repair) throw;
      log_(std::string("--repair: ignoring the checkpoint: ") + e.what());
      checkpoint_ignored = true;
      start_over();
    }
    read_journal(paths_.journal(), read_options, cache, replay);
    // A withdrawal met in the lines read: results before it entered the cache (and a checkpoint
    // before it holds them), so the whole journal is replayed again without the withdrawn ones.
    if (!replay.withdrawals.empty()) {
      for (const JournalWithdrawal& w : replay.withdrawals)
        read_options.withdrawn.insert(w.job_ids.begin(), w.job_ids.end());
      log_("the journal withdraws " + std::to_string(read_options.withdrawn.size()) +
           " result(s) of caught liars; replaying it without them" +
           (opened.restored ? " (the checkpoint predates the withdrawal: ignored)" : ""));
      start_over();
      read_journal(paths_.journal(), read_options, cache, replay);
      withdrawals_ = replay.withdrawals;
    }
    for (const JournalWithdrawal& w : withdrawals_) withdrawn_.insert(w.job_ids.begin(), w.job_ids.end());
    if (run_id_.empty()) run_id_ = replay.run_id.empty() ? random_run_id() : replay.run_id;
    figures_.unique_designs += replay.results;
    replay_crashes_ = std::move(replay.crash_attempts);
    add_earlier_sessions(replay, opened.restored, checkpointed);
    log_("resuming run " + run_id_ + ": " +
         (opened.restored ? "checkpoint at journal byte " + std::to_string(read_options.offset) +
                                " (" + std::to_string(optimizer->history().size()) +
                                " generations), "
                          : std::string("no checkpoint, ")) +
         std::to_string(replay.results) + " results read from the journal, " +
         std::to_string(replay.repaired_lines) + " damaged lines skipped");
  } else {
    prepare_fresh_run_dir(paths_);
    std::filesystem::remove(paths_.checkpoint());  // a stale one must never be restored
    snapshot_crc_ = write_scenario_snapshot(paths_, scenario_);
    run_id_ = random_run_id();
  }
  // A restored checkpoint set max_job_id to its next id - 1; the journal only raises it.
  opened.next_job_id = replay.max_job_id + 1;
  opened.repaired = replay.repaired_lines > 0 || checkpoint_ignored;
  valid_journal_bytes_ = replay.valid_bytes;
  return opened;
}

void RunLedger::withdraw(JournalWithdrawal withdrawal) {
  journal_->append(Journal::withdrawal_line(run_id_, withdrawal));
  journal_->sync();  // a resume must never bring the withdrawn results back
  withdrawn_.insert(withdrawal.job_ids.begin(), withdrawal.job_ids.end());
  withdrawals_.push_back(std::move(withdrawal));
}

void RunLedger::replay_without_withdrawn(std::unique_ptr<Optimizer>& optimizer, ResultCache& cache,
                                         const OptimizerFactory& fresh_optimizer) {
  JournalReadOptions read_options;
  read_options.run_id = run_id_;
  read_options.repair = true;  // what this session's resume skipped stays skipped
  read_options.quiet = true;
  read_options.withdrawn = withdrawn_;
  JournalReplay replay;
  cache.clear();
  read_journal(paths_.journal(), read_options, cache, replay);
  optimizer = fresh_optimizer();
  // Told again as the fresh optimiser asks; the simulations the journal still holds stay counted.
  figures_.told = figures_.timeouts = figures_.crashes = figures_.lost = 0;
  figures_.unique_designs = replay.results;
  figures_.simulated = std::max(0LL, replay.simulated - figures_.simulated_before);
  replay_crashes_ = std::move(replay.crash_attempts);
  // The history is the new optimiser's, rewritten from its first generation.
  history_ = std::make_unique<HistoryWriter>(paths_, scenario_);
  generations_written_ = 0;
  checkpointed_generations_ = 0;
  checkpointed_told_ = -1;
}

std::optional<nlohmann::json> RunLedger::finished_result() const {
  std::ifstream in(paths_.result());
  if (!in) return std::nullopt;
  nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
  // A document without this run's id as a string (another run's, or damaged) is not the result.
  if (!doc.is_object()) return std::nullopt;
  const auto id = doc.find("run_id");
  if (id == doc.end() || !id->is_string() || id->get_ref<const std::string&>() != run_id_)
    return std::nullopt;
  return doc;
}

void RunLedger::leave_untouched() { lock_->restore_previous_holder(); }

void RunLedger::start_session() {
  journal_ = std::make_unique<Journal>(paths_.journal(), valid_journal_bytes_, run_id_);
  const std::string start =
      Journal::start_line(run_id_, hash_, snapshot_crc_, scenario_.seed, options_.resume);
  session_start_ = Clock::now();
  session_start_t_ = Journal::now_t();
  journal_->append(start);
  journal_->sync();
  history_ = std::make_unique<HistoryWriter>(paths_, scenario_);
}

double RunLedger::session_s() const {
  return journal_ ? std::chrono::duration<double>(Clock::now() - session_start_).count() : 0.0;
}

// ---- figures across sessions (docs/journal.md, "Figures across resumes") -------------------

/// Folds what the checkpoint and the journal tail say about earlier sessions into the run's
/// figures: results simulated, and each session's wall time from its start line to its last
/// line with a time (to the millisecond); a session that stopped, or finished past
/// kFinalCheckpointJournalBytes, checkpointed its whole time.
void RunLedger::add_earlier_sessions(const JournalReplay& replay, bool restored,
                                     const CheckpointState& checkpointed) {
  figures_.simulated_before = checkpointed.figures.simulated_total() + replay.simulated;
  const auto span = [](double from, double to) {
    return from >= 0 && to >= from ? to - from : 0.0;
  };
  double checkpointed_session = restored ? checkpointed.session_s : 0.0;
  std::size_t i = 0;
  if (!replay.sessions.empty() && replay.sessions[0].start_t < 0) {  // continues the checkpoint's
    checkpointed_session = std::max(checkpointed_session,
                                    span(checkpointed.session_start_t, replay.sessions[0].last_t));
    i = 1;
  }
  earlier_sessions_s_ = checkpointed.earlier_sessions_s + checkpointed_session;
  for (; i < replay.sessions.size(); ++i)
    earlier_sessions_s_ += span(replay.sessions[i].start_t, replay.sessions[i].last_t);
}

// ---- checkpoints (coordinator/run/checkpoint.hpp) ------------------------------------------

/// Restores the run dir's checkpoint, if any, and points `read_options` past what it covers.
/// Throws JournalError for a damaged one or one that does not fit this run.
bool RunLedger::restore_checkpoint(Optimizer& optimizer, ResultCache& cache,
                                   CheckpointState& state, JournalReplay& replay,
                                   JournalReadOptions& read_options) {
  if (!read_checkpoint(paths_.checkpoint(), state, cache)) return false;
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
    optimizer.restore(in);
    in.finish();
  } catch (const std::runtime_error& e) {
    throw JournalError(where + "damaged checkpoint (" + e.what() + ")");
  }
  run_id_ = state.run_id;
  figures_ = state.figures;
  replay.open_jobs = std::move(state.open_jobs);
  replay.crash_attempts = std::move(state.crash_attempts);
  replay.max_job_id = state.next_job_id - 1;
  read_options.offset = state.journal_offset;
  read_options.run_id = state.run_id;
  checkpointed_told_ = figures_.told;  // nothing new to checkpoint until something is told
  checkpointed_offset_ = state.journal_offset;
  return true;
}

void RunLedger::maybe_checkpoint(const Optimizer& optimizer, const JobTable& jobs,
                                 const ResultCache& cache) {
  if (options_.checkpoint_s <= 0 || optimizer.history().size() <= checkpointed_generations_)
    return;
  if (std::chrono::duration<double>(Clock::now() - last_checkpoint_).count() <
          options_.checkpoint_s &&
      journal_->size() - checkpointed_offset_ < kCheckpointJournalBytes)
    return;
  write_checkpoint(optimizer, jobs, cache);
}

bool RunLedger::checkpoint_due_at_end(bool finished) const {
  if (options_.checkpoint_s <= 0 || figures_.told == checkpointed_told_) return false;
  return !finished || journal_->size() - checkpointed_offset_ > kFinalCheckpointJournalBytes;
}

void RunLedger::write_checkpoint(const Optimizer& optimizer, const JobTable& jobs,
                                 const ResultCache& cache) {
  // The checkpoint never covers journal bytes a power cut could lose (unless --sync none).
  journal_->sync_at(SyncPoint::kCheckpoint);
  CheckpointState state;
  state.run_id = run_id_;
  state.scenario_hash = hash_;
  state.journal_offset = journal_->size();
  state.next_job_id = jobs.next_id();
  state.figures = figures_;  // everything simulated so far counts as before the next session
  state.figures.simulated_before = figures_.simulated_total();
  state.figures.simulated = 0;
  state.earlier_sessions_s = earlier_sessions_s_;
  state.session_start_t = session_start_t_;
  state.session_s = session_s();
  StateWriter out;
  optimizer.checkpoint(out);
  state.optimizer_state = out.text();
  for (const auto& [id, job] : jobs.all()) {
    if (job.done) continue;
    state.open_jobs.emplace(id, job.key);
    if (job.crash_attempts > 0) state.crash_attempts[job.key] = job.crash_attempts;
  }
  for (const auto& [key, attempts] : replay_crashes_) state.crash_attempts.emplace(key, attempts);
  try {
    gripfarm::write_checkpoint(paths_.checkpoint(), state, cache);
  } catch (const std::exception& e) {  // the journal alone still resumes the run
    log_(std::string("checkpoint not written: ") + e.what());
  }
  checkpointed_generations_ = optimizer.history().size();
  checkpointed_told_ = figures_.told;
  checkpointed_offset_ = state.journal_offset;
  last_checkpoint_ = Clock::now();
}

void RunLedger::write_new_generations(const Optimizer& optimizer, double elapsed_s,
                                      const std::function<void(std::size_t)>& on_generation) {
  const auto& history = optimizer.history();
  if (history.size() <= generations_written_) return;
  journal_->sync_at(SyncPoint::kGenerationEnd);  // durable once per generation (--sync)
  for (; generations_written_ < history.size(); ++generations_written_) {
    const GenerationRecord& r = history[generations_written_];
    history_->write(r, figures_.timeouts, figures_.crashes, elapsed_s, figures_.simulated);
    if (on_generation) on_generation(generations_written_ + 1);
  }
}

/// The lift verdict of the best design (common/lift_verdict.hpp, from its cached figures).
bool RunLedger::best_lifts(const CachedResult* hit, double fitness) const {
  if (hit == nullptr) return !scenario_.is_gripper() && fitness <= scenario_.lift_threshold;
  return lifts(scenario_, hit->penalised, hit->safety_factor, fitness);
}

nlohmann::json RunLedger::result_document(
    const Optimizer& optimizer, const CachedResult* hit,
    const std::optional<std::vector<VariantOutcome>>& cases) const {
  const GeneVector best = optimizer.best_genes();
  const auto names = gene_names(scenario_);
  nlohmann::json genes = nlohmann::json::object();
  for (std::size_t i = 0; i < best.size() && i < names.size(); ++i) genes[names[i]] = best[i];
  const double fitness = optimizer.best_fitness();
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
      {"generations", optimizer.history().size()},
      {"evaluations", figures_.told},
      {"simulated", figures_.simulated_total()},
      {"unique_designs", figures_.unique_designs},
      {"timeouts", figures_.timeouts},
      {"crashes", figures_.crashes},
      {"lost", figures_.lost},
      {"resumed", options_.resume},
      {"wall_time_s", earlier_sessions_s_ + session},
      {"this_session", {{"simulated", figures_.simulated}, {"wall_time_s", session}}},
      {"stop_reason", optimizer.stop_reason()},
  };
  for (const JournalWithdrawal& w : withdrawals_) {
    doc["withdrawals"].push_back({{"worker", w.worker}, {"key", w.key},
                                  {"connection", w.connection}, {"reason", w.reason},
                                  {"t", w.t}, {"results", w.job_ids.size()}});
  }
  if (scenario_.is_gripper()) {
    doc["fitness_kind"] = to_string(scenario_.fitness_kind);
    doc["lift_safety"] = scenario_.lift_safety;
    if (hit != nullptr && hit->simulated) {
      // What the best design holds, whichever fitness the run minimised (docs/model.md).
      doc["f_hold_n"] = hit->f_hold_n;
      doc["safety_factor"] = hit->safety_factor;
      doc["holds_2d"] = hit->holds_2d;
      doc["thesis_fitness"] = hit->thesis_fitness;
    }
    if (has_cases(scenario_)) add_case_documents(doc, scenario_, cases);
  }
  return doc;
}

}  // namespace gripfarm
