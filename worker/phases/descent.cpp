#include "worker/phases/descent.hpp"

#include <algorithm>
#include <cmath>

#include "common/buildability.hpp"
#include "worker/half_model.hpp"
#include "worker/phases/strain_tracker.hpp"

namespace gripfarm {

namespace {

/// Thesis model: how far the gripper can fall freely before a tip sample comes within
/// `clearance` of the object.
double free_descent_mm(const HalfLayout& layout, const Scenario& s, const ObjectShape& object_mm,
                       bool both_sides) {
  const auto& tip = layout.elements;
  const double radius = tip.back().width_mm / 2;
  const double tip_length = (tip.size() - layout.tip_begin) * tip.back().length_mm();
  const Vec2 root = tip[layout.tip_begin].start;
  const Vec2 dir = (tip.back().end - root).normalized();
  double clearance = s.environment.descent_mm;
  // Rest pose: the tip is straight, so its samples lie on the segment root -> end.
  const int points = std::max(s.contact.points_per_tip, 1);
  for (int j = 0; j <= points; ++j) {
    const Vec2 p = root + dir * tip_length * (static_cast<double>(j) / points);
    clearance = std::min(clearance, object_mm.vertical_clearance(p, radius, clearance));
    if (both_sides)
      clearance = std::min(clearance, object_mm.vertical_clearance(mirrored(p), radius, clearance));
  }
  return std::max(0.0, clearance - s.simulation.approach_clearance_mm);
}

HalfLayout lowered(HalfLayout layout, double dy_mm) {
  const Vec2 d(0, -dy_mm);
  layout.middle.start += d;
  layout.middle.end += d;
  for (ElementLayout& e : layout.elements) {
    e.start += d;
    e.end += d;
  }
  return layout;
}

/// Solid model: how far the whole gripper (every element a capsule) can fall before it comes
/// within `clearance` of the object or the table. Sphere tracing: the pose's clearance changes
/// by at most the distance moved, so stepping by it never passes through anything.
double free_fall_mm(const HalfLayout& rest, const Scenario& s, const ObjectShape& object_mm,
                    bool both_sides) {
  const double limit = s.environment.descent_mm;
  const double tolerance = 1e-6 * std::max(object_mm.top_y(), object_mm.half_width());
  double travelled = 0;
  while (travelled < limit) {
    const double gap = pose_clearance_mm(lowered(rest, travelled), object_mm, both_sides);
    if (gap <= tolerance) break;
    travelled += gap;
  }
  return std::max(0.0, std::min(travelled, limit) - s.simulation.approach_clearance_mm);
}

}  // namespace

DescentPlan plan_descent(const Scenario& s, const Genes& genes, const ObjectShape& object_mm,
                         bool both_sides) {
  const bool solid = s.contact.model == ContactModel::kSolid;
  const HalfLayout rest = right_half_layout(genes, s.elements, s.environment.pos_ground_mm);
  DescentPlan plan;
  plan.skipped_mm = solid ? free_fall_mm(rest, s, object_mm, both_sides)
                          : free_descent_mm(rest, s, object_mm, both_sides);
  plan.start =
      right_half_layout(genes, s.elements, s.environment.pos_ground_mm - plan.skipped_mm);
  // The attachment moves the remaining distance in whole steps at (at most) the thesis speed.
  const double h = s.simulation.time_step_s;
  const double travel_m = (s.environment.descent_mm - plan.skipped_mm) * kMetresPerMm;
  plan.steps = std::max(
      1LL,
      static_cast<long long>(std::ceil(travel_m / (s.environment.speed_mm_s * kMetresPerMm) / h)));
  plan.vy_m_s = -travel_m / (plan.steps * h);
  plan.start_time_s = plan.skipped_mm / s.environment.speed_mm_s;
  return plan;
}

DescentResult run_descent(GripperScene& scene, const Scenario& s, const DescentPlan& plan,
                          SimClock& clock, TraceRecorder& trace) {
  const bool solid = s.contact.model == ContactModel::kSolid;
  const double h = s.simulation.time_step_s;
  const double mu = enclosure_mu(s);
  DescentResult out;
  StrainTracker strain;
  const auto started = WallClock::now();
  for (long long k = 0; k < plan.steps; ++k) {
    scene.step(plan.vy_m_s, mu, true);
    clock.tick(h);
    if (k % 16 == 15 && !scene.sane()) {
      out.end = PhaseEnd::kUnstable;
      break;
    }
    trace.after_step(scene, clock, "descent");
    const double push = -scene.drive_force().y();
    out.peak_push_n = std::max(out.peak_push_n, push);
    if (push > s.environment.max_push_n) {
      if (solid) {
        out.end = PhaseEnd::kPushLimit;
        out.remaining_mm = -plan.vy_m_s * (plan.steps - k - 1) * h / kMetresPerMm;
      } else {
        out.stopped_at_push_limit = true;  // thesis model: the force-limited robot stops here
      }
      break;
    }
    if (solid) {
      strain.observe(scene, s.material, "descent", clock.time_s());
      if (strain.report.max_strain > s.material.max_strain) {
        out.end = PhaseEnd::kOverstrained;
        break;
      }
    }
  }
  out.strain = strain.report;
  out.wall_s = wall_seconds_since(started);
  return out;
}

}  // namespace gripfarm
