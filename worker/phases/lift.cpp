#include "worker/phases/lift.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "worker/half_model.hpp"
#include "worker/phases/pullout_step.hpp"

namespace gripfarm {

namespace {

/// The pull-out's set-up: from here on quasi-static, the object released.
void start_pullout(GripperScene& scene, const Scenario& s) {
  const PulloutSpec& po = s.pullout;
  const double h = s.simulation.time_step_s;
  const bool solid = s.contact.model == ContactModel::kSolid;
  // Quasi-static from here on: the joints keep their springs, but their damping (a numerical
  // device of the descent) would add b·ω to every load the gripper takes and make it creep for
  // seconds (docs/model.md). The released object's own motion is damped until the pull instead.
  // Without damping the springs reach each equilibrium within a step or two, so the lift is
  // stepped like the hold, at time_step_s × settle_step_factor.
  const double h_lift = h * s.simulation.settle_step_factor;
  scene.set_joint_damping(po.joint_damping);
  scene.set_time_step(h_lift);
  scene.release_object(s.object.mass_g * 1e-3);
  // Thesis model: loaded tips pull the beams towards the object, so from now on they touch it.
  if (!solid) scene.enable_beam_contacts();
  // The object moves up to a speed times the step per step relative to the tips; contacts are
  // made three times that far ahead so that none is missed between steps.
  const double reach = std::max(po.speed_mm_s * h_lift, po.pull_speed_mm_s * h) * kMetresPerMm;
  scene.set_speculative_margin(3 * reach + s.contact.margin_mm * kMetresPerMm);
}

}  // namespace

LiftResult run_lift(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace) {
  const PulloutSpec& po = s.pullout;
  const double h = s.simulation.time_step_s;
  const double h_lift = h * s.simulation.settle_step_factor;
  const bool solid = s.contact.model == ContactModel::kSolid;
  start_pullout(scene, s);
  clock.start_stage();
  const double margin_m = s.contact.margin_mm * kMetresPerMm;
  PulloutWatch watch(s, trace, "lift");
  LiftResult out;
  auto ended = [&](PhaseEnd end) {
    out.end = end;
    out.strain = watch.strain();
    return out;
  };

  // E rises in strokes of lift_mm, each with a cosine velocity profile peaking at speed_mm_s,
  // from rest to rest, and held until at rest, so the object (standing on the table) is not
  // jerked: it comes along only if the gripper holds it. A soft gripper that pressed the object
  // into the table must first unload it, so the strokes go on until the object has left the
  // table, while the gripper still touches it, at most max_lift_mm.
  const auto started = WallClock::now();
  const double peak_speed = po.speed_mm_s * kMetresPerMm;
  const double max_lift_m = po.max_lift_mm * kMetresPerMm;
  double lifted_m = 0;
  bool overstrained = false;
  while (lifted_m < max_lift_m * (1 - 1e-12)) {
    const double stroke_m = std::min(po.lift_mm * kMetresPerMm, max_lift_m - lifted_m);
    const long long stroke_steps =
        std::max(2LL, static_cast<long long>(std::ceil(2 * stroke_m / peak_speed / h_lift)));
    for (long long k = 0; k < stroke_steps; ++k) {
      // The mean of (1 - cos)/2 over the step, scaled so that the steps add up to the stroke.
      const double phase = 2 * std::numbers::pi * (k + 0.5) / stroke_steps;
      const double vy = (1 - std::cos(phase)) * stroke_m / (stroke_steps * h_lift);
      if (!pullout_step(scene, s, vy, true, h_lift, clock, watch)) return ended(PhaseEnd::kUnstable);
    }
    if (!scene.settle(s.simulation, h, s.object.mu, clock,
                      [&] { watch.after_step(scene, clock); }))
      return ended(PhaseEnd::kUnstable);
    lifted_m += stroke_m;
    // The strain limit belongs to the solid model (the thesis model reproduces the thesis).
    if (solid && scene.max_joint_strain(s.material).first.strain > s.material.max_strain) {
      overstrained = true;
      break;
    }
    if (scene.object().lowest_y() > margin_m) break;  // off the table: in the gripper's hold
    if (!scene.touches_object()) break;                // left behind: it will not come along
  }
  out.lift_mm = lifted_m / kMetresPerMm;
  out.lifted = scene.object().lowest_y() > margin_m;
  out.wall_s = wall_seconds_since(started);
  return ended(overstrained ? PhaseEnd::kOverstrained : PhaseEnd::kCompleted);
}

}  // namespace gripfarm
