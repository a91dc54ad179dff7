#include "common/lift_verdict.hpp"

namespace gripfarm {

bool lifts(const Scenario& s, const EvalResult& r) {
  if (r.penalised) return false;  // whatever its fitness against a user's lift_threshold
  if (s.is_gripper() && s.fitness_kind == FitnessKind::kHolding)
    return r.f_hold_n >= s.lift_safety * r.f_weight_n;
  return r.fitness <= s.lift_threshold;
}

bool lifts(const Scenario& s, bool penalised, double safety_factor, double fitness) {
  if (penalised) return false;
  if (s.is_gripper() && s.fitness_kind == FitnessKind::kHolding)
    return safety_factor >= s.lift_safety;
  return fitness <= s.lift_threshold;
}

}  // namespace gripfarm
