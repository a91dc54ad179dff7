#pragma once
// The optimisers ga.algorithm names, one row each: its name, its factory, how it hands out
// individuals and one line saying what it is. make_optimizer, check_ga_options and the
// coordinator's dispatch all read this table; the scenario reader accepts its names through
// common/ga_options.hpp's kAlgorithmNames (common cannot see the coordinator), which the table
// must equal name for name (checked when algorithms.cpp compiles).

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "common/bounds.hpp"
#include "common/ga_options.hpp"
#include "coordinator/optimizer.hpp"

namespace gripfarm {

/// How an optimiser hands out individuals, which decides how many the coordinator keeps out.
enum class Supply {
  /// A whole generation, then nothing until all of its results are told: the coordinator keeps
  /// at least population_size outstanding.
  kGenerations,
  /// Generations as above, but the next one is handed out while the last results of the one
  /// before are still out (two generations out at a time): fed like kGenerations, no slot waits.
  kOverlapping,
  /// One new individual whenever a result returns (steady state): as many as the workers hold.
  kContinuous,
};

/// What its run's budget counts, for the progress output's estimate (coordinator/progress.hpp).
enum class Budget {
  kGenerations,  ///< ga.generations generations, one history line each
  kEvaluations,  ///< ga.max_evaluations (or population_size x generations) results; restarts
                 ///< change the population, so generations are no measure
  kPopulations,  ///< results in history lines of population_size each, up to the evaluations
};

struct Algorithm {
  std::string_view name;  ///< the ga.algorithm value
  Supply supply;
  Budget budget;
  std::string_view description;  ///< one line, shown in the run report
  /// Builds it from checked options (check_ga_options) and bounds of the options' dimension.
  std::unique_ptr<Optimizer> (*make)(const GaOptions& options, const Bounds& bounds,
                                     std::uint64_t seed);
};

/// Every optimiser, in the order of kAlgorithmNames.
std::span<const Algorithm> algorithms();

/// The row of `name`. Throws std::invalid_argument "ga.algorithm = NAME: must be one of ga,
/// ivakpour, random, steady_state, cmaes, cmaes_overlap" for a name not in the table.
const Algorithm& algorithm_named(std::string_view name);

}  // namespace gripfarm
