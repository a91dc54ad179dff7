#pragma once
// The descent (docs/model.md, "The descent"): the free fall skipped, then the attachment E moved
// down the remaining distance in whole steps of time_step_s. Solid model: friction on
// (contact.descent_friction), the free object on the table, the robot's push and the joints'
// strain limited.

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/phase.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

/// Where the descent starts and how it moves.
struct DescentPlan {
  double skipped_mm{0};  ///< the free fall skipped: nothing touches before it
  HalfLayout start;      ///< the right half's rest pose, `skipped_mm` lower
  long long steps{1};    ///< whole steps of time_step_s for the rest of the way
  double vy_m_s{0};      ///< E's velocity (negative: down), at most the thesis speed
  double start_time_s{0};  ///< when the gripper, falling at speed_mm_s, reaches `start`
};

/// The plan for `genes` over the object (`object_mm`); `both_sides`: the left half (the mirror
/// image) is checked too, for an object that is not mirror-symmetric.
DescentPlan plan_descent(const Scenario& s, const Genes& genes, const ObjectShape& object_mm,
                         bool both_sides);

struct DescentResult {
  PhaseEnd end{PhaseEnd::kCompleted};
  /// kPushLimit: how much of the descent was still to go (mm), which grades the penalty.
  double remaining_mm{0};
  /// Thesis model: the force-limited robot stopped where it was, before the end.
  bool stopped_at_push_limit{false};
  double peak_push_n{0};  ///< the largest downward push of the robot (N)
  StrainReport strain;    ///< the largest joint strain (solid model)
  double wall_s{0};
};

/// Steps the descent on `scene` (built in plan.start moving at plan.vy_m_s, its time step
/// time_step_s); ticks `clock` and records "descent" frames on `trace`.
DescentResult run_descent(GripperScene& scene, const Scenario& s, const DescentPlan& plan,
                          SimClock& clock, TraceRecorder& trace);

}  // namespace gripfarm
