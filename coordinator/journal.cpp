#include "coordinator/journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <iostream>
#include <sstream>
#include <system_error>

#include "common/protocol.hpp"

namespace gripfarm {

namespace {

std::vector<double> genes_of(const nlohmann::json& v) {
  if (!v.is_array()) throw std::invalid_argument("genes: must be an array");
  std::vector<double> out;
  for (const auto& x : v) out.push_back(x.get<double>());
  return out;
}

}  // namespace

JournalReplay read_journal(const std::string& path) {
  JournalReplay replay;
  std::ifstream in(path, std::ios::binary);
  if (!in) return replay;
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": cannot read journal");
  const std::string text = buffer.str();
  std::size_t pos = 0;
  long long line_number = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) {  // torn last line: the coordinator died mid-write
      ++replay.skipped_lines;
      std::cerr << "gripfarm: " << path << ": ignoring torn last line (" << (text.size() - pos) << " bytes)\n";
      break;
    }
    ++line_number;
    const std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    replay.valid_bytes = pos;
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      const std::string type = j.at("type").get<std::string>();
      if (type == "start") {
        if (replay.run_id.empty()) replay.run_id = j.at("run_id").get<std::string>();
      } else if (type == "dispatch") {
        ++replay.dispatches;
        replay.max_job_id = std::max(replay.max_job_id, j.at("job_id").get<std::uint64_t>());
      } else if (type == "result") {
        const auto job_id = j.at("job_id").get<std::uint64_t>();
        replay.max_job_id = std::max(replay.max_job_id, job_id);
        nlohmann::json wire = j.at("result");
        wire["job_id"] = job_id;
        const EvalResult result = job_result_from_json(wire).result;
        const GeneKey key = gene_key(genes_of(j.at("genes")));
        ++replay.result_lines;
        if (j.at("final").get<bool>()) {
          replay.results.emplace(key, result);  // first final result wins, as it did live
        } else {
          ++replay.crash_attempts[key];
        }
      }
    } catch (const std::exception& e) {
      ++replay.skipped_lines;
      std::cerr << "gripfarm: " << path << ":" << line_number << ": skipping unreadable line (" << e.what() << ")\n";
    }
  }
  return replay;
}

Journal::Journal(const std::string& path, std::uint64_t valid_bytes) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::system_error(errno, std::generic_category(), path + ": cannot open journal");
  if (::ftruncate(fd_, static_cast<off_t>(valid_bytes)) != 0 ||
      ::lseek(fd_, 0, SEEK_END) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::system_error(err, std::generic_category(), path + ": cannot prepare journal");
  }
}

Journal::~Journal() {
  if (fd_ >= 0) {
    ::fdatasync(fd_);
    ::close(fd_);
  }
}

void Journal::append(const std::string& lines) {
  const char* p = lines.data();
  std::size_t left = lines.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category(), path_ + ": journal write failed");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

void Journal::sync() { ::fdatasync(fd_); }

std::string Journal::start_line(const std::string& run_id, const std::string& scenario_hash,
                                std::uint64_t seed, bool resumed) {
  return nlohmann::json{{"type", "start"}, {"run_id", run_id}, {"scenario_hash", scenario_hash},
                        {"seed", seed}, {"resumed", resumed}, {"pid", ::getpid()}}
             .dump() +
         "\n";
}

namespace {
/// `{"type":TYPE,"job_id":..,"genes":..,"worker":..` — the start every job line shares; written
/// by hand because it is on the per-result path.
std::string job_line_start(const char* type, std::uint64_t job_id, const std::string& genes_json,
                           const std::string& worker) {
  std::string line = R"({"type":")";
  line += type;
  line += R"(","job_id":)";
  line += std::to_string(job_id);
  line += R"(,"genes":)";
  line += genes_json;
  line += R"(,"worker":)";
  line += nlohmann::json(worker).dump();
  return line;
}
}  // namespace

std::string Journal::dispatch_line(std::uint64_t job_id, const std::string& genes_json,
                                   const std::string& worker, int attempt) {
  std::string line = job_line_start("dispatch", job_id, genes_json, worker);
  line += R"(,"attempt":)";
  line += std::to_string(attempt);
  line += "}\n";
  return line;
}

std::string Journal::result_line(std::uint64_t job_id, const std::string& genes_json,
                                 const std::string& worker, bool final, const EvalResult& result) {
  std::string line = job_line_start("result", job_id, genes_json, worker);
  line += final ? R"(,"final":true,"result":)" : R"(,"final":false,"result":)";
  if (has_diagnostics(result)) {
    nlohmann::json wire = job_result_to_json(JobResult{job_id, result});
    wire.erase("job_id");
    line += wire.dump();
  } else {  // the common case, formatted directly: this runs once per evaluation
    line += R"({"status":)";
    if (result.penalised) {
      line += R"("penalty","reason":)";
      line += nlohmann::json(reason_code(result.reason)).dump();
    } else {
      line += R"("ok","reason":null)";
    }
    line += R"(,"fitness":)";
    line += json_number_text(result.fitness);
    line += R"(,"wall_time_s":)";
    line += json_number_text(result.wall_time_s);
    line += '}';
  }
  line += "}\n";
  return line;
}

}  // namespace gripfarm
