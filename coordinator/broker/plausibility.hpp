#pragma once
// The plausibility rule (docs/security.md, "The plausibility rule"): what every result a worker
// sends must satisfy before the coordinator believes it. Even an authenticated worker is not
// trusted blindly: a result that breaks the rule never reaches the optimiser, the cache or the
// journal's results, and its worker is dropped. Pure: the rule depends only on the scenario, the
// job's genes and the result.

#include <span>
#include <string>

#include "common/eval_result.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// Relative tolerance of the rule's equalities (a worker computing a formula in another order
/// may differ in the last bits; one that lies differs by more).
inline constexpr double kPlausibilityRelTolerance = 1e-12;
/// Relative tolerance for analytic objectives recomputed here (another libm may differ in the
/// last bits of cos/pow, which sums may amplify).
inline constexpr double kAnalyticRelTolerance = 1e-9;

/// The largest load (N) any gripper design `genes` can hold or support in `scenario`: every
/// possible contact point (both tips' samples, three discs per beam element) pressed a whole
/// element width deep at the contact stiffness, times (1 + mu) for friction. Generous by design.
double plausible_force_cap_n(const Scenario& scenario, std::span<const double> genes);

/// "" when `result` is plausible for `genes` in `scenario`; otherwise the rule it breaks, e.g.
/// "fitness 0 of an ok result is not f_weight_n / f_hold_n = 0.0981 / 1.2 = 0.08175".
/// `result` is as received from a worker (before the coordinator's own crash scoring).
std::string implausibility(const Scenario& scenario, std::span<const double> genes,
                           const EvalResult& result);

}  // namespace gripfarm
