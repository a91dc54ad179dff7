#pragma once
// Worker membership you can see (docs/farm.md, "Who is connected"): RUN_DIR/workers.jsonl, one
// line per join, leave or refusal, and the status document, written as RUN_DIR/status.json about
// once a second and sent as the answer to a `status_request` (docs/protocol.md).

#include <cstdio>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/build_info.hpp"
#include "common/eval_result.hpp"
#include "common/protocol.hpp"
#include "common/wall_time.hpp"
#include "coordinator/run/run_figures.hpp"

namespace gripfarm {

/// What the coordinator knows about one worker connection (one hello).
struct MemberRecord {
  std::string id;       ///< short id, "w" + the n-th hello this coordinator process accepted
  std::string name;     ///< host:pid, as in the journal's "worker" field
  std::string host;     ///< from the hello
  long long pid{0};     ///< from the hello
  std::string address;  ///< the connection's peer address (ZeroMQ "Peer-Address"; "" for ipc)
  std::string key_id;   ///< the CURVE client key the ZAP handler names ("User-Id"), "" without
  std::string connection;  ///< the connection's name, given by the ZAP handler (bans fall on it)
  std::optional<BuildInfo> build;  ///< absent for protocol 1 and 2 workers
  int protocol{0};                 ///< the version it is spoken to in
  int slots{1};
  std::size_t in_flight{0};  ///< jobs it holds now (filled in for a snapshot)
  long long evaluations{0};  ///< final results accepted from it (the journal's result entries)
  long long timeouts{0};     ///< of those, reason timeout
  long long crashes{0};      ///< crashed answers (a retried crash counts too)
  double joined_unix{0};
  double last_seen_unix{0};
  std::string left_reason;  ///< departed workers: bye, dead, deadlines, unreachable, restarted,
                            ///< refused, finished, stopped (docs/farm.md)
  std::string left_detail;  ///< e.g. "silent for 3 heartbeats", "connection lost"; may be ""
  double left_unix{0};
};

/// Why a well-formed hello is refused, if it is (docs/protocol.md, "Build id"): its physics id
/// differs from this build's (its results would differ), or it speaks no protocol version this
/// coordinator does.
std::optional<std::string> hello_refusal(const HelloMsg& hello);

/// A new member from its hello, spoken to in `version`, connected from `address` with CURVE key
/// `key_id`; joined and last seen now.
MemberRecord member_of(const HelloMsg& hello, int version, const std::string& address,
                       const std::string& key_id);

/// Counts one answer from `m`: a crash (retried or final) in crashes, anything else as an
/// evaluation (and a timeout also in timeouts).
void count_result(MemberRecord& m, const EvalResult& result);

/// RUN_DIR/workers.jsonl: one JSON object per line, appended and flushed per event; a run that
/// resumes appends to it.
class WorkersLog {
 public:
  /// Opens `path` for appending. Throws std::runtime_error naming the file.
  explicit WorkersLog(const std::string& path);
  ~WorkersLog();
  WorkersLog(const WorkersLog&) = delete;
  WorkersLog& operator=(const WorkersLog&) = delete;

  void join(const MemberRecord& m);
  /// m.left_reason says why.
  void leave(const MemberRecord& m);
  /// A hello answered with `refused`; `hello` holds whatever of it could be read.
  void refused(const MemberRecord& hello, const std::string& reason);
  /// A caught liar's `results` accepted results withdrawn (docs/security.md).
  void withdrawal(const std::string& name, const std::string& key, std::size_t results,
                  const std::string& reason);

 private:
  void write(nlohmann::json line);
  std::FILE* file_{nullptr};
};

/// The run's side of the status document.
struct RunStatus {
  std::string state;  ///< "running", "finished" or "stopped"
  std::string run_id, scenario, endpoint, run_dir;
  long long pid{0};
  std::string host;
  int generation{0}, generations{0};
  RunFigures figures;  ///< `simulated`: this session's
  std::optional<double> best_fitness;
  double started_unix{0}, elapsed_s{0};
};

/// The status document (docs/farm.md lists its fields): the run, connected workers and the
/// workers that left (most recent last).
nlohmann::json status_document(const RunStatus& run, const std::vector<MemberRecord>& connected,
                               const std::deque<MemberRecord>& departed);

/// Writes `doc` to `path` atomically (temporary file in the same directory, then rename), without
/// fsync: it is rewritten every second and worth nothing after a power cut. Throws
/// std::runtime_error naming the file.
void write_status_file(const std::string& path, const nlohmann::json& doc);

}  // namespace gripfarm
