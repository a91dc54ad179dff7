#pragma once
// How a simulated design is scored (docs/model.md, "Fitness kinds" and "Buildability checks and
// penalties"): the penalty of a run a phase ended, the held state's result and its post-checks,
// the thesis' force-closure figure, and after the pull-out the fitness of the scenario's kind
// with the no-grip grade.

#include "common/eval_result.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/phases/hold.hpp"
#include "worker/phases/phase.hpp"

namespace gripfarm {

/// The weight of the object (N): F_weight.
double object_weight_n(const Scenario& s);

/// The penalty of a run that phase ended with `end` (not kCompleted): unstable; push_limit graded
/// by the `remaining_mm` of the descent still to go; overstrained graded by the run's largest
/// `strain` beyond material.max_strain.
EvalResult stopped_result(const Scenario& s, PhaseEnd end, double remaining_mm,
                          const StrainReport& strain);

/// The result's fields read at the held state: F_weight, the contacts and F_support, the drive's
/// and the table's forces, the tip and beam ends, the object's shift and tilt; not yet scored.
EvalResult held_result(const Scenario& s, const HeldState& held, double peak_push_n);

/// The post-checks on the held state, in order: the solid model's object_pushed (graded), then
/// the thesis' checks (common/buildability.hpp). The first that fails scores `r` (fitness and
/// thesis_fitness) whatever the fitness kind, and the design is not pulled out: returns true.
bool fails_post_checks(EvalResult& r, const Scenario& s, const ObjectShape& object_mm,
                       const HeldState& held);

/// The thesis' force-closure figure: F_weight / F_support (F_support > 0 once the checks pass).
double thesis_fitness(const EvalResult& r);

/// The lift bent a joint past material.max_strain: `r` scores the overstrained penalty, graded by
/// the run's largest `strain`.
void penalise_overstrained_lift(EvalResult& r, const Scenario& s, const StrainReport& strain);

/// After the pull: F_hold, the safety factor, holds_2d, and the fitness of the scenario's kind
/// (thesis: thesis_fitness; holding: F_weight / F_hold, or no_grip plus no_grip_grade for a
/// design that holds at most 1/penalties.no_grip of the weight).
void score_pulled(EvalResult& r, const Scenario& s, double f_hold_n, const ObjectShape& object_mm,
                  const HeldState& held);

/// The no-grip grade in [0, 1): y / (y + H), y the lowest tip end's height above the table at
/// the held state, H the object's height; it rises with the tips' height everywhere, so tips
/// above the object still see a slope down towards it.
double no_grip_grade(const HeldState& held, const ObjectShape& object_mm);

}  // namespace gripfarm
