#include "coordinator/optimizers/check_options.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "coordinator/optimizers/algorithms.hpp"
#include "coordinator/optimizers/crossover.hpp"
#include "coordinator/optimizers/mutation.hpp"

namespace gripfarm {

namespace {
template <typename T>
void require(bool ok, const char* key, T value, const std::string& rule) {
  if (ok) return;
  std::ostringstream message;
  message << "ga." << key << " = " << value << ": " << rule;
  throw std::invalid_argument(message.str());
}
}  // namespace

void check_ga_options(const GaOptions& o) {
  (void)algorithm_named(o.algorithm);  // throws for a name the table does not hold
  require(o.population_size >= 2, "population_size", o.population_size, "must be >= 2");
  require(o.elite_count >= 0 && o.elite_count < o.population_size, "elite_count", o.elite_count,
          "must be >= 0 and < ga.population_size (" + std::to_string(o.population_size) + ")");
  require(o.crossover_fraction >= 0 && o.crossover_fraction <= 1, "crossover_fraction",
          o.crossover_fraction, "must be in [0, 1]");
  require(o.generations >= 1, "generations", o.generations, "must be >= 1");
  require(!std::isnan(o.fitness_limit), "fitness_limit", o.fitness_limit, "must not be NaN");
  require(o.stall_generations >= 1, "stall_generations", o.stall_generations, "must be >= 1");
  require(o.function_tolerance >= 0, "function_tolerance", o.function_tolerance, "must be >= 0");
  require(o.selection == "stochastic_uniform" || o.selection == "tournament" ||
              o.selection == "roulette",
          "selection", o.selection, "must be one of stochastic_uniform, tournament, roulette");
  require(o.tournament_size >= 1, "tournament_size", o.tournament_size, "must be >= 1");
  crossover_kind(o.crossover);
  mutation_kind(o.mutation);
  require(o.mutation_scale >= 0 && std::isfinite(o.mutation_scale), "mutation_scale",
          o.mutation_scale, "must be finite and >= 0");
  require(o.mutation_shrink >= 0 && o.mutation_shrink <= 1, "mutation_shrink", o.mutation_shrink,
          "must be in [0, 1]");
  require(o.sigma0 > 0 && o.sigma0 <= 1, "sigma0", o.sigma0,
          "must be in (0, 1] (a share of each gene's bound width)");
  require(o.lambda == 0 || o.lambda >= 2, "lambda", o.lambda, "must be 0 (default) or >= 2");
  require(o.restarts >= 0 && o.restarts <= 30, "restarts", o.restarts, "must be in [0, 30]");
  require(o.tol_x >= 0 && std::isfinite(o.tol_x), "tol_x", o.tol_x, "must be finite and >= 0");
  require(o.tol_fun >= 0 && std::isfinite(o.tol_fun), "tol_fun", o.tol_fun,
          "must be finite and >= 0");
  require(o.max_condition > 1 && !std::isnan(o.max_condition), "max_condition", o.max_condition,
          "must be > 1");
  require(o.stagnation_generations >= 0, "stagnation_generations", o.stagnation_generations,
          "must be >= 0 (0: 120 + ceil(30 n / lambda))");
  require(o.max_evaluations >= 0, "max_evaluations", o.max_evaluations, "must be >= 0");
}

}  // namespace gripfarm
