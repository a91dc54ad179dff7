#include "worker/phases/pullout_step.hpp"

namespace gripfarm {

void PulloutWatch::after_step(const GripperScene& scene, const SimClock& clock) {
  trace_.after_pullout_step(scene, clock, phase_);
  // The strain limit belongs to the solid model (the thesis model reproduces the thesis).
  if (s_.contact.model == ContactModel::kSolid)
    strain_.observe(scene, s_.material, phase_, clock.time_s(), counted_up_to_);
}

bool pullout_step(GripperScene& scene, const Scenario& s, double root_vy, bool table, double dt,
                  SimClock& clock, PulloutWatch& watch) {
  scene.step(root_vy, s.object.mu, table);
  clock.tick(dt);
  if (!scene.sane()) return false;
  watch.after_step(scene, clock);
  return true;
}

}  // namespace gripfarm
