#include "coordinator/broker/plausibility.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "common/lift_verdict.hpp"
#include "common/penalties.hpp"
#include "common/object_shape.hpp"
#include "common/objectives.hpp"

namespace gripfarm {

namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

bool close(double a, double b, double rel) {
  return std::abs(a - b) <= rel * std::max(std::abs(a), std::abs(b));
}

/// The penalty a check reason carries in `s` (for a graded reason, its base: fitness = base +
/// grade); nullopt for no_grip, lost and kNone, which have rules of their own.
std::optional<double> penalty_of(const Scenario& s, Reason reason) {
  const PenaltySpec& p = s.penalties;
  switch (reason) {
    case Reason::kTimeout:
      return p.timeout;
    case Reason::kCrashed:
      return p.crashed;
    case Reason::kTipCrossing:
      return p.tip_crossing;
    case Reason::kUpperEdgeHit:
      return p.upper_edge_hit;
    case Reason::kBeamCrossing:
      return p.beam_crossing;
    case Reason::kTipsCrossing:
      return p.tips_crossing;
    case Reason::kNotLowEnough:
      return p.not_low_enough;
    case Reason::kNoContact:
      return p.no_contact;
    case Reason::kHitsGround:
      return p.hits_ground;
    case Reason::kUnstable:
      return p.unstable;
    case Reason::kTipGap:
      return p.tip_gap;
    case Reason::kFolded:
      return p.folded;
    case Reason::kStartsInside:
      return p.starts_inside;
    case Reason::kPushLimit:
      return p.push_limit;
    case Reason::kOverstrained:
      return p.overstrained;
    case Reason::kObjectPushed:
      return p.object_pushed;
    default:
      return std::nullopt;
  }
}

/// Checks shared by every simulated gripper result that passed the checks (ok or no_grip).
std::string simulated_fields(const Scenario& s, std::span<const double> genes,
                             const EvalResult& r) {
  if (!r.simulated) {
    return std::string(r.penalised ? "a no_grip" : "an ok") +
           " gripper result must carry its simulation diagnostics (simulated true, f_weight_n, "
           "f_hold_n, ...), so the fitness can be checked against them";
  }
  const double weight = s.object.mass_g * 1e-3 * s.environment.gravity_m_s2;
  if (!close(r.f_weight_n, weight, kPlausibilityRelTolerance)) {
    return "f_weight_n " + num(r.f_weight_n) + " is not the scenario's m*g = " + num(weight) + " N";
  }
  const double cap = plausible_force_cap_n(s, genes);
  for (const auto& [name, value] :
       {std::pair{"f_hold_n", r.f_hold_n}, {"f_support_n", r.f_support_n}}) {
    if (!std::isfinite(value) || value < 0 || value > cap) {
      return std::string(name) + " " + num(value) + " is outside [0, " + num(cap) +
             "] N, the physical cap for this design (plausible_force_cap_n)";
    }
  }
  if (r.f_hold_n > 0 &&
      !close(r.safety_factor, r.f_hold_n / r.f_weight_n, kPlausibilityRelTolerance))
    return "safety_factor " + num(r.safety_factor) + " is not f_hold_n / f_weight_n";
  if (r.holds_2d != (r.f_hold_n >= r.f_weight_n))
    return std::string("holds_2d ") + (r.holds_2d ? "true" : "false") + " contradicts f_hold_n " +
           num(r.f_hold_n) + " and f_weight_n " + num(r.f_weight_n);
  if (r.lift != lifts(s, r))
    return std::string("lift ") + (r.lift ? "true" : "false") + " contradicts the lift rule " +
           "(never when penalised; holding kind: f_hold_n >= lift_safety * f_weight_n; thesis " +
           "kind: fitness <= lift_threshold)";
  return "";
}

std::string gripper_rule(const Scenario& s, std::span<const double> genes, const EvalResult& r) {
  const bool holding = s.fitness_kind == FitnessKind::kHolding;
  if (r.penalised && r.lift) return "a penalised result with lift true";
  if (r.penalised && r.reason == Reason::kNoGrip) {
    if (!holding)
      return "reason no_grip with fitness.kind thesis (only the holding fitness has it)";
    const double base = s.penalties.no_grip;
    if (!(r.fitness >= base && r.fitness < base + 1)) {
      return "fitness " + num(r.fitness) + " of a no_grip result is outside [penalties.no_grip, " +
             "penalties.no_grip + 1) = [" + num(base) + ", " + num(base + 1) + ")";
    }
    if (std::string problem = simulated_fields(s, genes, r); !problem.empty()) return problem;
    if (!(r.pullout.grade >= 0 && r.pullout.grade < 1) ||
        !close(r.fitness, base + r.pullout.grade, kPlausibilityRelTolerance)) {
      return "fitness " + num(r.fitness) + " of a no_grip result is not penalties.no_grip + " +
             "pullout.grade = " + num(base) + " + " + num(r.pullout.grade);
    }
    if (r.f_hold_n * base > r.f_weight_n * (1 + kPlausibilityRelTolerance)) {
      return "a no_grip result holding f_hold_n " + num(r.f_hold_n) + " N > f_weight_n / " +
             "penalties.no_grip (it would not be no_grip)";
    }
    return "";
  }
  if (r.penalised && graded_reason(r.reason)) {  // no_grip, graded too, was handled above
    if (s.contact.model != ContactModel::kSolid)
      return "reason " + reason_code(r.reason) + " exists in the solid contact model only";
    const double base = *penalty_of(s, r.reason);
    if (!(r.grade >= 0 && r.grade < 1) || !close(r.fitness, base + r.grade, kPlausibilityRelTolerance))
      return "fitness " + num(r.fitness) + " of a " + reason_code(r.reason) +
             " result is not its penalty + grade = " + num(base) + " + " + num(r.grade) +
             " with grade in [0, 1)";
    return "";
  }
  if (r.penalised) {
    const auto penalty = penalty_of(s, r.reason);
    if (!penalty) return "reason " + reason_code(r.reason) + " is never sent by a worker";
    if (r.fitness != *penalty) {
      return "fitness " + num(r.fitness) + " of a " + reason_code(r.reason) +
             " result is not the scenario's penalty " + num(*penalty);
    }
    return "";
  }
  // Before the fields: the range an ok fitness can have at all.
  const double weight = s.object.mass_g * 1e-3 * s.environment.gravity_m_s2;
  const double lowest = weight / plausible_force_cap_n(s, genes);
  const double highest = holding ? s.penalties.no_grip : std::numeric_limits<double>::infinity();
  if (!(r.fitness >= lowest * (1 - kPlausibilityRelTolerance) && r.fitness < highest)) {
    return "fitness " + num(r.fitness) + " of an ok result is outside [m*g / force cap, " +
           (holding ? "penalties.no_grip) = [" + num(lowest) + ", " + num(highest) + ")"
                    : "inf) = [" + num(lowest) + ", inf)");
  }
  if (std::string problem = simulated_fields(s, genes, r); !problem.empty()) return problem;
  if (!r.pullout.done && holding) return "an ok result without a pull-out (pullout.done false)";
  const double force = holding ? r.f_hold_n : r.f_support_n;
  const char* force_name = holding ? "f_hold_n" : "f_support_n";
  if (!(force > 0)) {
    return std::string("an ok result with ") + force_name + " " + num(force) +
           " (nothing held: the simulator scores that no_grip or no_contact)";
  }
  const double expected = r.f_weight_n / force;
  if (!close(r.fitness, expected, kPlausibilityRelTolerance)) {
    return "fitness " + num(r.fitness) + " of an ok result is not f_weight_n / " + force_name +
           " = " + num(r.f_weight_n) + " / " + num(force) + " = " + num(expected);
  }
  if (holding && r.f_hold_n * s.penalties.no_grip <= r.f_weight_n) {
    return "an ok result holding f_hold_n " + num(r.f_hold_n) + " N <= f_weight_n / " +
           "penalties.no_grip (the simulator scores that no_grip)";
  }
  if (!holding && !close(r.thesis_fitness, r.fitness, kPlausibilityRelTolerance))
    return "thesis_fitness " + num(r.thesis_fitness) + " differs from the thesis-kind fitness";
  return "";
}

std::string analytic_rule(const Scenario& s, std::span<const double> genes, const EvalResult& r) {
  if (r.penalised) {
    if (r.reason != Reason::kTimeout && r.reason != Reason::kCrashed)
      return "reason " + reason_code(r.reason) + " does not exist for analytic objectives";
    const double penalty = penalty_for(s, r.reason).fitness;
    if (r.fitness != penalty) {
      return "fitness " + num(r.fitness) + " of a " + reason_code(r.reason) +
             " result is not the penalty " + num(penalty);
    }
    return "";
  }
  const std::string& name = s.objective == "synthetic" ? s.synthetic.function : s.objective;
  const double expected = analytic_objective(name, genes);
  if (std::abs(r.fitness - expected) > kAnalyticRelTolerance * (1 + std::abs(expected))) {
    return "fitness " + num(r.fitness) + " is not " + name +
           " of the job's genes = " + num(expected);
  }
  return "";
}

}  // namespace

