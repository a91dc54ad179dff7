#include "coordinator/run/journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>
#include <system_error>

#include "common/protocol.hpp"
#include "coordinator/run/journal_line.hpp"
#include "common/wall_time.hpp"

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

}  // namespace

Journal::Journal(const std::string& path, std::uint64_t valid_bytes)
    : path_(path), size_(valid_bytes) {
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
    ::fdatasync(fd_);
    ::close(fd_);
  }
}

void Journal::append(std::string_view lines) { pending_ += lines; }

void Journal::flush() {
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
  ::fdatasync(fd_);
}

void Journal::sync_at(SyncPoint point) {
  flush();
  if (syncs_at(policy_, point)) ::fdatasync(fd_);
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
  std::string line = R"({"type":"dispatch","worker":)";
  line += nlohmann::json(worker).dump();
  line += R"(,"t":)";
  line += line_time_text();
  // Written by hand: this runs for every evaluation. "jobs": [id, genes(, attempt)] for a job's
  // first dispatch, "again": [id, attempt] for a later one.
  for (const bool with_genes : {true, false}) {
    bool first = true;
    for (const Dispatch& d : jobs) {
      if (d.with_genes != with_genes) continue;
      line += first ? (with_genes ? R"(,"jobs":[[)" : R"(,"again":[[)") : ",[";
      first = false;
      line += std::to_string(d.job_id);
      if (with_genes) {
        line += ',';
        line += d.genes_json;
      }
      if (!with_genes || d.attempt > 1) {
        line += ',';
        line += std::to_string(d.attempt);
      }
      line += ']';
    }
    if (!first) line += ']';
  }
  return seal(run_id, std::move(line));
}

std::string Journal::result_line(const std::string& run_id, const std::string& worker,
                                 const std::vector<Result>& results) {
  std::string line = R"({"type":"result","worker":)";
  line += nlohmann::json(worker).dump();
  line += R"(,"t":)";
  line += line_time_text();
  line += R"(,"results":[)";
  bool first = true;
  for (const Result& r : results) {
    if (!first) line += ',';
    first = false;
    const EvalResult& e = *r.result;
    // Formatted directly: [id, fitness, wall_time_s(, reason(, false))], and for a result with
    // holding figures [id, fitness, wall_time_s, reason|null, final, [thesis_fitness, f_hold_n,
    // safety_factor, simulated, holds_2d]]: what the cache keeps, never the diagnostics.
    line += '[';
    line += std::to_string(r.job_id);
    line += ',';
    line += json_number_text(e.fitness);
    line += ',';
    line += json_number_text(e.wall_time_s);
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
      line += json_number_text(e.thesis_fitness);
      line += ',';
      line += json_number_text(e.f_hold_n);
      line += ',';
      line += json_number_text(e.safety_factor);
      line += e.simulated ? ",1" : ",0";
      line += e.holds_2d ? ",1]" : ",0]";
    } else if (!r.final) {
      line += ",false";
    }
    line += ']';
  }
  line += ']';
  return seal(run_id, std::move(line));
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
