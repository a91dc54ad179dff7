#pragma once
// One evaluation of any objective: the gripper simulation or an analytic function, with the
// scenario's fault injection applied. Used by `gripfarm eval` and by worker children.

#include <vector>

#include "common/eval_result.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// Evaluates `genes` (scenario.dimension values, in gene order). Never throws for a design the
/// simulation cannot handle (that is a penalised result); throws std::invalid_argument for a gene
/// vector of the wrong size, with non-finite values or, for the gripper, a gene outside its
/// physical range (kGeneRanges; genes outside the scenario's bounds but inside these are
/// evaluated).
/// Fault injection (scenario.fault): may hang forever or abort the process, on purpose.
EvalResult evaluate(const Scenario& scenario, const std::vector<double>& genes);

}  // namespace gripfarm
