#include "worker/fitness.hpp"

#include <algorithm>

#include "common/buildability.hpp"
#include "worker/phases/strain_tracker.hpp"

namespace gripfarm {

double object_weight_n(const Scenario& s) {
  const double object_mass_kg = s.object.mass_g * 1e-3;
  return object_mass_kg * s.environment.gravity_m_s2;
}

EvalResult stopped_result(const Scenario& s, PhaseEnd end, double remaining_mm,
                          const StrainReport& strain) {
  const PenaltySpec& pen = s.penalties;
  switch (end) {
    case PhaseEnd::kPushLimit:
      // The drive's push must stay within the robot's force limit; the grade ranks designs by
      // how much of the descent was still to go.
      return graded_penalty_result(Reason::kPushLimit, pen.push_limit,
                                   violation_grade(remaining_mm, s.environment.descent_mm));
    case PhaseEnd::kOverstrained:
      return graded_penalty_result(Reason::kOverstrained, pen.overstrained,
                                   strain_grade(strain, s.material.max_strain));
    case PhaseEnd::kUnstable:
    case PhaseEnd::kCompleted:
      break;
  }
  return penalty_result(Reason::kUnstable, pen.unstable);
}

EvalResult held_result(const Scenario& s, const HeldState& held, double peak_push_n) {
  const HalfOutcome& left = held.left;
  const HalfOutcome& right = held.right;
  EvalResult r;
  r.simulated = true;
  r.f_weight_n = object_weight_n(s);
  for (const HalfOutcome* half : {&left, &right}) {
    for (const ContactReport& c : half->contacts) {
      r.contacts.push_back(c);
      r.f_support_n += c.support_n;
    }
  }
  r.drive_force_n = {held.drive_force_n.x(), held.drive_force_n.y()};
  r.peak_push_n = peak_push_n;
  r.ground_force_n = left.ground_force_n + right.ground_force_n;
  r.tip_left_mm = {left.tip_end_mm.x(), left.tip_end_mm.y()};
  r.tip_right_mm = {right.tip_end_mm.x(), right.tip_end_mm.y()};
  r.beam_end_left_mm = {left.beam_end_mm.x(), left.beam_end_mm.y()};
  r.beam_end_right_mm = {right.beam_end_mm.x(), right.beam_end_mm.y()};
  r.object_shift_mm = held.object_shift_mm;
  r.object_tilt_deg = held.object_tilt_deg;
  return r;
}

bool fails_post_checks(EvalResult& r, const Scenario& s, const ObjectShape& object_mm,
                       const HeldState& held) {
  const HalfOutcome& left = held.left;
  const HalfOutcome& right = held.right;
  // The free object pushed aside or tipped over: the gripper did not enclose it (solid model).
  const bool solid = s.contact.model == ContactModel::kSolid;
  const PenaltySpec& pen = s.penalties;
  const double pushed = std::max(r.object_shift_mm / std::max(pen.object_shift_mm, 1e-9),
                                 r.object_tilt_deg / std::max(pen.object_tilt_deg, 1e-9));
  if (solid && pushed > 1) {
    r.penalised = true;
    r.reason = Reason::kObjectPushed;
    r.grade = violation_grade(pushed - 1, 1);
    r.fitness = r.thesis_fitness = pen.object_pushed + r.grade;
    return true;
  }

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
    r.fitness = r.thesis_fitness = failed->penalty;
    return true;
  }
  return false;
}

double thesis_fitness(const EvalResult& r) { return r.f_weight_n / r.f_support_n; }

void penalise_overstrained_lift(EvalResult& r, const Scenario& s, const StrainReport& strain) {
  r.penalised = true;
  r.reason = Reason::kOverstrained;
  r.grade = strain_grade(strain, s.material.max_strain);
  r.fitness = s.penalties.overstrained + r.grade;
}

void score_pulled(EvalResult& r, const Scenario& s, double f_hold_n, const ObjectShape& object_mm,
                  const HeldState& held) {
  r.f_hold_n = f_hold_n;
  r.safety_factor = r.f_weight_n > 0 ? r.f_hold_n / r.f_weight_n : 0.0;
  r.holds_2d = r.f_hold_n >= r.f_weight_n;

  if (s.fitness_kind == FitnessKind::kThesis) {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.thesis_fitness;
  } else if (r.f_hold_n * s.penalties.no_grip <= r.f_weight_n) {
    // Holds nothing (or less than 1/no_grip of the weight): penalised, and graded by how low
    // the tips reached around the object so that the optimiser still sees a slope.
    r.pullout.grade = no_grip_grade(held, object_mm);
    r.grade = r.pullout.grade;
    r.penalised = true;
    r.reason = Reason::kNoGrip;
    r.fitness = s.penalties.no_grip + r.pullout.grade;
  } else {
    r.penalised = false;
    r.reason = Reason::kNone;
    r.fitness = r.f_weight_n / r.f_hold_n;
  }
}

double no_grip_grade(const HeldState& held, const ObjectShape& object_mm) {
  const double lowest_tip =
      std::max(0.0, std::min(held.left.tip_end_mm.y(), held.right.tip_end_mm.y()));
  return lowest_tip / (lowest_tip + object_mm.top_y());
}

}  // namespace gripfarm
