#include "worker/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "common/buildability.hpp"
#include "common/gripper_geometry.hpp"
#include "worker/half_model.hpp"

namespace gripfarm {

namespace {

/// How far the gripper can fall freely before a tip sample comes within `clearance` of the object.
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

void check_genes(const Genes& g) {
  const auto v = g.to_array();
  for (std::size_t i = 0; i < kGeneCount; ++i) {
    if (!std::isfinite(v[i]))
      throw std::invalid_argument("genes." + std::string(kGeneNames[i]) + ": must be finite");
    if (i < 6 && !(v[i] > 0)) {
      throw std::invalid_argument("genes." + std::string(kGeneNames[i]) + " = " +
                                  std::to_string(v[i]) + ": lengths and widths must be > 0 mm");
    }
  }
  if (std::abs(g.alpha_deg) > 90 || std::abs(g.beta_deg) > 180) {
    throw std::invalid_argument(
        "genes: alpha must lie in [-90, 90] deg and beta in [-180, 180] deg");
  }
}

}  // namespace

EvalResult simulate_gripper(const Scenario& s, const Genes& genes, const TraceSink& trace,
                            int trace_every) {
  if (!s.is_gripper())
    throw std::invalid_argument("simulate_gripper: scenario objective is not gripper");
  check_genes(genes);
  if (const auto failed = precheck(s, genes))
    return penalty_result(failed->reason, failed->penalty, s.lift_threshold);

  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  const ObjectShape object_m = ObjectShape::from_spec(s.object, kMetresPerMm);
  const bool symmetric = s.simulation.use_symmetry && object_mm.mirror_symmetric();
  const HalfLayout rest = right_half_layout(genes, s.elements, s.environment.pos_ground_mm);
  const double skipped_mm = free_descent_mm(rest, s, object_mm, !symmetric);
  const HalfLayout start =
      right_half_layout(genes, s.elements, s.environment.pos_ground_mm - skipped_mm);

  // The attachment moves the remaining distance in whole steps at (at most) the thesis speed.
  const double h = s.simulation.time_step_s;
  const double travel_m = (s.environment.descent_mm - skipped_mm) * kMetresPerMm;
  const long long descent_steps = std::max(
      1LL,
      static_cast<long long>(std::ceil(travel_m / (s.environment.speed_mm_s * kMetresPerMm) / h)));
  const double vy = -travel_m / (descent_steps * h);

  std::vector<std::unique_ptr<HalfModel>> halves;
  halves.push_back(std::make_unique<HalfModel>(s, start, +1.0, object_m, vy));
  if (!symmetric) halves.push_back(std::make_unique<HalfModel>(s, start, -1.0, object_m, vy));
  for (auto& half : halves) half->set_time_step(h);

  auto record = [&](double time_s) {
    TraceFrame frame;
    frame.time_s = time_s;
    const Vec2 e = halves.front()->root_position_mm();
    frame.elements.push_back({"middle", 0, e.x(), e.y(), 0.0, genes.l1_mm, genes.w1_mm});
    halves.front()->append_trace(frame, "right");
    if (halves.size() > 1) halves.back()->append_trace(frame, "left");
    trace(frame);
  };

  const double scene_limit_m = 10 * s.environment.pos_ground_mm * kMetresPerMm;
  const double t0 = skipped_mm / s.environment.speed_mm_s;
  double time_s = t0;
  long long steps = 0;
  auto unstable = [&] {
    for (auto& half : halves) {
      if (!half->sane(scene_limit_m)) return true;
    }
    return false;
  };
  auto unstable_result = [&] {
    EvalResult r = penalty_result(Reason::kUnstable, s.penalties.unstable, s.lift_threshold);
    r.simulated = true;
    r.steps = steps;
    r.sim_time_s = time_s - t0;
    return r;
  };
  if (trace) record(time_s);
  // 1. The descent, at the scenario's time step.
  for (long long k = 0; k < descent_steps; ++k) {
    for (auto& half : halves) half->step(vy);
    ++steps;
    time_s += h;
    if (k % 16 == 15 && unstable()) return unstable_result();
    if (trace && steps % trace_every == 0) record(time_s);
  }
  // 2. Held at the lowest position until at rest. The springs and contacts are implicit, so a
  //    larger step only speeds up the approach to the same static equilibrium.
  const double h_settle = h * s.simulation.settle_step_factor;
  for (auto& half : halves) half->set_time_step(h_settle);
  const double rest_speed = s.simulation.rest_speed_mm_s * kMetresPerMm;
  const long long max_settle_steps =
      static_cast<long long>(std::ceil(s.simulation.settle_s / h_settle));
  for (long long k = 0; k < max_settle_steps; ++k) {
    for (auto& half : halves) half->step(0.0);
    ++steps;
    time_s += h_settle;
    if (unstable()) return unstable_result();
    if (trace && steps % trace_every == 0) record(time_s);
    double speed = 0;
    for (auto& half : halves) speed = std::max(speed, half->max_speed());
    if (speed < rest_speed) break;
  }
  if (trace) record(time_s);
  for (auto& half : halves) {
    if (!half->valid_final_state()) return unstable_result();
  }

  const HalfOutcome right = halves.front()->outcome(s.object.mu, "right");
  const HalfOutcome left =
      symmetric ? mirror(right, "left") : halves.back()->outcome(s.object.mu, "left");

  EvalResult r;
  r.simulated = true;
  r.steps = steps;
  r.sim_time_s = time_s - t0;
  r.f_weight_n = s.object.mass_g * 1e-3 * s.environment.gravity_m_s2;
  for (const HalfOutcome* half : {&left, &right}) {
    for (const ContactReport& c : half->contacts) {
      r.contacts.push_back(c);
      r.f_support_n += c.support_n;
    }
  }
  const double middle_weight = s.material.density_kg_m3 * genes.l1_mm * genes.w1_mm *
                               s.material.thickness_mm * 1e-9 * s.environment.gravity_m_s2;
  const Vec2 drive = left.root_force_n + right.root_force_n + Vec2(0, middle_weight);
  r.drive_force_n = {drive.x(), drive.y()};
  r.ground_force_n = left.ground_force_n + right.ground_force_n;
  r.tip_left_mm = {left.tip_end_mm.x(), left.tip_end_mm.y()};
  r.tip_right_mm = {right.tip_end_mm.x(), right.tip_end_mm.y()};
  r.beam_end_left_mm = {left.beam_end_mm.x(), left.beam_end_mm.y()};
  r.beam_end_right_mm = {right.beam_end_mm.x(), right.beam_end_mm.y()};

  FinalShape shape{left.beam_end_mm,
                   right.beam_end_mm,
                   left.tip_end_mm,
                   right.tip_end_mm,
                   left.penetrates || right.penetrates,
                   r.f_support_n,
                   left.ground_force_n + right.ground_force_n};
  if (const auto failed = postcheck(s, object_mm, shape)) {
    r.penalised = true;
    r.reason = failed->reason;
    r.fitness = failed->penalty;
  } else {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.f_weight_n / r.f_support_n;
  }
  r.lift = r.fitness <= s.lift_threshold;
  return r;
}

}  // namespace gripfarm