double plausible_force_cap_n(const Scenario& s, std::span<const double> genes) {
  double widest_m = 0;
  for (std::size_t i = 1; i < genes.size() && i < 6; i += 2)
    widest_m = std::max(widest_m, genes[i]);
  widest_m *= 1e-3;
  double points = 2.0 * (std::max(s.contact.points_per_tip, 1) + 1) +
                  3.0 * (s.elements.upper + 2.0 * s.elements.vertical);
  if (s.contact.model == ContactModel::kSolid) {
    // Every element's two ends and one site per object feature, both halves (half_model.cpp).
    const double features =
        static_cast<double>(ObjectShape::from_spec(s.object, 1.0).features().size());
    points = 2.0 * (s.elements.upper + 2.0 * s.elements.vertical + 2.0 * s.elements.tip) *
             (2 + features);
  }
  return (1 + s.object.mu) * s.contact.stiffness_n_m * widest_m * points;
}

std::string implausibility(const Scenario& s, std::span<const double> genes, const EvalResult& r) {
  if (!std::isfinite(r.fitness)) return "fitness " + num(r.fitness) + " is not finite";
  if (r.penalised == (r.reason == Reason::kNone))
    return "status " + std::string(r.penalised ? "penalty" : "ok") + " with reason \"" +
           reason_code(r.reason) + "\"";
  if (r.penalised && r.reason == Reason::kLost)
    return "reason lost is the coordinator's, never a worker's";
  if (r.penalised && r.reason == Reason::kNotRobust)
    return "reason not_robust is the coordinator's (a design's score over its variants), never a "
           "worker's";
  return s.is_gripper() ? gripper_rule(s, genes, r) : analytic_rule(s, genes, r);
}

}  // namespace gripfarm
