#pragma once
// One step of the pull-out (docs/model.md, "The pull-out"), shared by its two phases, the lift
// and the pull: the scene and the clock step, and what is watched after each step.

#include <limits>

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/strain_tracker.hpp"
#include "worker/phases/trace_recorder.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

/// What one phase of the pull-out watches after each of its steps, settling steps too: the
/// trace (each phase's first step included) and, in the solid model, the largest strain.
class PulloutWatch {
 public:
  /// A strain above `counted_up_to` is not recorded (the pull's steps past the limit).
  PulloutWatch(const Scenario& s, TraceRecorder& trace, const char* phase,
               double counted_up_to = std::numeric_limits<double>::infinity())
      : s_(s), trace_(trace), phase_(phase), counted_up_to_(counted_up_to) {}

  void after_step(const GripperScene& scene, const SimClock& clock);
  /// The largest strain recorded so far.
  const StrainReport& strain() const { return strain_.report; }

 private:
  const Scenario& s_;
  TraceRecorder& trace_;
  const char* phase_;
  double counted_up_to_;
  StrainTracker strain_;
};

/// One step of `dt` (s) with E moving at `root_vy` (m/s), friction object.mu, the table present
/// or not; then, while the scene is sane, the watch. False once a body left the scene or turned
/// non-finite.
bool pullout_step(GripperScene& scene, const Scenario& s, double root_vy, bool table, double dt,
                  SimClock& clock, PulloutWatch& watch);

}  // namespace gripfarm
