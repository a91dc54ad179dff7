#include "common/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>

#include "common/json_limits.hpp"
#include "common/protocol_text.hpp"

namespace gripfarm {

namespace {

using nlohmann::json;

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

using protocol_detail::check_job_id;
using protocol_detail::check_version;
using protocol_detail::fail;

/// Rejects keys outside `allowed`, so a misspelt field is an error and never silently ignored.
void only_keys(const json& j, const std::string& where,
               std::initializer_list<const char*> allowed) {
  for (const auto& item : j.items()) {
    bool known = false;
    for (const char* a : allowed) known = known || item.key() == a;
    if (!known) fail(where + "." + item.key(), "unknown field");
  }
}

const json& field(const json& j, const std::string& where, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) fail(where + "." + key, "missing");
  return *it;
}

std::string text(const json& j, const std::string& where, const char* key) {
  const json& v = field(j, where, key);
  if (!v.is_string()) fail(where + "." + key, "must be a string");
  return v.get<std::string>();
}

long long integer(const json& j, const std::string& where, const char* key, long long min,
                  long long max) {
  const json& v = field(j, where, key);
  if (!v.is_number_integer()) fail(where + "." + key, "must be an integer");
  if (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(max)) {
    fail(where + "." + key, "must be <= " + std::to_string(max));
  }
  const long long x = v.get<long long>();
  if (x < min || x > max) {
    fail(where + "." + key,
         "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return x;
}

std::uint64_t job_id(const json& j, const std::string& where) {
  return static_cast<std::uint64_t>(
      integer(j, where, "job_id", 1, static_cast<long long>(kMaxJobId)));
}

std::vector<double> genes_of(const json& v, const std::string& where) {
  if (!v.is_array() || v.empty()) fail(where, "must be a non-empty array of numbers");
  std::vector<double> out;
  out.reserve(v.size());
  for (const auto& x : v) {
    if (!x.is_number()) fail(where, "must hold only numbers");
    const double d = x.get<double>();
    if (!std::isfinite(d)) fail(where, "must hold finite numbers");
    out.push_back(d);
  }
  return out;
}

json envelope(const char* type, int version) { return json{{"type", type}, {"protocol", version}}; }

}  // namespace

void protocol_detail::fail(const std::string& where, const std::string& problem) {
  throw ProtocolError(where + ": " + problem);
}

void protocol_detail::check_job_id(std::uint64_t id) {
  if (id < 1 || id > kMaxJobId) fail("job_id", "must be in [1, 2^53 - 1]");
}

void protocol_detail::check_version(int version) {
  if (version < kOldestProtocolVersion || version > kProtocolVersion) {
    fail("protocol", "version " + std::to_string(version) + " not supported (this build speaks " +
                         std::to_string(kOldestProtocolVersion) + " to " +
                         std::to_string(kProtocolVersion) + ")");
  }
}


std::string message_type(const Message& message) {
  return std::visit(Overloaded{
                        [](const HelloMsg&) { return "hello"; },
                        [](const WelcomeMsg&) { return "welcome"; },
                        [](const HeartbeatMsg&) { return "heartbeat"; },
                        [](const JobsMsg&) { return "jobs"; },
                        [](const ResultsMsg&) { return "results"; },
                        [](const RejectMsg&) { return "reject"; },
                        [](const ByeMsg&) { return "bye"; },
                        [](const ReconnectMsg&) { return "reconnect"; },
                        [](const RefusedMsg&) { return "refused"; },
                        [](const FinishedMsg&) { return "finished"; },
                        [](const StatusRequestMsg&) { return "status_request"; },
                        [](const StatusMsg&) { return "status"; },
                    },
                    message);
}

json job_result_to_json(const JobResult& r) {
  if (!std::isfinite(r.result.fitness)) fail("results[].fitness", "must be finite");
  check_job_id(r.job_id);
  const EvalResult& e = r.result;
  json out{{"job_id", r.job_id},
           {"status", e.penalised ? "penalty" : "ok"},
           {"reason", e.penalised ? json(reason_code(e.reason)) : json(nullptr)},
           {"fitness", e.fitness},
           {"wall_time_s", e.wall_time_s}};
  if (has_diagnostics(e)) out["diagnostics"] = verdict_json(e);
  return out;
}

bool has_diagnostics(const EvalResult& e) {
  // A graded pre-check penalty simulates nothing but carries its grade (fitness = penalty + grade).
  return e.simulated || !e.contacts.empty() || e.steps != 0 || e.f_weight_n != 0 ||
         e.f_support_n != 0 || e.grade != 0;
}

JobResult job_result_from_json(const json& j) {
  const std::string where = "results[]";
  if (!j.is_object()) fail(where, "must be an object");
  only_keys(j, where, {"job_id", "status", "reason", "fitness", "wall_time_s", "diagnostics"});
  JobResult out;
  out.job_id = job_id(j, where);
  const json& wall = field(j, where, "wall_time_s");
  if (!wall.is_number() || !std::isfinite(wall.get<double>()) || wall.get<double>() < 0) {
    fail(where + ".wall_time_s", "must be a finite number >= 0");
  }
  const auto d = j.find("diagnostics");
  if (d == j.end()) {  // the common case for quick objectives: no detour through a merged object
    const json& status = field(j, where, "status");
    const json& reason = field(j, where, "reason");
    const json& fitness = field(j, where, "fitness");
    if (status != "ok" && status != "penalty")
      fail(where + ".status", "must be \"ok\" or \"penalty\"");
    EvalResult& e = out.result;
    e.penalised = status == "penalty";
    if (e.penalised) {
      if (!reason.is_string()) fail(where + ".reason", "a penalty needs a reason code");
      const auto parsed = reason_from_code(reason.get<std::string>());
      if (!parsed) fail(where + ".reason", "unknown code " + reason.dump());
      e.reason = *parsed;
    } else {
      if (!reason.is_null()) fail(where + ".reason", "must be null when status is ok");
      e.reason = Reason::kNone;
    }
    if (!fitness.is_number() || !std::isfinite(fitness.get<double>()))
      fail(where + ".fitness", "must be a finite number");
    e.fitness = fitness.get<double>();
    e.wall_time_s = wall.get<double>();
    return out;
  }
  if (!d->is_object()) fail(where + ".diagnostics", "must be an object");
  json merged = *d;
  for (const char* k : {"status", "reason", "fitness", "wall_time_s"}) {
    if (merged.contains(k)) fail(where + ".diagnostics." + k, "belongs at the top level");
  }
  merged["status"] = field(j, where, "status");
  merged["reason"] = field(j, where, "reason");
  merged["fitness"] = field(j, where, "fitness");
  merged["wall_time_s"] = wall;
  try {
    out.result = eval_result_from_json(merged);
  } catch (const std::exception& e) {
    fail(where, e.what());
  }
  return out;
}

std::string encode(const Message& message, int version) {
  check_version(version);
  std::string fast;
  json j = envelope(message_type(message).c_str(), version);
  std::visit(Overloaded{
                 [&](const HelloMsg& m) {
                   if (m.slots < 1) fail("hello.slots", "must be >= 1");
                   j["host"] = m.host;
                   j["pid"] = m.pid;
                   j["slots"] = m.slots;
                   if (version >= 3) {  // versions 1 and 2 have no build id and no range
                     if (!m.build) fail("hello.build", "required in protocol 3");
                     j["build"] = to_json(*m.build);
                     if (m.protocol_min < 1 || m.protocol_min > m.protocol_max ||
                         version < m.protocol_min || version > m.protocol_max) {
                       fail("hello.protocol_min", "the range must hold the hello's version");
                     }
                     j["protocol_min"] = m.protocol_min;
                     j["protocol_max"] = m.protocol_max;
                   }
                 },
                 [&](const WelcomeMsg& m) {
                   j["run_id"] = m.run_id;
                   j["heartbeat_ms"] = m.heartbeat_ms;
                   j["liveness"] = m.liveness;
                   j["max_message_bytes"] = m.max_message_bytes;
                   if (m.incarnation != 0 && version >= 3) {
                     if (m.incarnation > kMaxJobId)
                       fail("welcome.incarnation", "must be in [1, 2^53 - 1]");
                     j["incarnation"] = m.incarnation;
                   }
                 },
                 [&](const HeartbeatMsg&) {},
                 [&](const JobsMsg& m) {
                   j["run_id"] = m.run_id;
                   j["scenario_hash"] = m.scenario_hash;
                   if (m.scenario) j["scenario"] = *m.scenario;
                   json jobs = json::array();
                   for (const auto& job : m.jobs) {
                     check_job_id(job.job_id);
                     for (double g : job.genes) {
                       if (!std::isfinite(g)) fail("jobs[].genes", "must hold finite numbers");
                     }
                     jobs.push_back(json{{"job_id", job.job_id}, {"genes", job.genes}});
                   }
                   j["jobs"] = std::move(jobs);
                 },
                 [&](const ResultsMsg& m) {
                   if (std::none_of(m.results.begin(), m.results.end(),
                                    [](const JobResult& r) { return has_diagnostics(r.result); })) {
                     // Quick objectives: no JSON tree per result.
                     fast = protocol_detail::encode_plain_results(m, version);
                     return;
                   }
                   if (!m.run_id.empty() && version >= 3) j["run_id"] = m.run_id;
                   if (m.incarnation != 0 && version >= 3) {
                     if (m.incarnation > kMaxJobId)
                       fail("results.incarnation", "must be in [1, 2^53 - 1]");
                     j["incarnation"] = m.incarnation;
                   }
                   json results = json::array();
                   for (const auto& r : m.results) results.push_back(job_result_to_json(r));
                   j["results"] = std::move(results);
                 },
                 [&](const RejectMsg& m) {
                   for (auto id : m.job_ids) check_job_id(id);
                   j["job_ids"] = m.job_ids;
                   j["error"] = m.error;
                   j["detail"] = m.detail;
                 },
                 [&](const ByeMsg&) {},
                 [&](const ReconnectMsg&) {},
                 [&](const RefusedMsg& m) { j["reason"] = m.reason; },
                 [&](const FinishedMsg& m) { j["run_id"] = m.run_id; },
                 [&](const StatusRequestMsg&) {},
                 [&](const StatusMsg& m) {
                   if (!m.status.is_object()) fail("status.status", "must be an object");
                   j["status"] = m.status;
                 },
             },
             message);
  return fast.empty() ? j.dump() : fast;
}

Message decode(std::string_view payload, std::size_t max_bytes, int* version) {
  int fast_version = 0;
  if (payload.size() > max_bytes) {
    fail("message", "oversized (" + std::to_string(payload.size()) + " bytes > limit " +
                        std::to_string(max_bytes) + ")");
  }
  if (payload.starts_with(R"({"type":"results",)")) {
    if (auto m = protocol_detail::fast_results(payload, fast_version)) {
      if (version != nullptr) *version = fast_version;
      return std::move(*m);
    }
  } else if (payload.starts_with(R"({"type":"jobs",)")) {
    if (auto m = protocol_detail::fast_jobs(payload, fast_version)) {
      if (version != nullptr) *version = fast_version;
      return std::move(*m);
    }
  }
  if (json_nests_deeper_than(payload)) fail("message", json_depth_problem());
  json j = json::parse(payload.begin(), payload.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) fail("message", "not valid JSON");
  if (!j.is_object()) fail("message", "must be a JSON object");
  const json& type_field = field(j, "message", "type");
  if (!type_field.is_string()) fail("message.type", "must be a string");
  const std::string type = type_field.get<std::string>();
  const json& given = field(j, type, "protocol");
  if (!given.is_number_integer() || given.get<long long>() < kOldestProtocolVersion ||
      given.get<long long>() > kProtocolVersion) {
    fail(type + ".protocol", "version " + given.dump() + " not supported (expected " +
                                 std::to_string(kOldestProtocolVersion) + " to " +
                                 std::to_string(kProtocolVersion) + ")");
  }
  if (version != nullptr) *version = static_cast<int>(given.get<long long>());

  if (type == "hello") {
    const int v = static_cast<int>(given.get<long long>());
    if (v >= 3) {
      only_keys(
          j, type,
          {"type", "protocol", "host", "pid", "slots", "build", "protocol_min", "protocol_max"});
    } else {
      only_keys(j, type, {"type", "protocol", "host", "pid", "slots"});
    }
    HelloMsg m;
    m.host = text(j, type, "host");
    m.pid = integer(j, type, "pid", 0, std::numeric_limits<long long>::max());
    m.slots = static_cast<int>(integer(j, type, "slots", 1, 100000));
    m.build.reset();
    m.protocol_min = m.protocol_max = v;
    if (v >= 3) {
      const json& b = field(j, type, "build");
      if (!b.is_object()) fail("hello.build", "must be an object");
      only_keys(b, "hello.build", {"version", "commit", "build_type", "physics"});
      BuildInfo info{text(b, "hello.build", "version"), text(b, "hello.build", "commit"),
                     text(b, "hello.build", "build_type"), text(b, "hello.build", "physics")};
      if (info.physics.empty()) fail("hello.build.physics", "must not be empty");
      m.build = std::move(info);
      m.protocol_min = static_cast<int>(integer(j, type, "protocol_min", 1, 1000000));
      m.protocol_max = static_cast<int>(integer(j, type, "protocol_max", 1, 1000000));
      if (m.protocol_min > v || m.protocol_max < v) {
        fail("hello.protocol_min", "the range [" + std::to_string(m.protocol_min) + ", " +
                                       std::to_string(m.protocol_max) +
                                       "] must hold the hello's version " + std::to_string(v));
      }
    }
    return m;
  }
  if (type == "refused") {
    only_keys(j, type, {"type", "protocol", "reason"});
    return RefusedMsg{text(j, type, "reason")};
  }
  if (type == "finished") {
    only_keys(j, type, {"type", "protocol", "run_id"});
    return FinishedMsg{text(j, type, "run_id")};
  }
  if (type == "status_request") {
    only_keys(j, type, {"type", "protocol"});
    return StatusRequestMsg{};
  }
  if (type == "status") {
    only_keys(j, type, {"type", "protocol", "status"});
    const json& doc = field(j, type, "status");
    if (!doc.is_object()) fail("status.status", "must be an object");
    return StatusMsg{doc};
  }
  if (type == "welcome") {
    only_keys(j, type,
              {"type", "protocol", "run_id", "heartbeat_ms", "liveness", "max_message_bytes",
               "incarnation"});
    WelcomeMsg m;
    if (j.contains("incarnation")) {
      if (given.get<long long>() < 3) fail("welcome.incarnation", "unknown field");
      m.incarnation = static_cast<std::uint64_t>(
          integer(j, type, "incarnation", 1, static_cast<long long>(kMaxJobId)));
    }
    m.run_id = text(j, type, "run_id");
    m.heartbeat_ms = static_cast<int>(integer(j, type, "heartbeat_ms", 1, 3600000));
    m.liveness = static_cast<int>(integer(j, type, "liveness", 1, 1000));
    m.max_message_bytes = static_cast<std::uint64_t>(
        integer(j, type, "max_message_bytes", 1024, std::numeric_limits<long long>::max()));
    return m;
  }
  if (type == "heartbeat" || type == "bye" || type == "reconnect") {
    only_keys(j, type, {"type", "protocol"});
    if (type == "heartbeat") return HeartbeatMsg{};
    if (type == "bye") return ByeMsg{};
    return ReconnectMsg{};
  }
  if (type == "jobs") {
    only_keys(j, type, {"type", "protocol", "run_id", "scenario_hash", "scenario", "jobs"});
    JobsMsg m;
    m.run_id = text(j, type, "run_id");
    m.scenario_hash = text(j, type, "scenario_hash");
    if (m.scenario_hash.empty()) fail("jobs.scenario_hash", "must not be empty");
    if (const auto s = j.find("scenario"); s != j.end()) {
      if (!s->is_object()) fail("jobs.scenario", "must be an object");
      m.scenario = *s;
    }
    const json& jobs = field(j, type, "jobs");
    if (!jobs.is_array() || jobs.empty()) fail("jobs.jobs", "must be a non-empty array");
    m.jobs.reserve(jobs.size());
    for (const auto& job : jobs) {
      if (!job.is_object()) fail("jobs.jobs[]", "must be an object");
      only_keys(job, "jobs.jobs[]", {"job_id", "genes"});
      m.jobs.push_back(JobSpec{job_id(job, "jobs.jobs[]"),
                               genes_of(field(job, "jobs.jobs[]", "genes"), "jobs.jobs[].genes")});
    }
    return m;
  }
  if (type == "results") {
    only_keys(j, type, {"type", "protocol", "results", "run_id", "incarnation"});
    const json& results = field(j, type, "results");
    if (!results.is_array() || results.empty())
      fail("results.results", "must be a non-empty array");
    ResultsMsg m;
    if (j.contains("run_id")) {
      if (given.get<long long>() < 3) fail("results.run_id", "unknown field");
      m.run_id = text(j, type, "run_id");
    }
    if (j.contains("incarnation")) {
      if (given.get<long long>() < 3) fail("results.incarnation", "unknown field");
      m.incarnation = static_cast<std::uint64_t>(
          integer(j, type, "incarnation", 1, static_cast<long long>(kMaxJobId)));
    }
    m.results.reserve(results.size());
    for (const auto& r : results) m.results.push_back(job_result_from_json(r));
    return m;
  }
  if (type == "reject") {
    only_keys(j, type, {"type", "protocol", "job_ids", "error", "detail"});
    RejectMsg m;
    const json& ids = field(j, type, "job_ids");
    if (!ids.is_array()) fail("reject.job_ids", "must be an array");
    for (const auto& id : ids) {
      if (!id.is_number_unsigned() || id.get<std::uint64_t>() < 1 ||
          id.get<std::uint64_t>() > kMaxJobId) {
        fail("reject.job_ids", "must hold job ids (integers in [1, 2^53 - 1])");
      }
      m.job_ids.push_back(id.get<std::uint64_t>());
    }
    m.error = text(j, type, "error");
    if (m.error != "unknown_scenario" && m.error != "bad_scenario" && m.error != "bad_job") {
      fail("reject.error", "must be unknown_scenario, bad_scenario or bad_job");
    }
    m.detail = j.contains("detail") ? text(j, type, "detail") : "";
    return m;
  }
  fail("message.type", "unknown type \"" + type + "\"");
}

std::optional<std::string> hello_problem(std::string_view payload, std::size_t max_bytes,
                                         int* version) {
  if (version != nullptr) *version = kProtocolVersion;
  if (payload.size() > max_bytes || json_nests_deeper_than(payload)) return std::nullopt;
  const json j = json::parse(payload.begin(), payload.end(), nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || j.value("type", json()) != "hello") return std::nullopt;
  const auto p = j.find("protocol");
  if (version != nullptr && p != j.end() && p->is_number_integer() &&
      p->get<long long>() >= kOldestProtocolVersion && p->get<long long>() <= kProtocolVersion) {
    *version = static_cast<int>(p->get<long long>());
  }
  try {
    (void)decode(payload, max_bytes);
  } catch (const ProtocolError& e) {
    return std::string(e.what());
  }
  return std::nullopt;
}

}  // namespace gripfarm
