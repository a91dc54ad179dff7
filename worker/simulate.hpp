#pragma once
// The gripper simulation: pre-checks, the ODE descent over the object and the hold, the
// post-checks and the thesis' force-closure figure, then the pull-out and the fitness of the
// scenario's kind (docs/model.md): the phases are in worker/phases/, the scoring in
// worker/fitness.hpp.

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

/// Simulates one design. Never throws for an unbuildable or unstable design (penalised result).
EvalResult simulate_gripper(const Scenario& scenario, const Genes& genes,
                            const TraceSink& trace = {}, int trace_every = 10);

}  // namespace gripfarm
