#include "coordinator/run/journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>
#include <system_error>

#include "common/protocol.hpp"
#include "common/wall_time.hpp"
#include "coordinator/run/genes_z85.hpp"
#include "coordinator/run/journal_line.hpp"

namespace gripfarm {

using journal_line::has_holding_figures;
using journal_line::kCrcField;
using journal_line::kWithdrawalStart;
using journal_line::line_crc;

namespace {

/// The `t` of a line written now: unix seconds with three decimals, "%.3f" of the clock's
/// seconds. Made once per millisecond: a loop turn writes many lines within one.
const std::string& line_time_text() {
  thread_local long long last_ms = -1;
  thread_local std::string text;
  const double now = unix_seconds_now();
  const long long ms = std::llround(now * 1000.0);  // the millisecond "%.3f" rounds to
  if (ms != last_ms) {
    last_ms = ms;
    text = unix_seconds_text(now);
  }
  return text;
}

/// One job of a dispatch line: `[id,"GENES"(,attempt)]` to `jobs` for its first dispatch,
/// `[id,attempt]` to `again` for a later one.
void append_dispatch_entry(std::string& jobs, std::string& again, const Journal::Dispatch& d) {
  std::string& out = d.with_genes ? jobs : again;
  out += out.empty() ? "[" : ",[";
  out += std::to_string(d.job_id);
  if (d.with_genes) {
    out += ",\"";
    append_genes_z85(out, d.genes);
    out += '"';
  }
  if (!d.with_genes || d.attempt > 1) {
    out += ',';
    out += std::to_string(d.attempt);
  }
  out += ']';
}

/// One result entry, formatted directly (this runs for every evaluation): [id, fitness,
/// wall_time_s(, reason(, false))], and for a result with holding figures [id, fitness,
/// wall_time_s, reason|null, final, [thesis_fitness, f_hold_n, safety_factor, simulated,
/// holds_2d]]: what the cache keeps, never the diagnostics.
void append_result_entry(std::string& line, const Journal::Result& r) {
  const EvalResult& e = *r.result;
  line += '[';
  line += std::to_string(r.job_id);
  line += ',';
  append_json_number(line, e.fitness);
  line += ',';
  append_json_number(line, e.wall_time_s);
  const bool figures = r.final && has_holding_figures(e);  // a retry never enters the cache
  if (e.penalised || !r.final || figures) {
    line += ',';
    if (e.penalised || !r.final)
      line += nlohmann::json(reason_code(e.penalised ? e.reason : Reason::kCrashed)).dump();
    else
      line += "null";
  }
  if (figures) {
    line += ",true,[";
    append_json_number(line, e.thesis_fitness);
    line += ',';
    append_json_number(line, e.f_hold_n);
    line += ',';
    append_json_number(line, e.safety_factor);
    line += e.simulated ? ",1" : ",0";
    line += e.holds_2d ? ",1]" : ",0]";
  } else if (!r.final) {
    line += ",false";
  }
  line += ']';
}

std::string dispatch_line_of(const std::string& run_id, const std::string& worker,
                             const std::string& jobs, const std::string& again) {
  std::string line = R"({"type":"dispatch","worker":)";
  line += nlohmann::json(worker).dump();
  line += R"(,"t":)";
  line += line_time_text();
  if (!jobs.empty()) {
    line += R"(,"jobs":[)";
    line += jobs;
    line += ']';
  }
  if (!again.empty()) {
    line += R"(,"again":[)";
    line += again;
    line += ']';
  }
  return Journal::seal(run_id, std::move(line));
}

/// `runs`: `[i,[entry,...]],...` with i indexing `workers`, in arrival order.
std::string result_line_of(const std::string& run_id, const std::vector<std::string>& workers,
                           const std::string& runs) {
  std::string line = R"({"type":"result","t":)";
  line += line_time_text();
  line += R"(,"workers":)";
  line += nlohmann::json(workers).dump();
  line += R"(,"results":[)";
  line += runs;
  line += ']';
  return Journal::seal(run_id, std::move(line));
}

}  // namespace

Journal::Journal(const std::string& path, std::uint64_t valid_bytes, std::string run_id)
    : path_(path), run_id_(std::move(run_id)), size_(valid_bytes) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::system_error(errno, std::generic_category(), path + ": cannot open journal");
  if (::ftruncate(fd_, static_cast<off_t>(valid_bytes)) != 0 || ::lseek(fd_, 0, SEEK_END) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::system_error(err, std::generic_category(), path + ": cannot prepare journal");
  }
}

Journal::~Journal() {
  if (fd_ >= 0) {
    try {
      flush();
    } catch (const std::exception& e) {  // a destructor must not throw: say what was lost
      std::cerr << "gripfarm: " << e.what() << "\n";
    }
    if (size_ != synced_size_) ::fdatasync(fd_);  // the run's end synced already, as a rule
    ::close(fd_);
  }
}

void Journal::append(std::string_view lines) { pending_ += lines; }

void Journal::hold() {
  if (holding_) return;
  holding_ = true;
  held_since_ = std::chrono::steady_clock::now();
}

void Journal::add_dispatches(const std::string& worker, const std::vector<Dispatch>& jobs) {
  if (jobs.empty()) return;
  hold();
  auto [at, added] = held_dispatch_index_.try_emplace(worker, held_dispatches_.size());
  if (added) held_dispatches_.push_back(HeldDispatches{worker, {}, {}});
  HeldDispatches& held = held_dispatches_[at->second];
  const std::size_t before = held.jobs.size() + held.again.size();
  for (const Dispatch& d : jobs) append_dispatch_entry(held.jobs, held.again, d);
  held_bytes_ += held.jobs.size() + held.again.size() - before;
}

