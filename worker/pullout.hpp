#pragma once
// The pull-out test after the hold (docs/model.md, "The pull-out"): with friction on and the
// object free (weight off), the robot raises E until the object has left the table, then the
// object is pulled down out of the gripper at a constant speed, as a tensile tester would; the
// largest load it takes before it slips out (or a joint passes the strain limit) is the holding
// force F_hold.

#include <functional>

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"

namespace gripfarm {

struct PulloutOutcome {
  double f_hold_n{0};
  PulloutReport report;
  bool unstable{false};      ///< a body left the scene or turned non-finite
  bool overstrained{false};  ///< a joint passed material.max_strain in the lift
  long long steps{0};
  double sim_time_s{0};
  double lift_wall_s{0}, pull_wall_s{0};
};

/// Called after each step with the phase ("lift" | "pull") and the simulated time since the
/// pull-out began (s); may be empty.
using PulloutObserver = std::function<void(const char* phase, double time_s)>;

/// Runs the lift and the pull on `scene`, which must be at rest after the hold.
PulloutOutcome run_pullout(GripperScene& scene, const Scenario& s,
                           const PulloutObserver& observe = {});

}  // namespace gripfarm
