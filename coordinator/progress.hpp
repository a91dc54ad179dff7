#pragma once
// What a run shows of itself while it runs (docs/farm.md, "Progress output"): the per-generation
// line, the live line redrawn in place on a terminal, and the JSON object per generation for
// scripts. The formatting is pure (state -> text), so it is tested without a terminal; the
// ConsoleSink writes it and the log lines without mixing them up.

#include <chrono>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "common/ga_options.hpp"
#include "coordinator/run/run_figures.hpp"

namespace gripfarm {

/// What a run will do at most: a generation count (ga, ivakpour; random and steady_state: their
/// evaluation budget in population_size batches) and/or an evaluation count (random,
/// steady_state, cmaes, fixed design lists). 0: not known.
struct ProgressBudget {
  int generations{0};
  long long evaluations{0};
};

/// The budget the optimiser named by options.algorithm runs to (ga.generations,
/// ga.max_evaluations).
ProgressBudget progress_budget(const GaOptions& options);

/// A snapshot of a running coordinator.
struct ProgressState {
  /// Generations completed (history lines); the last one's number is generation - 1.
  int generations_done{0};
  ProgressBudget budget;
  double best{std::numeric_limits<double>::infinity()};  ///< of the last completed generation
  double best_so_far{std::numeric_limits<double>::infinity()};
  double mean{std::numeric_limits<double>::quiet_NaN()};  ///< of the last completed generation
  /// The run's figures; `told` is the results told so far (cache hits included, whole run; a
  /// generation's own line uses its record's count), `simulated` this session's.
  RunFigures figures;
  std::size_t workers{0};  ///< workers alive
  double elapsed_s{0};     ///< since this coordinator started (this session)
  /// What was already done when this session started (a resume): rates count only this session.
  long long evaluations_at_start{0};
  int generations_at_start{0};
};

/// Evaluations per second in this session (0 before any time passed).
double evaluation_rate(const ProgressState& state);

/// Seconds left: from the generation budget and this session's generation rate when there is a
/// generation budget, else from the evaluation budget and the evaluation rate; nullopt when no
/// budget is known or nothing was done yet in this session. 0 once the budget is reached.
std::optional<double> eta_seconds(const ProgressState& state);

/// "4.2s", "3m07s", "2h05m" (whole seconds from a minute on); "-" for nullopt.
std::string format_duration(std::optional<double> seconds);

/// `v` with six significant digits (printf's %.6g), as the coordinator's log lines show numbers.
std::string six_digits(double v);

/// The human line (no newline): `gen 12/200 best 3.1 (so far 2.9) mean 17.4 evals 2412 (5321/s)
/// workers 4 timeouts 1 crashed 0 elapsed 4.1s eta 1m03s`. "gen" shows the number of the last
/// completed generation (as in history.jsonl) over the generation budget ("?" when unknown, as
/// for cmaes); with an evaluation budget only, evals shows "2412/3000".
std::string progress_line(const ProgressState& state);

/// The per-generation object of --json-progress (docs/farm.md): event "generation", generation,
/// generations (budget, null when unknown), best, best_so_far, mean, evaluations,
/// max_evaluations (null when unknown), simulated, evals_per_s, workers, timeouts, crashes,
/// elapsed_s, eta_s (null when unknown).
nlohmann::json progress_json(const ProgressState& state);

/// How a run reports progress.
enum class ProgressMode {
  kLines,  ///< one line per generation on stderr (stderr is not a terminal)
  kLive,   ///< one line redrawn in place on stderr (a terminal)
  kJson,   ///< one JSON object per generation on stdout; log lines stay on stderr
  kNone,   ///< --quiet: no progress
};

/// kLive when stderr is a terminal, else kLines.
ProgressMode default_progress_mode();

/// The process's console: log lines and progress go through it so a live line never garbles a
/// log line (the live line is cleared before a log line is written and redrawn after it).
/// Single-threaded use (the coordinator's loop and the CLI around it).
class ConsoleSink {
 public:
  /// Writes to the file descriptors `err_fd` (log, human progress) and `out_fd` (JSON, the
  /// final path).
  explicit ConsoleSink(ProgressMode mode = ProgressMode::kLines, int err_fd = 2, int out_fd = 1);

  void set_mode(ProgressMode mode) { mode_ = mode; }
  ProgressMode mode() const { return mode_; }
  /// --quiet: routine lines (info()) are dropped; log() lines (warnings, errors, the farm's
  /// events) stay.
  void set_quiet(bool quiet) { quiet_ = quiet; }
  bool quiet() const { return quiet_; }

  /// A warning or error line ("\n" added): always written.
  void log(const std::string& line);
  /// A routine line (the run is done): dropped under --quiet.
  void info(const std::string& line);
  /// A generation ended: the line (kLines), a redraw (kLive) or the JSON object (kJson).
  void generation(const ProgressState& state);
  /// Live mode: whether a redraw is due (at most every 250 ms); cheap, call it before building
  /// a ProgressState for tick().
  bool tick_due() const;
  /// Live mode: redraws the line with the state of the moment.
  void tick(const ProgressState& state);
  /// The run ended: the live line gets its final newline (once).
  void finish();
  /// Writes `line` + "\n" to the output descriptor (the final result path, the done event).
  void output(const std::string& line);

 private:
  void write_err(const std::string& text);
  void draw(const ProgressState& state);

  ProgressMode mode_;
  int err_fd_, out_fd_;
  bool quiet_{false};
  std::string live_;  ///< what the live line shows now ("" when none is drawn)
  std::chrono::steady_clock::time_point last_draw_{};
};

/// The process-wide console the coordinator and the CLI write through.
ConsoleSink& console();

}  // namespace gripfarm
