#include "coordinator/run_view.hpp"

#include <unistd.h>

#include <nlohmann/json.hpp>

namespace gripfarm {

RunView::RunView(const Scenario& scenario, bool progress, std::optional<ProgressBudget> budget,
                 const std::unique_ptr<Optimizer>& optimizer, const RunLedger& ledger,
                 const WorkerPool& pool)
    : scenario_(scenario),
      progress_(progress),
      budget_(budget),
      optimizer_(optimizer),
      ledger_(ledger),
      pool_(pool) {}

void RunView::start() {
  start_ = Clock::now();
  started_unix_ = unix_seconds_now();
  told_at_start_ = ledger_.figures().told;
  generations_at_start_ = static_cast<int>(optimizer_->history().size());
}

double RunView::elapsed_s() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

ProgressState RunView::progress_state(std::size_t generations_done) const {
  ProgressState s;
  s.generations_done = static_cast<int>(generations_done);
  s.budget = budget_.value_or(progress_budget(scenario_.ga));
  const auto& history = optimizer_->history();
  if (generations_done > 0 && generations_done <= history.size()) {
    const GenerationRecord& r = history[generations_done - 1];
    s.best = r.best_fitness;
    s.best_so_far = r.best_so_far;
    s.mean = r.mean_fitness;
  }
  s.figures = ledger_.figures();
  s.workers = pool_.size();
  s.elapsed_s = elapsed_s();
  s.evaluations_at_start = told_at_start_;
  s.generations_at_start = generations_at_start_;
  return s;
}

void RunView::tick() const {
  if (progress_ && console().tick_due()) console().tick(progress_state(optimizer_->history().size()));
}

void RunView::generation(std::size_t generations_done) const {
  if (!progress_) return;
  ProgressState state = progress_state(generations_done);
  state.figures.told = optimizer_->history()[generations_done - 1].evaluations;  // its own count
  console().generation(state);
}

nlohmann::json RunView::status(const std::string& state) const {
  RunStatus run;
  run.state = state;
  run.run_id = ledger_.run_id();
  run.scenario = scenario_.name;
  run.endpoint = endpoint_;
  run.run_dir = ledger_.paths().dir;
  run.pid = ::getpid();
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) == 0) run.host = host;
  const auto& history = optimizer_->history();
  run.generation = static_cast<int>(history.size());
  run.generations = scenario_.ga.generations;
  if (!history.empty()) run.best_fitness = history.back().best_so_far;
  run.figures = ledger_.figures();
  run.started_unix = started_unix_;
  run.elapsed_s = elapsed_s();
  return status_document(run, pool_.connected(), pool_.departed());
}

void RunView::write_status(const std::string& state, bool now_anyway) {
  const auto now = Clock::now();
  if (!now_anyway && now - last_status_ < std::chrono::seconds(1)) return;
  last_status_ = now;
  try {
    write_status_file(ledger_.paths().dir + "/status.json", status(state));
  } catch (const std::exception& e) {
    if (!status_failed_)
      console().log(std::string("gripfarm coordinator: cannot write the status file: ") + e.what());
    status_failed_ = true;
  }
}

}  // namespace gripfarm
