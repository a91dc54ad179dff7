#include "worker/phases/hold.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "worker/phases/strain_tracker.hpp"

namespace gripfarm {

namespace {

HeldState read_held_state(const GripperScene& scene, const Scenario& s) {
  HeldState held;
  held.right = scene.right().outcome(s.object.mu, "right");
  held.left = scene.symmetric() ? mirror(held.right, "left") : scene.left().outcome(s.object.mu, "left");
  held.drive_force_n = scene.drive_force();
  held.object_shift_mm = std::abs(scene.object().displacement().x()) / kMetresPerMm;
  held.object_tilt_deg = std::abs(scene.object().angle()) * 180 / std::numbers::pi;
  return held;
}

}  // namespace

HoldResult run_hold(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace) {
  const bool solid = s.contact.model == ContactModel::kSolid;
  HoldResult out;
  StrainTracker strain;
  const auto started = WallClock::now();
  bool pushed_too_hard = false, too_strained = false;
  const bool sane =
      scene.settle(s.simulation, s.simulation.time_step_s, enclosure_mu(s), clock, [&] {
        trace.after_step(scene, clock, "hold");
        const double push = -scene.drive_force().y();
        out.peak_push_n = std::max(out.peak_push_n, push);
        if (solid && push > s.environment.max_push_n) pushed_too_hard = true;
        if (solid) {
          strain.observe(scene, s.material, "hold", clock.time_s());
          if (strain.report.max_strain > s.material.max_strain) too_strained = true;
        }
      });
  out.strain = strain.report;
  if (!sane) {
    out.end = PhaseEnd::kUnstable;
    return out;
  }
  trace.record(scene, clock, "hold");
  out.wall_s = wall_seconds_since(started);
  if (pushed_too_hard) {
    out.end = PhaseEnd::kPushLimit;
  } else if (too_strained) {
    out.end = PhaseEnd::kOverstrained;
  } else if (!scene.valid_final_state()) {
    out.end = PhaseEnd::kUnstable;
  } else {
    out.held = read_held_state(scene, s);
  }
  return out;
}

}  // namespace gripfarm
