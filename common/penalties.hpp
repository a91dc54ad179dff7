#pragma once
// The penalty of an evaluation that did not end on its own: the one rule the worker, the
// coordinator and `gripfarm eval` score timeouts, lost jobs and crashes by.

#include "common/eval_result.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// The penalised result for a process failure: kTimeout (killed at timeout_s) and kLost (no
/// answer ever came back) score penalties.timeout, the thesis' timer; kCrashed scores
/// penalties.crashed. Throws std::invalid_argument for any other reason: those are decided by the
/// simulation, with their grades.
EvalResult penalty_for(const Scenario& scenario, Reason reason);

}  // namespace gripfarm
