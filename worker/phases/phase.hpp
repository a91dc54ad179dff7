#pragma once
// What the simulation's phases (descent, hold, lift, pull) share: how a phase ended, the
// friction of the enclosure, and their wall time.

#include <chrono>

#include "common/scenario.hpp"

namespace gripfarm {

/// How a phase ended; anything but kCompleted ends the run with that penalty (docs/model.md,
/// "Buildability checks and penalties", the "sim" rows).
enum class PhaseEnd {
  kCompleted,
  kUnstable,      ///< a body left the scene or turned non-finite, or the held state is invalid
  kPushLimit,     ///< solid model: the robot pushed harder than environment.max_push_n
  kOverstrained,  ///< solid model: a joint bent beyond material.max_strain
};

/// Friction between the gripper and the object while the gripper is placed (descent and hold):
/// the object's mu in the solid model with contact.descent_friction, otherwise none.
inline double enclosure_mu(const Scenario& s) {
  const bool solid = s.contact.model == ContactModel::kSolid;
  return solid && s.contact.descent_friction ? s.object.mu : 0.0;
}

/// The wall clock that times the phases (EvalResult::phase_wall; not part of the physics).
using WallClock = std::chrono::steady_clock;
/// Wall time since `t0`, s.
inline double wall_seconds_since(WallClock::time_point t0) {
  return std::chrono::duration<double>(WallClock::now() - t0).count();
}

}  // namespace gripfarm
