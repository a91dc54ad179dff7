#pragma once
// The workers connected now (one per hello on a connection), their capacity and what each holds,
// the ready queue they are served from, and the record of who joined and left (workers.jsonl, the
// status document's departed list). No socket: the router delivers, the pool remembers.

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <unordered_set>
#include <vector>

#include "common/protocol.hpp"
#include "coordinator/broker/membership.hpp"
#include "coordinator/run/job_table.hpp"

namespace gripfarm {

struct WorkerState {
  std::string identity;  ///< the ROUTER's routing id of its connection
  std::string name;      ///< host:pid, for logs and the journal
  std::string key;       ///< its CURVE public key (Z85; "" without CURVE)
  int slots{1};
  int protocol{kProtocolVersion};  ///< the version of its hello: it is answered in that version
  std::uint64_t incarnation{0};    ///< unique per hello: a second hello is a new worker
  int missed_deadlines{0};         ///< deadlines passed in a row, no result accepted in between
  bool last_resort{false};  ///< dropped for missed deadlines before: jobs only if no one else
  Clock::time_point last_heard, last_sent;
  bool knows_scenario{false};
  bool disabled{false};     ///< set by WorkerPool::disable(): no more jobs, for good
  bool ready{false};        ///< in the pool's ready queue
  std::unordered_set<std::uint64_t> in_flight;
  MemberRecord member;  ///< what status.json and workers.jsonl show of it
};

/// True when `w` (this connection, its key or its host:pid) gave one of the job's held answers.
bool answered_by(const JobState& job, const WorkerState& w);

/// A connection's routing id as hex, for logs about peers that never said hello.
std::string printable_identity(const std::string& identity);

class WorkerPool {
 public:
  /// Opens RUN_DIR/workers.jsonl (appending). Throws std::runtime_error naming the file.
  void open_log(const std::string& path) { log_ = std::make_unique<WorkersLog>(path); }
  WorkersLog& log() { return *log_; }

  WorkerState* find(const std::string& identity);
  const WorkerState* find(const std::string& identity) const;
  WorkerState& at(const std::string& identity) { return workers_.at(identity); }
  bool contains(const std::string& identity) const { return workers_.contains(identity); }
  std::size_t size() const { return workers_.size(); }
  bool empty() const { return workers_.empty(); }
  const std::map<std::string, WorkerState>& all() const { return workers_; }
  std::map<std::string, WorkerState>& all() { return workers_; }
  /// host:pid of a connected worker, else "unknown peer <hex id>".
  std::string name_of(const std::string& identity) const;
  /// Some worker may still get jobs (not disabled by a scenario it cannot use).
  bool any_usable() const;

  /// A worker from its hello, served first; its member record is `member` (member_of()).
  WorkerState& join(const std::string& identity, const HelloMsg& hello, int version,
                    MemberRecord member, Clock::time_point now);
  /// Forgets a worker, recording `reason` and `detail` in workers.jsonl and the departed list;
  /// returns the jobs it held, highest id first (re-queued at the front, they keep ask order).
  std::vector<std::uint64_t> leave(const std::string& identity, const char* reason,
                                   const std::string& detail);

  /// What the usable (not disabled) workers of one kind, regular or last resort, add up to.
  struct Usable {
    std::size_t workers{0};
    std::size_t slots{0};
    std::size_t in_flight{0};  ///< jobs they hold
  };
  const Usable& usable(bool last_resort) const { return usable_[last_resort ? 1 : 0]; }

  /// The load-balancing broker's ready queue (ZeroMQ Guide, ch. 3), one per kind: workers that
  /// may have room, in the order they got it (a join, a released job, or served with room
  /// left). The front one, taken out of the queue; nullptr when the queue is empty.
  WorkerState* next_ready(bool last_resort);
  /// Puts `w` at the back of its ready queue, unless it is there already or disabled.
  void make_ready(WorkerState& w);

  /// Gives `job` to `w` (its capacity holds it until release()).
  void lease(WorkerState& w, JobState& job);
  /// Frees the capacity a job occupies on its current worker, which becomes ready.
  void release(JobState& job);
  /// No more jobs for `w` (it cannot use the scenario): out of the ready queue and the sums.
  void disable(WorkerState& w);

  /// Workers dropped for missed deadlines, by host:pid: jobs only when no one else can take them.
  void mark_dropped(const std::string& name) { dropped_names_.insert(name); }

  /// The connected workers' member records (with what each holds), earliest joined first.
  std::vector<MemberRecord> connected() const;
  const std::deque<MemberRecord>& departed() const { return departed_; }

  struct Silence {
    std::vector<std::string> dead;  ///< silent for `liveness` heartbeats
    std::vector<std::string> idle;  ///< sent nothing for a heartbeat: due a heartbeat
  };
  /// Paranoid Pirate: who is due a heartbeat, and who is to be buried.
  Silence silence(Clock::time_point now, std::chrono::milliseconds heartbeat, int liveness) const;

 private:
  std::unique_ptr<WorkersLog> log_;
  void unready(WorkerState& w);

  std::map<std::string, WorkerState> workers_;
  std::deque<WorkerState*> ready_[2];  ///< regular, last resort (map nodes do not move)
  Usable usable_[2];
  std::deque<MemberRecord> departed_;  ///< the last 256 workers that left, oldest first
  std::set<std::string> dropped_names_;
  std::uint64_t incarnations_{0};
};

}  // namespace gripfarm
