#pragma once
// The lift, the pull-out's first phase (docs/model.md, "The pull-out", steps 1-3): the object
// released (friction on, its weight off), the joints quasi-static from here on, then E raised in
// cosine strokes, each held until at rest, until the object has left the table or the gripper
// no longer touches it, at most pullout.max_lift_mm.

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/phase.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

struct LiftResult {
  /// kOverstrained: solid model, a joint passed material.max_strain after a stroke.
  PhaseEnd end{PhaseEnd::kCompleted};
  double lift_mm{0};     ///< how far E rose (PulloutReport::lift_mm)
  bool lifted{false};    ///< the object left the table (PulloutReport::lifted)
  StrainReport strain;   ///< the largest joint strain (solid model)
  double wall_s{0};
};

/// Starts the pull-out on `scene`, at rest after the hold, and lifts. The pull-out's time runs
/// in a stage of `clock` of its own (SimClock::start_stage); "lift" frames go to `trace`.
LiftResult run_lift(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace);

}  // namespace gripfarm
