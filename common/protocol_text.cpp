// The protocol at the level of text, no JSON tree: the fast paths for `jobs` and `results`
// (common/protocol_text.hpp), exact numbers and genes, a jobs message from prepared genes, and
// the FNV-1a hashes of a scenario's text.

#include "common/protocol_text.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/scenario.hpp"

namespace gripfarm {

namespace {

using nlohmann::json;
using protocol_detail::check_job_id;
using protocol_detail::fail;

// `results` and `jobs` exactly as this implementation writes them (compact, fields in our
// order, no escapes) are read without building a JSON tree. Anything else, including any value
// the strict validation in protocol.cpp would refuse, makes the fast path give up, and the
// payload goes through the general parser, so what is accepted and every error message stay the
// same.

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

}  // namespace

std::optional<ResultsMsg> protocol_detail::fast_results(std::string_view payload, int& version) {
  FastReader r(payload);
  ResultsMsg m;
  if (!r.lit(R"({"type":"results","protocol":)") || !r.version(version)) return std::nullopt;
  if (r.lit(R"(,"run_id":)") && (!r.plain_string(m.run_id) || version < 3)) return std::nullopt;
  if (r.lit(R"(,"incarnation":)") && (!r.job_id(m.incarnation) || version < 3))
    return std::nullopt;  // the general path names the problem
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

std::optional<JobsMsg> protocol_detail::fast_jobs(std::string_view payload, int& version) {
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

std::string protocol_detail::encode_plain_results(const ResultsMsg& m, int version) {
  std::string out = R"({"type":"results","protocol":)" + std::to_string(version);
  if (!m.run_id.empty() && version >= 3) out += R"(,"run_id":)" + json(m.run_id).dump();
  if (m.incarnation != 0 && version >= 3) {
    if (m.incarnation > kMaxJobId) fail("results.incarnation", "must be in [1, 2^53 - 1]");
    out += R"(,"incarnation":)" + std::to_string(m.incarnation);
  }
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
    append_json_number(out, r.result.fitness);
    out += R"(,"wall_time_s":)";
    append_json_number(out, r.result.wall_time_s);
    out += '}';
  }
  out += "]}";
  return out;
}

void append_json_number(std::string& out, double value) {
  if (!std::isfinite(value)) fail("number", "must be finite");
  char buf[32];
  const char* end = std::to_chars(buf, buf + sizeof buf, value).ptr;  // shortest exact form
  const std::string_view text(buf, static_cast<std::size_t>(end - buf));
  out += text;
  // A bare integer would read back as a JSON integer; keep it a float, as nlohmann writes it.
  if (text.find_first_of(".e") == std::string_view::npos) out += ".0";
}

std::string json_number_text(double value) {
  std::string out;
  append_json_number(out, value);
  return out;
}

std::string genes_to_json_text(const std::vector<double>& genes) {
  std::string out;
  out.reserve(2 + genes.size() * 26);  // one allocation: at most 24 characters and a comma a gene
  out += '[';
  for (std::size_t i = 0; i < genes.size(); ++i) {
    if (i > 0) out += ',';
    append_json_number(out, genes[i]);
  }
  out += ']';
  return out;
}

std::string encode_jobs(const std::string& run_id, const std::string& scenario_hash,
                        const std::string* scenario, const std::vector<PreparedJob>& jobs,
                        int version) {
  protocol_detail::check_version(version);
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
  protocol_detail::check_version(version);
  return version == 1 ? fnv1a64_hex(scenario.source, kProtocol1HashBasis)
                      : scenario_hash(scenario);
}

}  // namespace gripfarm
