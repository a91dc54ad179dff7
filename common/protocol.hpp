#pragma once
// The farm's wire messages (docs/protocol.md): JSON objects, one per ZeroMQ frame, between the
// coordinator's ROUTER and each worker's DEALER. Pure data and strict validation, no ZeroMQ here.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/build_info.hpp"
#include "common/eval_result.hpp"

namespace gripfarm {

struct Scenario;

/// Version every message carries in its "protocol" field (docs/protocol.md). Version 3 added the
/// build id and protocol range to `hello` and the `refused`, `finished` and status messages;
/// version 2 fixed the scenario hash's FNV-1a offset basis (version 1 had a digit missing).
inline constexpr int kProtocolVersion = 3;
/// Oldest version still decoded and spoken: the coordinator answers a version-1 `hello` in
/// version 1 with the version-1 scenario hash (scenario_hash_for_protocol). Other versions are
/// dropped.
inline constexpr int kOldestProtocolVersion = 1;
/// FNV-1a 64's offset basis and prime (the standard ones).
inline constexpr std::uint64_t kFnv1a64OffsetBasis = 14695981039346656037ULL;
inline constexpr std::uint64_t kFnv1a64Prime = 1099511628211ULL;
/// The offset basis protocol version 1 used by mistake (the standard one without its last digit).
inline constexpr std::uint64_t kProtocol1HashBasis = 1469598103934665603ULL;
/// Default largest accepted message payload, bytes (both sides; configurable).
inline constexpr std::size_t kDefaultMaxMessageBytes = 16u << 20;
/// Job ids are integers in [1, kMaxJobId] so that any JSON implementation holds them exactly.
inline constexpr std::uint64_t kMaxJobId = (std::uint64_t{1} << 53) - 1;

/// A message that is not valid protocol: not JSON, wrong shape, unknown type or wrong version.
class ProtocolError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// worker -> coordinator, first message on every (re)connection.
struct HelloMsg {
  std::string host;
  long long pid{0};
  int slots{1};  ///< evaluations the worker runs at once, >= 1
  /// The worker's build (protocol 3; required there, absent in versions 1 and 2). Defaults to
  /// this binary's: the coordinator refuses a worker whose physics id differs from its own.
  std::optional<BuildInfo> build{build_info()};
  /// The protocol versions the worker speaks (protocol 3; the hello's own version in 1 and 2).
  int protocol_min{kProtocolVersion};
  int protocol_max{kProtocolVersion};
  bool operator==(const HelloMsg&) const = default;
};

/// coordinator -> worker, answer to hello: the heartbeat rules and limits the worker must follow.
struct WelcomeMsg {
  std::string run_id;
  int heartbeat_ms{1000};
  int liveness{3};
  std::uint64_t max_message_bytes{kDefaultMaxMessageBytes};
  /// Which hello on this connection it answers (protocol 3; in [1, kMaxJobId], 0 = not sent):
  /// the worker names it in its results, so an answer to an earlier hello is told apart from
  /// one to the current hello whatever order the two arrive in.
  std::uint64_t incarnation{0};
  bool operator==(const WelcomeMsg&) const = default;
};

/// Both directions: "I am alive" when nothing else was sent for heartbeat_ms.
struct HeartbeatMsg {
  bool operator==(const HeartbeatMsg&) const = default;
};

/// One individual to evaluate.
struct JobSpec {
  std::uint64_t job_id{0};
  std::vector<double> genes;
  bool operator==(const JobSpec&) const = default;
};

/// coordinator -> worker: one or more jobs on one scenario. `scenario` (the validated scenario
/// document) is sent the first time a worker sees `scenario_hash`; afterwards only the hash.
struct JobsMsg {
  std::string run_id;
  std::string scenario_hash;
  std::optional<nlohmann::json> scenario;
  std::vector<JobSpec> jobs;
  bool operator==(const JobsMsg&) const = default;
};

/// The outcome of one job: an EvalResult (status, reason, fitness, wall time; the rest of
/// EvalResult travels as "diagnostics").
struct JobResult {
  std::uint64_t job_id{0};
  EvalResult result;
};

/// worker -> coordinator: results of one or more jobs, in any order.
struct ResultsMsg {
  std::vector<JobResult> results;
  /// The run they answer (its welcome's run_id; protocol 3, optional when read, "" = not sent):
  /// the coordinator refuses results of another run.
  std::string run_id;
  /// The incarnation of the welcome they answer (protocol 3, optional when read, 0 = not sent):
  /// the coordinator drops results of another incarnation of the same connection.
  std::uint64_t incarnation{0};
};

/// worker -> coordinator: jobs the worker cannot run. `error` is "unknown_scenario" (send the
/// scenario again), "bad_scenario" (it does not parse or its hash differs) or "bad_job".
struct RejectMsg {
  std::vector<std::uint64_t> job_ids;
  std::string error;
  std::string detail;
  bool operator==(const RejectMsg&) const = default;
};

/// worker -> coordinator: leaving now; its jobs can be re-queued at once.
struct ByeMsg {
  bool operator==(const ByeMsg&) const = default;
};

/// coordinator -> worker: "I do not know you" (e.g. after a coordinator restart): drop all jobs
/// and send hello again.
struct ReconnectMsg {
  bool operator==(const ReconnectMsg&) const = default;
};

/// coordinator -> worker (protocol 3): "I will not work with you", e.g. a different physics id,
/// an unsupported protocol or a malformed hello. The worker prints `reason` and exits
/// (kRefusedExitCode); the coordinator keeps running.
struct RefusedMsg {
  std::string reason;
  bool operator==(const RefusedMsg&) const = default;
};

/// coordinator -> worker (protocol 3): the run is over; no more jobs will come from this
/// coordinator. Sent to every connected worker at the end and as the answer to any later message.
struct FinishedMsg {
  std::string run_id;
  bool operator==(const FinishedMsg&) const = default;
};

/// any client -> coordinator (protocol 3): asks for the status document. The client is not a
/// worker and needs no hello.
struct StatusRequestMsg {
  bool operator==(const StatusRequestMsg&) const = default;
};

/// coordinator -> client (protocol 3): the status document (the same as RUN_DIR/status.json).
struct StatusMsg {
  nlohmann::json status;  ///< an object
  bool operator==(const StatusMsg&) const = default;
};

using Message =
    std::variant<HelloMsg, WelcomeMsg, HeartbeatMsg, JobsMsg, ResultsMsg, RejectMsg, ByeMsg,
                 ReconnectMsg, RefusedMsg, FinishedMsg, StatusRequestMsg, StatusMsg>;

/// Exit status of `gripfarm worker` when the coordinator refused it (docs/protocol.md).
inline constexpr int kRefusedExitCode = 5;

/// The problem with a payload that claims to be a hello ("type": "hello") but does not decode,
/// e.g. "hello.build: unknown field"; std::nullopt when it is no hello or decodes fine. Lets the
/// coordinator answer a bad hello with `refused` instead of dropping it silently. Stores the
/// payload's protocol version (when it is a supported one; otherwise kProtocolVersion) in
/// `*version`.
std::optional<std::string> hello_problem(std::string_view payload, std::size_t max_bytes,
                                         int* version);

/// The "type" field of a message, e.g. "jobs".
std::string message_type(const Message& message);

/// Serialises to the wire form (compact JSON text) of protocol `version` (kOldestProtocolVersion
/// to kProtocolVersion; the messages' fields are the same in both). Throws ProtocolError for a
/// message that would not validate (non-finite genes or fitness, job id out of range, slots < 1)
/// or an unsupported version.
std::string encode(const Message& message, int version = kProtocolVersion);

/// Parses and strictly validates one payload of at most `max_bytes`, of any supported version;
/// stores the payload's version in `*version` when given. Throws ProtocolError naming the first
/// problem (size, JSON syntax, type, version, field).
Message decode(std::string_view payload, std::size_t max_bytes = kDefaultMaxMessageBytes,
               int* version = nullptr);

/// FNV-1a 64 of `text`'s bytes with offset basis `basis`, as 16 lower-case hex digits.
std::string fnv1a64_hex(std::string_view text, std::uint64_t basis = kFnv1a64OffsetBasis);
/// The scenario hash a peer of protocol `version` expects in `jobs.scenario_hash`: FNV-1a 64 of
/// the scenario document's compact dump (keys sorted), i.e. scenario_hash() for version 2; with
/// the basis kProtocol1HashBasis for version 1. Throws ProtocolError for another version.
std::string scenario_hash_for_protocol(const Scenario& scenario, int version);

/// The wire object of one result, {"job_id", "status", "reason", "fitness", "wall_time_s",
/// "diagnostics"?}; diagnostics are left out for a result with no simulation data.
nlohmann::json job_result_to_json(const JobResult& result);
/// Strict inverse of job_result_to_json; throws ProtocolError.
JobResult job_result_from_json(const nlohmann::json& j);
/// True when a result carries simulation data worth sending as "diagnostics".
bool has_diagnostics(const EvalResult& result);

/// A finite double as JSON text that reads back to the same bits. Throws ProtocolError otherwise.
std::string json_number_text(double value);
/// json_number_text(value) appended to `out` (no string of its own on the hot paths).
void append_json_number(std::string& out, double value);
/// Genes as a JSON array in the shortest text that reads back to the same doubles.
/// Throws ProtocolError for a non-finite value.
std::string genes_to_json_text(const std::vector<double>& genes);

/// A job whose genes are already JSON text (genes_to_json_text), for the coordinator's fast path.
struct PreparedJob {
  std::uint64_t job_id{0};
  std::string_view genes_json;
};
/// The same wire text as encode(JobsMsg{...}) up to number formatting, built without a JSON tree;
/// `scenario` is the document's compact text (Scenario::source), or null to send only the hash.
std::string encode_jobs(const std::string& run_id, const std::string& scenario_hash,
                        const std::string* scenario, const std::vector<PreparedJob>& jobs,
                        int version = kProtocolVersion);

}  // namespace gripfarm