void Journal::add_results(const std::string& worker, const std::vector<Result>& results) {
  if (results.empty()) return;
  hold();
  auto [at, added] = held_result_index_.try_emplace(worker, held_result_workers_.size());
  if (added) held_result_workers_.push_back(worker);
  const std::size_t before = held_results_.size();
  // Consecutive messages of one worker share a run; another worker's closes it.
  const bool same_run = !held_results_.empty() && last_result_worker_ == at->second;
  if (!same_run) {
    if (!held_results_.empty()) held_results_ += "]],";
    held_results_ += '[';
    held_results_ += std::to_string(at->second);
    held_results_ += ",[";
  }
  bool first = !same_run;
  for (const Result& r : results) {
    if (!first) held_results_ += ',';
    first = false;
    append_result_entry(held_results_, r);
  }
  last_result_worker_ = at->second;
  held_bytes_ += held_results_.size() - before;
}

void Journal::take_held(std::string& out) {
  for (const HeldDispatches& d : held_dispatches_)
    out += dispatch_line_of(run_id_, d.worker, d.jobs, d.again);
  if (!held_results_.empty()) {
    held_results_ += "]]";
    out += result_line_of(run_id_, held_result_workers_, held_results_);
  }
  held_dispatches_.clear();
  held_dispatch_index_.clear();
  held_result_workers_.clear();
  held_result_index_.clear();
  held_results_.clear();
  held_bytes_ = 0;
  holding_ = false;
}

void Journal::flush_if_due() {
  if (!pending_.empty() ||
      (holding_ && (held_bytes_ >= kMaxHoldBytes ||
                    std::chrono::steady_clock::now() - held_since_ >= max_hold_)))
    flush();
}

void Journal::flush() {
  if (holding_) {
    // Held lines first: a line appended meanwhile (a withdrawal) follows the results it names.
    std::string lines;
    take_held(lines);
    pending_.insert(0, lines);
  }
  const char* p = pending_.data();
  std::size_t left = pending_.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      pending_.erase(0, pending_.size() - left);  // what was written is not written twice
      throw std::system_error(err, std::generic_category(), path_ + ": journal write failed");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
    size_ += static_cast<std::uint64_t>(n);
  }
  pending_.clear();  // keeps its capacity: the next turn's lines need no allocation
}

void Journal::sync() {
  flush();
  if (size_ == synced_size_) return;  // nothing written since the last one succeeded
  if (::fdatasync(fd_) == 0) synced_size_ = size_;
}

void Journal::sync_at(SyncPoint point) {
  if (syncs_at(policy_, point)) {
    sync();
  } else {
    flush();
  }
}

std::string Journal::withdrawal_line(const std::string& run_id, const JournalWithdrawal& w) {
  // "type" first: read_withdrawals() finds these lines by their start.
  std::string text = std::string(kWithdrawalStart) + R"("worker":)" + nlohmann::json(w.worker).dump() +
                     R"(,"key":)" + nlohmann::json(w.key).dump() + R"(,"connection":)" +
                     nlohmann::json(w.connection).dump() + R"(,"reason":)" +
                     nlohmann::json(w.reason).dump() + R"(,"results":)" +
                     std::to_string(w.job_ids.size()) + R"(,"job_ids":)" +
                     nlohmann::json(w.job_ids).dump() + R"(,"t":)" + unix_seconds_text(w.t);
  return seal(run_id, std::move(text));
}

std::string Journal::seal(const std::string& run_id, std::string body) {
  const std::string crc = line_crc(run_id, body);
  body += kCrcField;
  body += crc;
  body += "\"}\n";
  return body;
}

double Journal::now_t() {
  // The same clock and millisecond rounding as the "%.3f" `t` of dispatch and result lines.
  return std::round(unix_seconds_now() * 1000.0) / 1000.0;
}

std::string Journal::start_line(const std::string& run_id, const std::string& scenario_hash,
                                const std::string& scenario_crc, std::uint64_t seed, bool resumed) {
  std::string text = nlohmann::json{
      {"type", "start"},
      {"format", kJournalFormat},
      {"run_id", run_id},
      {"scenario_hash", scenario_hash},
      {"scenario_crc", scenario_crc},
      {"seed", seed},
      {"resumed", resumed},
      {"pid", ::getpid()},
      {"t", now_t()}}.dump();
  text.pop_back();  // the closing brace: seal() adds it after the checksum
  return seal(run_id, std::move(text));
}

std::string Journal::dispatch_line(const std::string& run_id, const std::string& worker,
                                   const std::vector<Dispatch>& jobs) {
  std::string held_jobs, again;
  for (const Dispatch& d : jobs) append_dispatch_entry(held_jobs, again, d);
  return dispatch_line_of(run_id, worker, held_jobs, again);
}

std::string Journal::result_line(const std::string& run_id, const std::string& worker,
                                 const std::vector<Result>& results) {
  std::string runs = "[0,[";
  bool first = true;
  for (const Result& r : results) {
    if (!first) runs += ',';
    first = false;
    append_result_entry(runs, r);
  }
  runs += "]]";
  return result_line_of(run_id, {worker}, runs);
}

std::string Journal::implausible_line(const std::string& run_id, const std::string& worker, const std::string& worker_key,
                                      std::uint64_t job_id, double fitness,
                                      const std::string& problem) {
  nlohmann::json j{{"type", "implausible"}, {"worker", worker},   {"key", worker_key},
                   {"job_id", job_id},      {"fitness", fitness}, {"problem", problem}};
  std::string text = j.dump();
  text.pop_back();  // the closing brace: seal() adds it after the checksum
  return seal(run_id, std::move(text));
}

}  // namespace gripfarm
