#pragma once
// Checks GaOptions built in code (the scenario reader checks the same rules when reading ga.*).

#include "common/ga_options.hpp"

namespace gripfarm {

/// Throws std::invalid_argument naming the key, the value and the rule, e.g.
/// "ga.elite_count = 20: must be < ga.population_size (14)".
void check_ga_options(const GaOptions& options);

}  // namespace gripfarm
