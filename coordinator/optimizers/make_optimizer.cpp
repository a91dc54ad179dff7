#include <stdexcept>

#include "coordinator/optimizer.hpp"
#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/cmaes.hpp"
#include "coordinator/optimizers/ivakpour_ga.hpp"
#include "coordinator/optimizers/matlab_ga.hpp"
#include "coordinator/optimizers/random_search.hpp"
#include "coordinator/optimizers/steady_state_ga.hpp"

namespace gripfarm {

std::unique_ptr<Optimizer> make_optimizer(const GaOptions& options, const Bounds& bounds,
                                          std::uint64_t seed) {
  check_ga_options(options);
  if (options.algorithm == "ga") return std::make_unique<MatlabGa>(options, bounds, seed);
  if (options.algorithm == "ivakpour") return std::make_unique<IvakpourGa>(options, bounds, seed);
  if (options.algorithm == "cmaes") return std::make_unique<Cmaes>(options, bounds, seed);
  if (options.algorithm == "random") return std::make_unique<RandomSearch>(options, bounds, seed);
  return std::make_unique<SteadyStateGa>(options, bounds, seed);  // checked: steady_state
}

}  // namespace gripfarm
