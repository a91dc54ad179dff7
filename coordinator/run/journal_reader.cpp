// Reading the journal back: the replay a resume starts from, the withdrawals, the start line.
#include "coordinator/run/journal.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>

#include "common/json_limits.hpp"
#include "common/protocol.hpp"
#include "coordinator/run/genes_z85.hpp"
#include "coordinator/run/journal_line.hpp"

namespace gripfarm {

using journal_line::default_thesis_fitness;
using journal_line::kCrcField;
using journal_line::kSealLength;
using journal_line::kWithdrawalStart;
using journal_line::line_crc;

namespace {

/// The body of a line sealed for `run_id` (without the checksum field and closing brace), or an
/// error text.
bool unseal(std::string_view line, std::string_view run_id, std::string_view& body,
            std::string& error) {
  if (line.size() < kSealLength + 1 || line.substr(line.size() - 2) != "\"}" ||
      line.substr(line.size() - kSealLength, kCrcField.size()) != kCrcField) {
    error = "no checksum field";
    return false;
  }
  body = line.substr(0, line.size() - kSealLength);
  const std::string recorded(line.substr(line.size() - 10, 8));
  const std::string actual = line_crc(run_id, body);
  if (recorded != actual) {
    error = "checksum mismatch (recorded " + recorded + ", computed " + actual + " for run " +
            std::string(run_id) + "): a damaged line, or one copied from another run's journal";
    return false;
  }
  return true;
}

/// What a journal's first line says before its checksum can be checked (the checksum needs the
/// run id the line names): refuses a journal of another format, naming it.
struct FirstLine {
  bool is_start{false};
  std::string run_id;
};

FirstLine peek_first_line(const std::string& path, std::string_view line) {
  FirstLine out;
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (!j.is_object()) return out;
  // Any value may stand where a name is expected: value("type", "") would throw for a number.
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string() || type->get_ref<const std::string&>() != "start")
    return out;
  const auto format = j.find("format");
  const int version = format != j.end() && format->is_number_integer() ? format->get<int>()
                      : j.contains("crc")                                ? -1
                                                                         : 1;
  if (version == 1 || version == 2) {
    const char* older = version == 1 ? "without checksums" : "whose lines are not bound to the run id";
    throw JournalError(path + ": journal format " + std::to_string(version) +
                       " (written by an older gripfarm " + older +
                       "); this gripfarm reads journal formats " +
                       std::to_string(kJournalFormatRead) + " to " +
                       std::to_string(kJournalFormat) +
                       ": finish that run with the version that started it");
  }
  out.is_start = true;
  const auto id = j.find("run_id");
  if (id != j.end() && id->is_string()) out.run_id = id->get<std::string>();
  return out;
}

/// A dispatch entry's genes: Z85 text (format 5) or an array of numbers (formats 3 and 4).
std::vector<double> genes_of(const nlohmann::json& v) {
  if (v.is_string()) return genes_from_z85(v.get_ref<const std::string&>());
  if (!v.is_array()) throw std::invalid_argument("genes: must be Z85 text or an array");
  std::vector<double> out;
  out.reserve(v.size());
  for (const auto& x : v) out.push_back(x.get<double>());
  return out;
}

/// One entry of a result line: its job, whether it is final, and the result.
struct ResultEntry {
  std::uint64_t job_id{0};
  bool final{true};
  CachedResult result;
  double wall_time_s{0};
};

double number_at(const nlohmann::json& a, std::size_t i, const char* what) {
  const nlohmann::json& v = a.at(i);
  if (!v.is_number()) throw std::invalid_argument(std::string("result entry: ") + what + ": not a number");
  return v.get<double>();
}

bool flag_at(const nlohmann::json& a, std::size_t i, const char* what) {
  const nlohmann::json& v = a.at(i);
  if (!v.is_number_unsigned() || v.get<std::uint64_t>() > 1)
    throw std::invalid_argument(std::string("result entry: ") + what + ": must be 0 or 1");
  return v.get<std::uint64_t>() == 1;
}

ResultEntry result_entry(const nlohmann::json& e) {
  ResultEntry out;
  // [id, fitness, wall_time_s(, reason(, final(, figures)))] with figures
  // [thesis_fitness, f_hold_n, safety_factor, simulated, holds_2d]; the reason is null (ok) only
  // when figures follow.
  if (e.is_array()) {
    if (e.size() < 3 || e.size() > 6) throw std::invalid_argument("result entry: 3 to 6 elements");
    out.job_id = e.at(0).get<std::uint64_t>();
    out.result.fitness = number_at(e, 1, "fitness");
    if (e.at(2).is_number()) out.wall_time_s = e.at(2).get<double>();  // for observers only
    if (e.size() >= 4 && !(e.size() == 6 && e.at(3).is_null())) {
      const auto reason = reason_from_code(e.at(3).get<std::string>());
      if (!reason || *reason == Reason::kNone)
        throw std::invalid_argument("result entry: unknown reason");
      out.result.reason = *reason;
      out.result.penalised = true;
    }
    if (e.size() >= 5) out.final = e.at(4).get<bool>();
    out.result.thesis_fitness = default_thesis_fitness(out.result.penalised, out.result.fitness);
    if (e.size() == 6) {
      const nlohmann::json& f = e.at(5);
      if (!f.is_array() || f.size() != 5)
        throw std::invalid_argument("result entry: figures: 5 elements");
      out.result.thesis_fitness = number_at(f, 0, "thesis_fitness");
      out.result.f_hold_n = number_at(f, 1, "f_hold_n");
      out.result.safety_factor = number_at(f, 2, "safety_factor");
      out.result.simulated = flag_at(f, 3, "simulated");
      out.result.holds_2d = flag_at(f, 4, "holds_2d");
    }
    return out;
  }
  // Format 3: the wire result object with its diagnostics (read for the runs it wrote).
  nlohmann::json wire = e;
  out.final = wire.at("final").get<bool>();
  wire.erase("final");
  const JobResult r = job_result_from_json(wire);
  out.job_id = r.job_id;
  out.result = CachedResult::of(r.result);
  out.wall_time_s = r.result.wall_time_s;
  return out;
}

/// A line's optional time `t` (unix seconds), -1 when absent (journals before it).
double line_time(const nlohmann::json& line) {
  const auto t = line.find("t");
  if (t == line.end()) return -1;
  const double v = t->get<double>();
  if (!std::isfinite(v) || v < 0) throw std::invalid_argument("t: not a time");
  return v;
}

/// A line's "worker" for observers; "" when it has none (the resume itself does not need it).
const std::string& worker_of(const nlohmann::json& line) {
  static const std::string kNone;
  const auto w = line.find("worker");
  return w != line.end() && w->is_string() ? w->get_ref<const std::string&>() : kNone;
}

/// A result entry with the worker that computed it and its text.
struct SeenEntry {
  ResultEntry entry;
  const std::string* worker{nullptr};
  const nlohmann::json* json{nullptr};
};

/// A result line's entries in journal order. Format 5: `workers` names them and `results` holds
/// runs `[worker index, [entry...]]`; formats 3 and 4: one `worker` and the entries.
std::vector<SeenEntry> result_entries(const nlohmann::json& line) {
  std::vector<SeenEntry> out;
  const nlohmann::json& results = line.at("results");
  if (!results.is_array()) throw std::invalid_argument("results: must be an array");
  const auto workers = line.find("workers");
  if (workers == line.end()) {
    const std::string& worker = worker_of(line);
    for (const auto& e : results) out.push_back(SeenEntry{result_entry(e), &worker, &e});
    return out;
  }
  if (!workers->is_array()) throw std::invalid_argument("workers: must be an array");
  for (const auto& w : *workers)
    if (!w.is_string()) throw std::invalid_argument("workers: must be names");
  for (const auto& run : results) {
    if (!run.is_array() || run.size() != 2 || !run[0].is_number_unsigned() || !run[1].is_array())
      throw std::invalid_argument("results: a run must be [worker index, [entries]]");
    const auto index = run[0].get<std::uint64_t>();
    if (index >= workers->size())
      throw std::invalid_argument("results: worker index " + std::to_string(index) +
                                  " beyond the " + std::to_string(workers->size()) + " workers");
    const std::string& worker = (*workers)[index].get_ref<const std::string&>();
    for (const auto& e : run[1]) out.push_back(SeenEntry{result_entry(e), &worker, &e});
  }
  return out;
}

JournalWithdrawal withdrawal_of(const nlohmann::json& j) {
  JournalWithdrawal w;
  w.worker = j.at("worker").get<std::string>();
  w.key = j.at("key").get<std::string>();
  w.connection = j.at("connection").get<std::string>();
  w.reason = j.at("reason").get<std::string>();
  w.t = line_time(j);
  w.job_ids = j.at("job_ids").get<std::vector<std::uint64_t>>();
  return w;
}

[[noreturn]] void refuse(const std::string& where, const std::string& what) {
  throw JournalError(where + ": " + what);
}

}  // namespace

