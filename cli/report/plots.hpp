#pragma once
// The report's plots, each one <svg> element with an id (docs/report.md): fitness history,
// gene spread, wall-time histogram, worker timeline; and the penalty-reason table.

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "cli/report/run_data.hpp"

namespace gripfarm::report {

/// Best and mean fitness per generation (like MATLAB's gaplotbestf), log scale when the values
/// span more than two decades; `threshold` (the fitness at or below which a design lifts) drawn when > 0.
std::string fitness_history_svg(const std::vector<HistoryRow>& history, double threshold);
/// Per gene, the designs simulated in each generation: min-max band and median, normalised to
/// the gene's bounds (0 = lower, 1 = upper).
std::string gene_spread_svg(const RunData& run);
/// Histogram of the wall times of the simulated evaluations.
std::string wall_time_histogram_svg(const RunData& run);
/// One row per worker: its evaluations by outcome, at their time stamps when the journal has
/// them ("t"), otherwise laid end to end in journal order (busy time).
std::string worker_timeline_svg(const RunData& run);
/// Histogram of the held-out check's safety factors (held-out.json, `gripfarm robustness
/// --variants`): a bar for the variants that hold nothing, the others binned, the lift line at
/// `lift_safety`.
std::string held_out_svg(const nlohmann::json& held_out, double lift_safety);
/// held-out.json's sensitivity per source (Spearman's rho), the strongest first.
std::string sensitivity_table_html(const nlohmann::json& held_out);
/// Final results by outcome and reason, with counts.
std::string reasons_table_html(const RunData& run);

}  // namespace gripfarm::report
