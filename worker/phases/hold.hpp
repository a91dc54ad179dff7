#pragma once
// The hold (docs/model.md, "The descent", step 3): E held at the lowest position until the
// gripper is at rest, its static equilibrium. The robot holds it there, so the push and the
// strain limits apply as in the descent. The held state is what the checks and the thesis'
// formula read.

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/half_model.hpp"
#include "worker/phases/phase.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

/// The gripper at rest after the hold (world frame).
struct HeldState {
  HalfOutcome left, right;  ///< the left one the right one's mirror image under symmetry
  Vec2 drive_force_n{0, 0};  ///< the robot's force on the gripper at E (N)
  /// The object's pose relative to where it stood (solid model: it is free).
  double object_shift_mm{0}, object_tilt_deg{0};
};

struct HoldResult {
  /// kUnstable also for a final state outside the model's validity
  /// (GripperScene::valid_final_state).
  PhaseEnd end{PhaseEnd::kCompleted};
  double peak_push_n{0};  ///< the largest downward push of the robot (N)
  StrainReport strain;    ///< the largest joint strain (solid model)
  double wall_s{0};
  HeldState held;  ///< read when the hold completed
};

/// Holds `scene` at rest after the descent (GripperScene::settle); ticks `clock` and records
/// "hold" frames on `trace`, the last one at rest.
HoldResult run_hold(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace);

}  // namespace gripfarm