void read_journal(const std::string& path, const JournalReadOptions& options, ResultCache& cache,
                  JournalReplay& replay) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    if (options.offset > 0)
      refuse(path, "missing, but the checkpoint covers " + std::to_string(options.offset) +
                       " bytes of it");
    return;
  }
  const auto size = static_cast<std::uint64_t>(in.tellg());
  if (size < options.offset) {
    refuse(path, "is " + std::to_string(size) + " bytes, shorter than the " +
                     std::to_string(options.offset) +
                     " bytes the checkpoint covers (the journal lost data); resume with --repair "
                     "to ignore the "
                     "checkpoint and replay what the journal holds");
  }
  std::string text(static_cast<std::size_t>(size - options.offset), '\0');
  in.seekg(static_cast<std::streamoff>(options.offset));
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (!in) throw JournalError(path + ": cannot read journal");
  replay.valid_bytes = options.offset;
  // Every line's checksum is bound to the run id: the checkpoint's when reading from its offset,
  // else the one the first start line names.
  std::string run_id = options.run_id;
  if (options.offset > 0 && run_id.empty())
    refuse(path, "read from a checkpoint's offset without the checkpoint's run id");
  replay.run_id = run_id;
  std::size_t pos = 0;
  long long line_number = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) {  // torn last line: the coordinator died mid-write
      replay.torn_last_line = true;
      if (!options.quiet)
        std::cerr << "gripfarm: " << path << ": ignoring torn last line (" << (text.size() - pos)
                  << " bytes)\n";
      break;
    }
    ++line_number;
    const std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    replay.valid_bytes = options.offset + pos;
    const std::string where = path + ":" + std::to_string(line_number) +
                              (options.offset > 0 ? " (after the checkpoint)" : "");
    if (options.offset == 0 && line_number == 1) {
      const FirstLine first = peek_first_line(path, line);
      if (run_id.empty()) run_id = first.run_id;
      if (run_id.empty()) {
        refuse(where, "not a start line naming the run id (the journal's first line must be one: "
                      "without it no line's checksum can be checked)");
      }
    }
    std::string error;
    std::string_view body;
    bool sealed = unseal(line, run_id, body, error);
    // A line found damaged part-way is counted as skipped only, not also as what it claimed to be.
    const long long dispatch_lines_before = replay.dispatch_lines;
    const long long result_lines_before = replay.result_lines;
    try {
      if (!sealed) throw std::invalid_argument(error);
      if (json_nests_deeper_than(body)) throw std::invalid_argument(json_depth_problem());
      std::string object(body);
      object += '}';
      const nlohmann::json j = nlohmann::json::parse(object);
      const std::string type = j.at("type").get<std::string>();
      // A session lasts from its start line to its last line with a time, of any type.
      if (const double t = line_time(j); t >= 0 && type != "start") {
        if (replay.sessions.empty()) replay.sessions.emplace_back();
        replay.sessions.back().last_t = std::max(replay.sessions.back().last_t, t);
      }
      if (type == "start") {
        const int format = j.at("format").get<int>();
        if (format < kJournalFormatRead || format > kJournalFormat) {
          refuse(where, "journal format " + std::to_string(format) +
                            "; this gripfarm reads journal formats " +
                            std::to_string(kJournalFormatRead) + " to " +
                            std::to_string(kJournalFormat));
        }
        if (const std::string id = j.at("run_id").get<std::string>(); id != run_id) {
          refuse(where, "start line of run " + id + " in the journal of run " + run_id +
                            " (a line from another run's journal)");
        }
        if (replay.run_id.empty()) replay.run_id = run_id;
        if (replay.scenario_crc.empty())
          replay.scenario_crc = j.at("scenario_crc").get<std::string>();
        const double t = line_time(j);
        replay.sessions.push_back(JournalReplay::Session{t, t});
      } else if (type == "dispatch") {
        ++replay.dispatch_lines;
        for (const auto& job : j.value("jobs", nlohmann::json::array())) {
          const auto id = job.at(0).get<std::uint64_t>();
          replay.max_job_id = std::max(replay.max_job_id, id);
          const std::vector<double> genes = genes_of(job.at(1));
          replay.open_jobs[id] = gene_key(genes);
          if (options.observe)
            options.observe(
                JournalJobSeen{j, worker_of(j), id, &genes, nullptr, true, CachedResult{}, 0.0});
        }
        for (const auto& job : j.value("again", nlohmann::json::array())) {
          replay.max_job_id = std::max(replay.max_job_id, job.at(0).get<std::uint64_t>());
        }
      } else if (type == "result") {
        ++replay.result_lines;
        const std::vector<SeenEntry> entries = result_entries(j);
        for (const SeenEntry& seen : entries) {  // the whole line was read: apply it
          const ResultEntry& e = seen.entry;
          if (options.observe)
            options.observe(JournalJobSeen{j, *seen.worker, e.job_id, nullptr, seen.json, e.final,
                                           e.result, e.wall_time_s});
          if (options.withdrawn.contains(e.job_id)) continue;  // a caught liar's
          const auto open = replay.open_jobs.find(e.job_id);
          if (open == replay.open_jobs.end()) {
            if (!options.repair) {
              refuse(where, "result for job " + std::to_string(e.job_id) +
                                " that no dispatch line names (a damaged or missing dispatch "
                                "line); resume with "
                                "--repair to simulate its design again");
            }
            if (!options.quiet)
              std::cerr << "gripfarm: " << where << ": --repair: dropping the result of job "
                        << e.job_id << " (no dispatch line)\n";
            continue;
          }
          if (e.final) {
            if (!(e.result.penalised && e.result.reason == Reason::kLost)) ++replay.simulated;
            if (cache.insert(open->second, e.result))
              ++replay.results;  // the first final result wins, as live
            replay.crash_attempts.erase(open->second);
            replay.open_jobs.erase(open);
          } else {
            ++replay.crash_attempts[open->second];
          }
        }
      } else if (type == "withdrawal") {
        replay.withdrawals.push_back(withdrawal_of(j));
      } else if (type == "implausible") {
        // A refused result (docs/security.md): evidence only, nothing to replay.
      } else {
        throw std::invalid_argument("unknown line type \"" + type + "\"");
      }
    } catch (const JournalError&) {
      throw;
    } catch (const std::exception& e) {
      if (!options.repair) {
        refuse(where, std::string("damaged line (") + e.what() +
                          "): the journal was changed or corrupted. Nothing was trusted; resume "
                          "with --repair "
                          "to skip such lines (their designs are simulated again)");
      }
      replay.dispatch_lines = dispatch_lines_before;
      replay.result_lines = result_lines_before;
      ++replay.repaired_lines;
      if (!options.quiet)
        std::cerr << "gripfarm: " << where << ": --repair: skipping damaged line (" << e.what()
                  << ")\n";
    }
  }
}

