#include "common/protocol.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <optional>
#include <system_error>

#include "common/json_limits.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

namespace {

using nlohmann::json;

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

[[noreturn]] void fail(const std::string& where, const std::string& problem) {
  throw ProtocolError(where + ": " + problem);
}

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

void check_job_id(std::uint64_t id) {
  if (id < 1 || id > kMaxJobId) fail("job_id", "must be in [1, 2^53 - 1]");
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

void check_version(int version) {
  if (version < kOldestProtocolVersion || version > kProtocolVersion) {
    fail("protocol", "version " + std::to_string(version) + " not supported (this build speaks " +
                         std::to_string(kOldestProtocolVersion) + " to " +
                         std::to_string(kProtocolVersion) + ")");
  }
}

json envelope(const char* type, int version) { return json{{"type", type}, {"protocol", version}}; }

// ---- fast paths for the two hot messages --------------------------------------------------
// `results` and `jobs` exactly as this implementation writes them (compact, fields in our
// order, no escapes) are read without building a JSON tree. Anything else, including any value
// the strict validation below would refuse, makes the fast path give up, and the payload goes
// through the general parser, so what is accepted and every error message stay the same.

class FastReader {
 public:
  explicit FastReader(std::string_view s) : s_(s) {}
  bool lit(std::string_view t) {
    if (s_.substr(pos_, t.size()) != t) return false;
    pos_ += t.size();
    return true;
  }
  bool at_end() const { return pos_ == s_.size(); }
  /// A supported protocol version, written as one digit.
  bool version(int& out) {
    if (pos_ >= s_.size()) return false;
    const int v = s_[pos_] - '0';
    if (v < kOldestProtocolVersion || v > kProtocolVersion) return false;
    ++pos_;
    out = v;
    return true;
  }
  bool peek(char c) const { return pos_ < s_.size() && s_[pos_] == c; }
  /// A JSON string without escapes or control/non-ASCII bytes.
  bool plain_string(std::string& out) {
    if (!lit("\"")) return false;
    const std::size_t start = pos_;
    while (pos_ < s_.size()) {
      const unsigned char c = static_cast<unsigned char>(s_[pos_]);
      if (c == '"') {
        out.assign(s_.data() + start, pos_ - start);
        ++pos_;
        return true;
      }
      if (c < 0x20 || c >= 0x7f || c == '\\') return false;
      ++pos_;
    }
    return false;
  }
  /// A JSON integer (digits only) in [1, kMaxJobId].
  bool job_id(std::uint64_t& out) {
    const std::size_t start = pos_;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
    const std::size_t n = pos_ - start;
    if (n == 0 || n > 16 || s_[start] == '0') return false;
    if (pos_ < s_.size() && (s_[pos_] == '.' || s_[pos_] == 'e' || s_[pos_] == 'E')) return false;
    std::uint64_t v = 0;
    for (std::size_t i = start; i < pos_; ++i) v = v * 10 + static_cast<std::uint64_t>(s_[i] - '0');
    if (v < 1 || v > kMaxJobId) return false;
    out = v;
    return true;
  }
  /// A JSON number (strict grammar) that is a finite double.
  bool number(double& out) {
    const std::size_t start = pos_;
    auto digits = [&] {
      const std::size_t d = pos_;
      while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
      return pos_ - d;
    };
    if (peek('-')) ++pos_;
    const std::size_t int_start = pos_;
    const std::size_t int_digits = digits();
    if (int_digits == 0 || (int_digits > 1 && s_[int_start] == '0')) return false;
    bool integral = true;  // nlohmann reads "-0" as the integer 0, i.e. +0.0: leave it to it
    if (peek('.')) {
      ++pos_;
      integral = false;
      if (digits() == 0) return false;
    }
    if (peek('e') || peek('E')) {
      ++pos_;
      integral = false;
      if (peek('+') || peek('-')) ++pos_;
      if (digits() == 0) return false;
    }
    const auto r = std::from_chars(s_.data() + start, s_.data() + pos_, out);
    return r.ec == std::errc() && r.ptr == s_.data() + pos_ && std::isfinite(out) &&
           !(integral && out == 0 && std::signbit(out));
  }

 private:
  std::string_view s_;
  std::size_t pos_{0};
};

std::optional<ResultsMsg> fast_results(std::string_view payload, int& version) {
  FastReader r(payload);
  ResultsMsg m;
  if (!r.lit(R"({"type":"results","protocol":)") || !r.version(version)) return std::nullopt;
  if (r.lit(R"(,"run_id":)") && (!r.plain_string(m.run_id) || version < 3)) return std::nullopt;
  if (!r.lit(R"(,"results":[)")) return std::nullopt;
  std::string reason;
  do {
    JobResult jr;
    EvalResult& e = jr.result;
    if (!r.lit(R"({"job_id":)") || !r.job_id(jr.job_id)) return std::nullopt;
    if (r.lit(R"(,"status":"ok","reason":null)")) {
      e.penalised = false;
      e.reason = Reason::kNone;
    } else if (r.lit(R"(,"status":"penalty","reason":)") && r.plain_string(reason)) {
      const auto parsed = reason_from_code(reason);
      if (!parsed) return std::nullopt;
      e.penalised = true;
      e.reason = *parsed;
    } else {
      return std::nullopt;
    }
    if (!r.lit(R"(,"fitness":)") || !r.number(e.fitness)) return std::nullopt;
    if (!r.lit(R"(,"wall_time_s":)") || !r.number(e.wall_time_s) || e.wall_time_s < 0)
      return std::nullopt;
    if (!r.lit("}")) return std::nullopt;
    m.results.push_back(std::move(jr));
  } while (r.lit(","));
  if (!r.lit("]}") || !r.at_end()) return std::nullopt;
  return m;
}

std::optional<JobsMsg> fast_jobs(std::string_view payload, int& version) {
  FastReader r(payload);
  JobsMsg m;
  if (!r.lit(R"({"type":"jobs","protocol":)") || !r.version(version) || !r.lit(R"(,"run_id":)") ||
      !r.plain_string(m.run_id)) {
    return std::nullopt;
  }
  if (!r.lit(R"(,"scenario_hash":)") || !r.plain_string(m.scenario_hash) ||
      m.scenario_hash.empty()) {
    return std::nullopt;
  }
  if (!r.lit(R"(,"jobs":[)")) return std::nullopt;  // e.g. a "scenario" comes first: general path
  do {
    JobSpec job;
    if (!r.lit(R"({"job_id":)") || !r.job_id(job.job_id) || !r.lit(R"(,"genes":[)"))
      return std::nullopt;
    do {
      double g = 0;
      if (!r.number(g)) return std::nullopt;
      job.genes.push_back(g);
    } while (r.lit(","));
    if (!r.lit("]}")) return std::nullopt;
    m.jobs.push_back(std::move(job));
  } while (r.lit(","));
  if (!r.lit("]}") || !r.at_end()) return std::nullopt;
  return m;
}

}  // namespace

/// Results without diagnostics, written directly (same fields and order as job_result_to_json).
static std::string encode_plain_results(const ResultsMsg& m, int version) {
  std::string out = R"({"type":"results","protocol":)" + std::to_string(version);
  if (!m.run_id.empty() && version >= 3) out += R"(,"run_id":)" + json(m.run_id).dump();
  out += R"(,"results":[)";
  for (std::size_t i = 0; i < m.results.size(); ++i) {
    const JobResult& r = m.results[i];
    check_job_id(r.job_id);
    if (!std::isfinite(r.result.fitness)) fail("results[].fitness", "must be finite");
    if (i > 0) out += ',';
    out += R"({"job_id":)";
    out += std::to_string(r.job_id);
    out += r.result.penalised
               ? R"(,"status":"penalty","reason":)" + json(reason_code(r.result.reason)).dump()
               : std::string(R"(,"status":"ok","reason":null)");
    out += R"(,"fitness":)";
    out += json_number_text(r.result.fitness);
    out += R"(,"wall_time_s":)";
    out += json_number_text(r.result.wall_time_s);
    out += '}';
  }
  out += "]}";
  return out;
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
  if (has_diagnostics(e)) {
    json full = to_json(e);
    for (const char* k : {"status", "reason", "fitness", "wall_time_s"}) full.erase(k);
    out["diagnostics"] = std::move(full);
  }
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

std::string fnv1a64_hex(std::string_view text, std::uint64_t basis) {
  std::uint64_t h = basis;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= kFnv1a64Prime;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string scenario_hash_for_protocol(const Scenario& scenario, int version) {
  check_version(version);
  return version == 1 ? fnv1a64_hex(scenario.source, kProtocol1HashBasis)
                      : scenario_hash(scenario);
}

std::string json_number_text(double value) {
  if (!std::isfinite(value)) fail("number", "must be finite");
  char buf[32];
  const auto end = std::to_chars(buf, buf + sizeof buf, value).ptr;  // shortest exact form
  std::string out(buf, end);
  // A bare integer would read back as a JSON integer; keep it a float, as nlohmann writes it.
  if (out.find_first_of(".e") == std::string::npos) out += ".0";
  return out;
}

std::string genes_to_json_text(const std::vector<double>& genes) {
  std::string out = "[";
  for (std::size_t i = 0; i < genes.size(); ++i) {
    if (i > 0) out += ',';
    out += json_number_text(genes[i]);
  }
  out += ']';
  return out;
}

std::string encode_jobs(const std::string& run_id, const std::string& scenario_hash,
                        const std::string* scenario, const std::vector<PreparedJob>& jobs,
                        int version) {
  check_version(version);
  std::string out = R"({"type":"jobs","protocol":)" + std::to_string(version) + R"(,"run_id":)" +
                    json(run_id).dump() + R"(,"scenario_hash":)" + json(scenario_hash).dump();
  if (scenario != nullptr) out += R"(,"scenario":)" + *scenario;
  out += R"(,"jobs":[)";
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    check_job_id(jobs[i].job_id);
    if (i > 0) out += ',';
    out += R"({"job_id":)";
    out += std::to_string(jobs[i].job_id);
    out += R"(,"genes":)";
    out += jobs[i].genes_json;
    out += '}';
  }
  out += "]}";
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
                     fast = encode_plain_results(m, version);
                     return;
                   }
                   if (!m.run_id.empty() && version >= 3) j["run_id"] = m.run_id;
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
    if (auto m = fast_results(payload, fast_version)) {
      if (version != nullptr) *version = fast_version;
      return std::move(*m);
    }
  } else if (payload.starts_with(R"({"type":"jobs",)")) {
    if (auto m = fast_jobs(payload, fast_version)) {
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
              {"type", "protocol", "run_id", "heartbeat_ms", "liveness", "max_message_bytes"});
    WelcomeMsg m;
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
    only_keys(j, type, {"type", "protocol", "results", "run_id"});
    const json& results = field(j, type, "results");
    if (!results.is_array() || results.empty())
      fail("results.results", "must be a non-empty array");
    ResultsMsg m;
    if (j.contains("run_id")) {
      if (given.get<long long>() < 3) fail("results.run_id", "unknown field");
      m.run_id = text(j, type, "run_id");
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
