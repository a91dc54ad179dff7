#pragma once
// The lift verdict of one result (docs/model.md, "What it means"): one rule for the simulation,
// the coordinator's plausibility check and every report.

#include "common/eval_result.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// A penalised result never lifts. Otherwise, holding kind: F_hold >= lift_safety × F_weight
/// (plain statics; the thesis' ×16 compensated its own 100× too stiff joints and does not carry
/// over); thesis kind and the analytic objectives: fitness <= lift_threshold.
bool lifts(const Scenario& scenario, const EvalResult& result);
/// The same rule from a result's figures (a cached result: penalised, F_hold / F_weight, fitness).
bool lifts(const Scenario& scenario, bool penalised, double safety_factor, double fitness);

}  // namespace gripfarm
