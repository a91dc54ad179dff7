#pragma once
// Running an optimiser to completion in-process, for tests, benchmarks and quick experiments.

#include <functional>
#include <limits>
#include <span>

#include "coordinator/optimizer.hpp"

namespace gripfarm {

using Objective = std::function<double(std::span<const double>)>;

/// Loops: ask for up to `batch` individuals, evaluate each with `objective`, tell the results in
/// ask order; until done(). Returns the number of evaluations made. Throws std::logic_error if the
/// optimiser hands out nothing while not done (it would wait forever). Generational optimisers
/// hand out at most one generation per ask whatever `batch` is; for steady_state, `batch` plays
/// the number of workers (asking for everything at once would hand out the whole budget before a
/// single result is back, i.e. random search).
long long drive(Optimizer& optimizer, const Objective& objective,
                std::size_t batch = std::numeric_limits<std::size_t>::max());

}  // namespace gripfarm