std::vector<JournalWithdrawal> read_withdrawals(const std::string& path, const std::string& run_id,
                                                std::uint64_t end_offset) {
  std::vector<JournalWithdrawal> out;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::uint64_t offset = 0;
  long long line_number = 0;
  while (offset < end_offset && std::getline(in, line)) {
    offset += line.size() + 1;
    ++line_number;
    if (!line.starts_with(kWithdrawalStart)) continue;  // rare: only these lines are parsed
    std::string_view body;
    std::string error;
    try {
      if (!unseal(line, run_id, body, error)) throw std::invalid_argument(error);
      out.push_back(withdrawal_of(nlohmann::json::parse(std::string(body) + "}")));
    } catch (const std::exception& e) {
      refuse(path + ":" + std::to_string(line_number), std::string("damaged line (") + e.what() + ")");
    }
  }
  return out;
}

JournalHead journal_head(const std::string& path) {
  JournalHead head;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line) || in.eof()) return head;  // empty, or a torn first line
  const FirstLine first = peek_first_line(path, line);
  std::string_view body;
  std::string error;
  if (!first.is_start || first.run_id.empty())
    throw JournalError(path + ":1: not a start line naming the run id; the scenario snapshot "
                              "cannot be checked");
  if (!unseal(line, first.run_id, body, error)) {
    throw JournalError(path + ":1: damaged start line (" + error +
                       "); the scenario snapshot cannot be checked");
  }
  const nlohmann::json j = nlohmann::json::parse(std::string(body) + "}", nullptr, false);
  if (!j.is_object() || !j.contains("scenario_crc") || !j["scenario_crc"].is_string()) {
    throw JournalError(path + ":1: start line without a scenario checksum");
  }
  head.run_id = first.run_id;
  head.scenario_crc = j["scenario_crc"].get<std::string>();
  return head;
}

}  // namespace gripfarm
