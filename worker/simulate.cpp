#include "worker/simulate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string_view>

#include "common/buildability.hpp"
#include "common/gripper_geometry.hpp"
#include "common/lift_verdict.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/half_model.hpp"
#include "worker/pullout.hpp"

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

/// Tracks the largest joint strain of a run and where it happened.
struct StrainTracker {
  StrainReport report;
  /// Reads the scene's largest strain now; a strain above `counted_up_to` is not recorded (the
  /// pull's steps past the strain limit do not count, pullout.cpp).
  void observe(const GripperScene& scene, const MaterialSpec& m, const char* phase, double t,
               double counted_up_to = std::numeric_limits<double>::infinity()) {
    const auto [strain, side] = scene.max_joint_strain(m);
    if (strain.strain <= report.max_strain || strain.strain > counted_up_to) return;
    report = StrainReport{strain.strain, strain.strain * m.youngs_modulus_pa, phase, side,
                          strain.joint, t};
  }
  /// The grade of a strain beyond `limit`.
  double grade(double limit) const { return violation_grade(report.max_strain - limit, limit); }
};

}  // namespace

EvalResult simulate_gripper(const Scenario& s, const Genes& genes, const TraceSink& trace,
                            int trace_every) {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  if (!s.is_gripper())
    throw std::invalid_argument("simulate_gripper: scenario objective is not gripper");
  check_gene_ranges(genes, "genes");  // direct callers (tests, benches) too, not only evaluate()
  if (const auto failed = precheck(s, genes)) {
    if (graded_reason(failed->reason))
      return graded_penalty_result(failed->reason, failed->penalty, failed->grade);
    return penalty_result(failed->reason, failed->penalty);
  }

  const bool solid = s.contact.model == ContactModel::kSolid;
  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  const ObjectShape object_m = ObjectShape::from_spec(s.object, kMetresPerMm);
  const bool symmetric = s.simulation.use_symmetry && object_mm.mirror_symmetric();
  const HalfLayout rest = right_half_layout(genes, s.elements, s.environment.pos_ground_mm);
  const double skipped_mm = solid ? free_fall_mm(rest, s, object_mm, !symmetric)
                                  : free_descent_mm(rest, s, object_mm, !symmetric);
  const HalfLayout start =
      right_half_layout(genes, s.elements, s.environment.pos_ground_mm - skipped_mm);

  // The attachment moves the remaining distance in whole steps at (at most) the thesis speed.
  const double h = s.simulation.time_step_s;
  const double travel_m = (s.environment.descent_mm - skipped_mm) * kMetresPerMm;
  const long long descent_steps = std::max(
      1LL,
      static_cast<long long>(std::ceil(travel_m / (s.environment.speed_mm_s * kMetresPerMm) / h)));
  const double vy = -travel_m / (descent_steps * h);

  const double middle_weight = s.material.density_kg_m3 * genes.l1_mm * genes.w1_mm *
                               s.material.thickness_mm * 1e-9 * s.environment.gravity_m_s2;
  const double object_mass_kg = s.object.mass_g * 1e-3;
  GripperScene scene(s, start, symmetric, object_m, vy, middle_weight, object_mass_kg);
  const long long warnings_before = ode_solver_warnings();
  scene.set_time_step(h);

  const double t0 = skipped_mm / s.environment.speed_mm_s;
  double time_s = t0;
  long long steps = 0;
  double last_recorded = -1;  // a phase's closing frame must not repeat its last step's
  auto record = [&](const char* phase) {
    if (!trace || time_s == last_recorded) return;
    last_recorded = time_s;
    trace(scene.frame(time_s, phase, genes.l1_mm, genes.w1_mm));
  };
  StrainTracker strain;
  double peak_push = 0;
  // A result that ended in the simulation, with what it measured so far.
  auto ended = [&](EvalResult r) {
    r.simulated = true;
    r.steps = steps;
    r.solver_warnings = ode_solver_warnings() - warnings_before;
    r.sim_time_s = time_s - t0;
    r.peak_push_n = peak_push;
    r.strain = strain.report;
    r.f_weight_n = object_mass_kg * s.environment.gravity_m_s2;
    return r;
  };
  auto unstable_result = [&] {
    return ended(penalty_result(Reason::kUnstable, s.penalties.unstable));
  };
  // The drive's push (N, positive down) must stay within the robot's force limit; the grade
  // ranks designs by how much of the descent was still to go.
  const double descent_total_mm = s.environment.descent_mm;
  auto push_limit_result = [&](double remaining_mm) {
    return ended(graded_penalty_result(Reason::kPushLimit, s.penalties.push_limit,
                                       violation_grade(remaining_mm, descent_total_mm)));
  };
  auto overstrained_result = [&] {
    return ended(graded_penalty_result(Reason::kOverstrained, s.penalties.overstrained,
                                       strain.grade(s.material.max_strain)));
  };
  PhaseTimes wall;
  record("descent");
  // 1. The descent, at the scenario's time step. Solid model: friction on (descent_friction),
  //    the free object on the table, the robot's push and the joints' strain limited.
  const double mu_enclosure = solid && s.contact.descent_friction ? s.object.mu : 0.0;
  auto phase_start = Clock::now();
  for (long long k = 0; k < descent_steps; ++k) {
    scene.step(vy, mu_enclosure, true);
    ++steps;
    time_s += h;
    if (k % 16 == 15 && !scene.sane()) return unstable_result();
    if (steps % trace_every == 0) record("descent");
    const double push = -scene.drive_force().y();
    peak_push = std::max(peak_push, push);
    if (push > s.environment.max_push_n) {
      const double remaining_mm = -vy * (descent_steps - k - 1) * h / kMetresPerMm;
      if (solid) {
        wall.descent_s = since(phase_start);
        EvalResult r = push_limit_result(remaining_mm);
        r.phase_wall = wall;
        return r;
      }
      break;  // thesis model: the force-limited robot stops where it is
    }
    if (solid) {
      strain.observe(scene, s.material, "descent", time_s);
      if (strain.report.max_strain > s.material.max_strain) return overstrained_result();
    }
  }
  wall.descent_s = since(phase_start);
  // 2. Held at the lowest position until at rest (the static equilibrium; docs/model.md). The
  //    robot holds it there, so the push and the strain limits apply as in the descent.
  phase_start = Clock::now();
  bool pushed_too_hard = false, too_strained = false;
  if (!scene.settle(s.simulation, h, mu_enclosure, steps, time_s, [&] {
        if (steps % trace_every == 0) record("hold");
        const double push = -scene.drive_force().y();
        peak_push = std::max(peak_push, push);
        if (solid && push > s.environment.max_push_n) pushed_too_hard = true;
        if (solid) {
          strain.observe(scene, s.material, "hold", time_s);
          if (strain.report.max_strain > s.material.max_strain) too_strained = true;
        }
      }))
    return unstable_result();
  record("hold");
  wall.hold_s = since(phase_start);
  if (pushed_too_hard) return push_limit_result(0.0);
  if (too_strained) return overstrained_result();
  if (!scene.valid_final_state()) return unstable_result();

  const HalfOutcome right = scene.right().outcome(s.object.mu, "right");
  const HalfOutcome left =
      symmetric ? mirror(right, "left") : scene.left().outcome(s.object.mu, "left");

  EvalResult r;
  r.simulated = true;
  r.f_weight_n = object_mass_kg * s.environment.gravity_m_s2;
  for (const HalfOutcome* half : {&left, &right}) {
    for (const ContactReport& c : half->contacts) {
      r.contacts.push_back(c);
      r.f_support_n += c.support_n;
    }
  }
  const Vec2 drive = scene.drive_force();
  r.drive_force_n = {drive.x(), drive.y()};
  r.peak_push_n = peak_push;
  r.ground_force_n = left.ground_force_n + right.ground_force_n;
  r.tip_left_mm = {left.tip_end_mm.x(), left.tip_end_mm.y()};
  r.tip_right_mm = {right.tip_end_mm.x(), right.tip_end_mm.y()};
  r.beam_end_left_mm = {left.beam_end_mm.x(), left.beam_end_mm.y()};
  r.beam_end_right_mm = {right.beam_end_mm.x(), right.beam_end_mm.y()};
  r.object_shift_mm = std::abs(scene.object().displacement().x()) / kMetresPerMm;
  r.object_tilt_deg = std::abs(scene.object().angle()) * 180 / std::numbers::pi;

  auto finish = [&] {
    r.steps = steps;
    r.solver_warnings = ode_solver_warnings() - warnings_before;
    r.sim_time_s = time_s - t0;
    r.phase_wall = wall;
    r.strain = strain.report;
    r.lift = lifts(s, r);
    return r;
  };
  // The free object pushed aside or tipped over: the gripper did not enclose it (solid model).
  const PenaltySpec& pen = s.penalties;
  const double pushed = std::max(r.object_shift_mm / std::max(pen.object_shift_mm, 1e-9),
                                 r.object_tilt_deg / std::max(pen.object_tilt_deg, 1e-9));
  if (solid && pushed > 1) {
    r.penalised = true;
    r.reason = Reason::kObjectPushed;
    r.grade = violation_grade(pushed - 1, 1);
    r.fitness = r.thesis_fitness = pen.object_pushed + r.grade;
    return finish();
  }

  FinalShape shape{left.beam_end_mm,
                   right.beam_end_mm,
                   left.tip_end_mm,
                   right.tip_end_mm,
                   left.penetrates || right.penetrates,
                   r.f_support_n,
                   left.ground_force_n + right.ground_force_n};
  if (const auto failed = postcheck(s, object_mm, shape)) {
    // A design that fails a check is scored by it whatever the fitness kind; no pull-out.
    r.penalised = true;
    r.reason = failed->reason;
    r.fitness = r.thesis_fitness = failed->penalty;
    return finish();
  }
  r.thesis_fitness = r.f_weight_n / r.f_support_n;  // F_support > 0: no_contact otherwise

  // 3. The pull-out: how much load the gripper really holds.
  const double pull_t0 = time_s;
  long long pull_step = 0;
  std::string traced_phase;
  const PulloutOutcome pull = run_pullout(scene, s, [&](const char* phase, double since_pull) {
    time_s = pull_t0 + since_pull;
    // Every phase's first step is traced, so a coarse --trace-every still shows each phase.
    if (++pull_step % trace_every == 0 || traced_phase != phase) record(phase);
    traced_phase = phase;
    // The pull's strain limit bounds F_hold (pullout.cpp); a step past it is not counted.
    if (solid) {
      const bool pulling = std::string_view(phase) == "pull";
      strain.observe(scene, s.material, phase, time_s,
                     pulling ? s.material.max_strain : std::numeric_limits<double>::infinity());
    }
  });
  steps += pull.steps;
  time_s = pull_t0 + pull.sim_time_s;
  wall.lift_s = pull.lift_wall_s;
  wall.pull_s = pull.pull_wall_s;
  record("pull");
  if (pull.unstable) return unstable_result();
  r.pullout = pull.report;
  if (pull.overstrained) {
    r.penalised = true;
    r.reason = Reason::kOverstrained;
    r.grade = strain.grade(s.material.max_strain);
    r.fitness = pen.overstrained + r.grade;
    return finish();
  }
  r.f_hold_n = pull.f_hold_n;
  r.safety_factor = r.f_weight_n > 0 ? r.f_hold_n / r.f_weight_n : 0.0;
  r.holds_2d = r.f_hold_n >= r.f_weight_n;

  if (s.fitness_kind == FitnessKind::kThesis) {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.thesis_fitness;
  } else if (r.f_hold_n * s.penalties.no_grip <= r.f_weight_n) {
    // Holds nothing (or less than 1/no_grip of the weight): penalised, and graded by how low
    // the tips reached around the object so that the optimiser still sees a slope.
    // y / (y + top) rises with the tip's height everywhere, so tips above the object still see
    // a slope down towards it.
    const double lowest_tip = std::max(0.0, std::min(left.tip_end_mm.y(), right.tip_end_mm.y()));
    r.pullout.grade = lowest_tip / (lowest_tip + object_mm.top_y());
    r.grade = r.pullout.grade;
    r.penalised = true;
    r.reason = Reason::kNoGrip;
    r.fitness = s.penalties.no_grip + r.pullout.grade;
  } else {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.f_weight_n / r.f_hold_n;
  }
  return finish();
}

}  // namespace gripfarm
