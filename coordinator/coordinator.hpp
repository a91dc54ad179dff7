#pragma once
// The coordinator: holds the optimiser, binds a ROUTER, hands jobs to any worker with free
// capacity (load-balancing broker), collects results asynchronously, watches heartbeats
// (Paranoid Pirate) and per-job deadlines, and records everything in the run directory so a
// killed run resumes by replaying its journal.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "common/curve_keys.hpp"
#include "common/protocol.hpp"
#include "common/scenario.hpp"
#include "coordinator/optimizer.hpp"
#include "coordinator/progress.hpp"
#include "coordinator/run/journal.hpp"
#include "coordinator/run/journal_sync.hpp"

namespace gripfarm {

struct CoordinatorOptions {
  /// Loopback by default: other machines need CURVE keys (or --insecure; docs/security.md).
  std::string bind_endpoint{"tcp://127.0.0.1:5555"};
  /// CURVE on the ROUTER with this key pair; workers get in only with a key of `allow_list`
  /// (a file, re-read when it changes) or the coordinator's own public key (`gripfarm run`'s
  /// local workers). Unset: no CURVE.
  std::optional<CurveServerKeys> curve;
  std::string allow_list;
  /// Share of designs (seeded by the scenario's seed and the genes) evaluated again on another
  /// worker and compared bit for bit; a worker caught lying is dropped. 0: none, 1: all.
  double verify_share{0};
  /// Serve protocol 1 and 2 workers, whose hello has no build id (their physics is unchecked);
  /// false: refuse them, naming the reason (docs/protocol.md, "Older peers").
  bool allow_old_protocol{false};
  std::string run_dir;
  /// Continue the run in run_dir: results in its journal answer the optimiser without dispatch.
  bool resume{false};
  std::chrono::milliseconds heartbeat{1000};
  int liveness{3};  ///< missed heartbeats before a worker is declared dead
  /// A job with no result by dispatch + timeout_s (per job queued ahead of it per slot) + this
  /// slack is re-queued on another worker.
  double deadline_slack_s{5.0};
  /// A worker that lets this many job deadlines pass in a row (no result accepted from it in
  /// between) is dropped and its jobs re-queued; it may say hello again. >= 1.
  int drop_after_deadlines{3};
  /// A job whose deadline passed more than this many times is not re-queued again: it is final
  /// with reason "lost" and scored penalties.timeout. >= 0.
  int max_requeues{3};
  /// Largest message either side accepts; the scenario's first jobs message must fit
  /// (jobs_message_bytes_needed()).
  std::size_t max_message_bytes{kDefaultMaxMessageBytes};
  /// TCP connections one source address may hold at once (docs/security.md, "Before
  /// authentication"); more are refused before their handshake. 0: no limit.
  std::size_t max_connections_per_address{8};
  /// Progress through console() (coordinator/progress.hpp: per-generation line, live line or
  /// JSON, as the console's mode says); false: none.
  bool progress{true};
  /// What the progress output counts against; nullopt: the scenario's ga budget.
  std::optional<ProgressBudget> progress_budget;
  bool verbose{false};  ///< log every worker join and re-queue
  /// Resume: skip damaged journal lines and a damaged checkpoint (their designs are simulated
  /// again) instead of refusing to continue (docs/journal.md).
  bool repair{false};
  /// Seconds between checkpoints (written at a generation's end; also when the run ends); 0: none.
  double checkpoint_s{30.0};
  /// When the journal is made durable (fdatasync): what a power cut may cost (docs/journal.md).
  JournalSync journal_sync{JournalSync::kGeneration};
  /// Seconds the journal may hold lines before writing them (docs/journal.md, "Durability").
  double journal_hold_s{Journal::kDefaultHoldS};
  /// Designs the result cache holds at most (the oldest are evicted beyond).
  std::size_t cache_designs{1'000'000};
  /// The give-up rule: with no usable worker for this many heartbeats, while every worker that
  /// called meanwhile was refused or banned (at least one), the run stops, resumable
  /// (RunOutcome::no_usable_worker). 0: wait for ever.
  int give_up_heartbeats{60};
  /// After the run finished, seconds to keep answering `finished` to workers that call (e.g.
  /// one that was reconnecting when it ended); 0: return at once.
  double finished_linger_s{0};
  /// Called with the bound endpoint as soon as the socket listens, before the run directory is
  /// set up (gripfarm run releases its local workers: their handshakes overlap that set-up, and
  /// their hellos wait in the socket until run()).
  std::function<void(const std::string& endpoint)> on_listening;
};

/// How a run ended.
struct RunOutcome {
  bool finished{false};     ///< false when stopped early (signal); the run dir is resumable
  nlohmann::json result;    ///< the result.json document (empty when not finished)
  /// Stopped by the give-up rule (CoordinatorOptions::give_up_heartbeats); resumable.
  bool no_usable_worker{false};
};

/// Bytes the largest first jobs message for `scenario` can take (the scenario document and one
/// job with the longest gene text): the least workable max_message_bytes for it.
std::size_t jobs_message_bytes_needed(const Scenario& scenario);

class Coordinator {
 public:
  /// Prepares the run directory (fresh: snapshot; resume: replays the journal) and binds.
  /// Throws std::invalid_argument for options that do not fit the scenario (checked before
  /// anything is bound or written), std::runtime_error / zmq::error_t with a message for a bad
  /// directory or endpoint.
  Coordinator(Scenario scenario, CoordinatorOptions options, std::unique_ptr<Optimizer> optimizer);
  ~Coordinator();
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  /// The endpoint actually bound, with the port resolved (e.g. tcp://127.0.0.1:41123).
  std::string endpoint() const;

  /// Runs until the optimiser is done or `stop` turns true. `on_tick` (optional) is called about
  /// every 100 ms from the loop, e.g. to supervise local workers.
  RunOutcome run(const std::atomic<bool>& stop, const std::function<void()>& on_tick = {});

  /// Workers currently alive.
  std::size_t workers_alive() const;

  /// A resume of a run that had finished (its result.json is of this run and the journal answers
  /// every design): run() then only says so, and nothing in the run dir is written.
  bool already_finished() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gripfarm
