#include "coordinator/broker/membership.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace gripfarm {

namespace {

nlohmann::json member_json(const MemberRecord& m) {
  nlohmann::json j{{"id", m.id},
                   {"worker", m.name},
                   {"host", m.host},
                   {"pid", m.pid},
                   {"address", m.address},
                   {"key_id", m.key_id},
                   {"build", m.build ? to_json(*m.build) : nlohmann::json(nullptr)},
                   {"protocol", m.protocol},
                   {"slots", m.slots}};
  return j;
}

/// A number rounded to milliseconds (so the JSON text stays short and exact enough).
double ms(double s) { return std::round(s * 1000.0) / 1000.0; }

[[noreturn]] void system_failure(const std::string& path, const char* what) {
  throw std::runtime_error(path + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

std::optional<std::string> hello_refusal(const HelloMsg& hello) {
  if (hello.protocol_max < kOldestProtocolVersion || hello.protocol_min > kProtocolVersion) {
    return "protocol versions " + std::to_string(hello.protocol_min) + " to " +
           std::to_string(hello.protocol_max) + " not spoken here (this coordinator speaks " +
           std::to_string(kOldestProtocolVersion) + " to " + std::to_string(kProtocolVersion) + ")";
  }
  const BuildInfo& mine = build_info();
  if (hello.build && hello.build->physics != mine.physics) {
    return "build mismatch: the worker's physics id " + hello.build->physics + " (gripfarm " +
           hello.build->version + ", commit " + hello.build->commit +
           ") differs from the coordinator's " + mine.physics + " (gripfarm " + mine.version +
           ", commit " + mine.commit +
           "): its results would differ; run the coordinator's build on the worker";
  }
  return std::nullopt;
}

MemberRecord member_of(const HelloMsg& hello, int version, const std::string& address,
                       const std::string& key_id) {
  MemberRecord m;
  m.host = hello.host;
  m.pid = hello.pid;
  m.name = hello.host + ":" + std::to_string(hello.pid);
  m.address = address;
  m.key_id = key_id;
  m.build = hello.build;
  m.protocol = version;
  m.slots = hello.slots;
  m.joined_unix = m.last_seen_unix = unix_seconds_now();
  return m;
}

void count_result(MemberRecord& m, const EvalResult& result) {
  if (result.penalised && result.reason == Reason::kCrashed) {
    ++m.crashes;
    return;  // final or retried, a crash is not an evaluation the worker completed
  }
  ++m.evaluations;
  if (result.penalised && result.reason == Reason::kTimeout) ++m.timeouts;
}

WorkersLog::WorkersLog(const std::string& path) {
  file_ = std::fopen(path.c_str(), "ae");
  if (file_ == nullptr) system_failure(path, "cannot open for appending");
}

WorkersLog::~WorkersLog() {
  if (file_ != nullptr) std::fclose(file_);
}

void WorkersLog::write(nlohmann::json line) {
  const double now = unix_seconds_now();
  nlohmann::json out{{"t", iso8601_utc(now)}, {"unix", ms(now)}};
  out.update(line);
  const std::string text = out.dump() + "\n";
  std::fwrite(text.data(), 1, text.size(), file_);
  std::fflush(file_);
}

void WorkersLog::join(const MemberRecord& m) {
  nlohmann::json j{{"event", "join"}};
  j.update(member_json(m));
  write(std::move(j));
}

void WorkersLog::leave(const MemberRecord& m) {
  nlohmann::json j{{"event", "leave"}, {"reason", m.left_reason}, {"detail", m.left_detail}};
  j.update(member_json(m));
  j["evaluations"] = m.evaluations;
  j["timeouts"] = m.timeouts;
  j["crashes"] = m.crashes;
  j["connected_s"] = ms(m.left_unix - m.joined_unix);
  write(std::move(j));
}

void WorkersLog::refused(const MemberRecord& hello, const std::string& reason) {
  nlohmann::json j{{"event", "refused"}, {"reason", reason}};
  j.update(member_json(hello));
  j.erase("id");  // it never became a member
  write(std::move(j));
}

void WorkersLog::withdrawal(const std::string& name, const std::string& key, std::size_t results,
                            const std::string& reason) {
  write({{"event", "withdrawal"}, {"worker", name}, {"key_id", key}, {"results", results},
         {"reason", reason}});
}

nlohmann::json status_document(const RunStatus& run, const std::vector<MemberRecord>& connected,
                               const std::deque<MemberRecord>& departed) {
  const double now = unix_seconds_now();
  auto worker = [&](const MemberRecord& m, bool present) {
    nlohmann::json j = member_json(m);
    j["busy_slots"] =
        present ? std::min<std::size_t>(m.in_flight, static_cast<std::size_t>(m.slots)) : 0;
    j["in_flight"] = present ? m.in_flight : 0;
    j["evaluations"] = m.evaluations;
    j["timeouts"] = m.timeouts;
    j["crashes"] = m.crashes;
    j["joined"] = iso8601_utc(m.joined_unix);
    j["last_seen"] = iso8601_utc(m.last_seen_unix);
    j["last_seen_s_ago"] = ms(std::max(0.0, now - m.last_seen_unix));
    if (!present) {
      j["left"] = iso8601_utc(m.left_unix);
      j["left_reason"] = m.left_reason;
      j["left_detail"] = m.left_detail;
    }
    return j;
  };
  nlohmann::json workers = nlohmann::json::array(), left = nlohmann::json::array();
  int slots = 0;
  for (const auto& m : connected) {
    workers.push_back(worker(m, true));
    slots += m.slots;
  }
  for (const auto& m : departed) left.push_back(worker(m, false));
  return nlohmann::json{
      {"format", 1},
      {"state", run.state},
      {"written", iso8601_utc(now)},
      {"written_unix", ms(now)},
      {"run_id", run.run_id},
      {"scenario", run.scenario},
      {"run_dir", run.run_dir},
      {"endpoint", run.endpoint},
      {"coordinator", {{"host", run.host}, {"pid", run.pid}, {"build", to_json(build_info())}}},
      {"started", iso8601_utc(run.started_unix)},
      {"elapsed_s", ms(run.elapsed_s)},
      {"generation", run.generation},
      {"generations", run.generations},
      {"evaluations", run.figures.told},
      {"simulated", run.figures.simulated},
      {"best_fitness", run.best_fitness ? nlohmann::json(*run.best_fitness) : nlohmann::json()},
      {"timeouts", run.figures.timeouts},
      {"crashes", run.figures.crashes},
      {"lost", run.figures.lost},
      {"slots", slots},
      {"workers", std::move(workers)},
      {"departed", std::move(left)},
  };
}

void write_status_file(const std::string& path, const nlohmann::json& doc) {
  const std::string tmp = path + ".tmp";
  const std::string text = doc.dump(1) + "\n";
  std::FILE* f = std::fopen(tmp.c_str(), "we");
  if (f == nullptr) system_failure(tmp, "cannot write");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) system_failure(tmp, "cannot write");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) system_failure(path, "cannot rename into place");
}

}  // namespace gripfarm
