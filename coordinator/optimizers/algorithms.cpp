#include "coordinator/optimizers/algorithms.hpp"

#include <stdexcept>
#include <string>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/cmaes.hpp"
#include "coordinator/optimizers/ivakpour_ga.hpp"
#include "coordinator/optimizers/matlab_ga.hpp"
#include "coordinator/optimizers/random_search.hpp"
#include "coordinator/optimizers/steady_state_ga.hpp"

namespace gripfarm {

namespace {

template <class Kind>
std::unique_ptr<Optimizer> build(const GaOptions& options, const Bounds& bounds,
                                 std::uint64_t seed) {
  return std::make_unique<Kind>(options, bounds, seed);
}

constexpr Algorithm kAlgorithms[] = {
    {"ga", Supply::kGenerations, Budget::kGenerations,
     "generational GA after MATLAB's ga: elites, scattered crossover, adaptive-feasible mutation",
     build<MatlabGa>},
    {"ivakpour", Supply::kGenerations, Budget::kGenerations,
     "the thesis' real-coded GA: elites, roulette-selected Gaussian mutants, blend crossover",
     build<IvakpourGa>},
    {"random", Supply::kGenerations, Budget::kPopulations,
     "random search, uniform in the initial range in batches of population_size: the baseline",
     build<RandomSearch>},
    {"steady_state", Supply::kContinuous, Budget::kPopulations,
     "asynchronous GA: breeds one child whenever a result returns, so no worker waits",
     build<SteadyStateGa>},
    {"cmaes", Supply::kGenerations, Budget::kEvaluations,
     "CMA-ES with IPOP restarts (Hansen's tutorial parameters)", build<Cmaes>},
    {"cmaes_overlap", Supply::kOverlapping, Budget::kEvaluations,
     "cmaes with two generations out at a time, each sampled one update behind: no slot waits",
     [](const GaOptions& options, const Bounds& bounds,
        std::uint64_t seed) -> std::unique_ptr<Optimizer> {
       return std::make_unique<Cmaes>(options, bounds, seed, Cmaes::Overlap::kLagOne);
     }},
};

constexpr bool same_names_as_the_scenario_reader() {
  if (std::size(kAlgorithms) != kAlgorithmNames.size()) return false;
  for (std::size_t i = 0; i < kAlgorithmNames.size(); ++i)
    if (kAlgorithms[i].name != kAlgorithmNames[i]) return false;
  return true;
}
static_assert(same_names_as_the_scenario_reader(),
              "kAlgorithmNames (common/ga_options.hpp) must list this table's names in order");

}  // namespace

std::span<const Algorithm> algorithms() { return kAlgorithms; }

const Algorithm& algorithm_named(std::string_view name) {
  std::string names;
  for (const Algorithm& a : kAlgorithms) {
    if (a.name == name) return a;
    if (!names.empty()) names += ", ";
    names += a.name;
  }
  throw std::invalid_argument("ga.algorithm = " + std::string(name) + ": must be one of " + names);
}

std::unique_ptr<Optimizer> make_optimizer(const GaOptions& options, const Bounds& bounds,
                                          std::uint64_t seed) {
  check_ga_options(options);
  return algorithm_named(options.algorithm).make(options, bounds, seed);
}

}  // namespace gripfarm
