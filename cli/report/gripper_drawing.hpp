#pragma once
// The gripper drawn to scale over the object (SVG): as built (from the genes) and as simulated
// (trace frames), with the contacts and their force arrows. Used by `gripfarm report` and
// `gripfarm eval --svg`. Coordinates: docs/report.md ("The drawing").

#include <string>
#include <vector>

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm::report {

/// One design simulated with the trace on.
struct SimulatedDesign {
  EvalResult result;
  std::vector<TraceFrame> frames;
};

/// Simulates `genes` in this process, keeping every `trace_every`-th step's frame (each phase's
/// closing frame is always kept).
SimulatedDesign simulate_design(const Scenario& scenario, const Genes& genes, int trace_every = 20);

/// The states the figure shows, picked from the frames: each may be null (a design that never
/// reached the pull-out has no lift or pull frames).
struct KeyFrames {
  const TraceFrame* start{nullptr};   ///< first frame
  const TraceFrame* held{nullptr};    ///< last "hold" frame: the state the contacts are from
  const TraceFrame* lifted{nullptr};  ///< last "lift" frame
  const TraceFrame* peak{nullptr};    ///< "pull" frame with the largest load
  const TraceFrame* last{nullptr};    ///< the trace's last frame
};
KeyFrames key_frames(const std::vector<TraceFrame>& frames);

/// The whole figure as one <svg> element (id `svg_id`): the design as built at the start height
/// and as held with contacts and force arrows (two large panels, one scale), then the simulated
/// states as small multiples.
std::string design_figure_svg(const Scenario& scenario, const Genes& genes,
                              const SimulatedDesign& design, const std::string& svg_id);

}  // namespace gripfarm::report
