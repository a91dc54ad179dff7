#pragma once
// Stall detection on the best-so-far curve of a run's history.

#include <vector>

#include "coordinator/optimizer.hpp"

namespace gripfarm {

/// True once at least `window` + 1 generations are recorded and the best so far improved over
/// the last `window` generations by less than `tolerance` · max(floor, |best `window` generations
/// ago|). floor = 1 gives MATLAB's FunctionTolerance behaviour (absolute near zero, relative
/// elsewhere); floor = 0 is purely relative, and then a best of exactly 0 counts as stalled once
/// it stops improving.
bool stalled(const std::vector<GenerationRecord>& history, int window, double tolerance,
             double floor);

}  // namespace gripfarm
