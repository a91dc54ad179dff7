#pragma once
// The pull, the pull-out's second phase (docs/model.md, "The pull-out", steps 4-5): in the air
// (no table), the object pulled straight down at pullout.pull_speed_mm_s, as a tensile tester
// would; F_hold is the peak of the upward load the gripper exerts on it while no joint passes
// the strain limit.

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/phase.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

struct PullResult {
  /// kUnstable or kCompleted: a joint past the strain limit ends the pull (report.end
  /// "overstrained") with the load held up to there.
  PhaseEnd end{PhaseEnd::kCompleted};
  double f_hold_n{0};  ///< the peak load (N)
  /// The pull's part of the report (end, travel, the peak, slip); the lift's fields untouched.
  PulloutReport report;
  StrainReport strain;  ///< the largest joint strain within the limit (solid model)
  double wall_s{0};
};

/// Pulls the object out of the gripper on `scene` after run_lift; ticks `clock` and records
/// "pull" frames on `trace`.
PullResult run_pull(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace);

}  // namespace gripfarm
