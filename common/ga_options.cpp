#include "common/ga_options.hpp"

#include <cmath>
#include <limits>

#include "common/config_reader.hpp"

namespace gripfarm {

namespace {
std::vector<double> read_vector(ConfigReader& r, const std::string& key, std::size_t dimension) {
  if (!r.has(key)) return {};
  const nlohmann::json& v = r.raw(key);
  if (!v.is_array() || v.size() != dimension) {
    r.fail(key, "must be an array of " + std::to_string(dimension) + " numbers");
  }
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number() || !std::isfinite(x.get<double>())) r.fail(key, "must hold finite numbers");
    out.push_back(x.get<double>());
  }
  return out;
}
}  // namespace

GaOptions read_ga_options(ConfigReader& r, std::size_t dimension) {
  GaOptions o;
  o.algorithm = r.choice("algorithm", o.algorithm, kAlgorithmNames);
  o.population_size = static_cast<int>(r.integer("population_size", o.population_size, 2, 1000000));
  const long long five_percent = (o.population_size + 19) / 20;
  o.elite_count = static_cast<int>(r.integer("elite_count", five_percent, 0, 1000000));
  if (o.elite_count >= o.population_size) {
    r.fail("elite_count",
           "must be < ga.population_size (" + std::to_string(o.population_size) + ")");
  }
  o.crossover_fraction = r.number("crossover_fraction", o.crossover_fraction, 0.0, 1.0);
  o.generations = static_cast<int>(r.integer("generations", o.generations, 1, 100000000));
  o.fitness_limit = r.number("fitness_limit", o.fitness_limit);
  o.stall_generations =
      static_cast<int>(r.integer("stall_generations", o.stall_generations, 1, 100000000));
  o.function_tolerance = r.number("function_tolerance", o.function_tolerance, 0.0);
  o.selection =
      r.choice("selection", o.selection, {"stochastic_uniform", "tournament", "roulette"});
  o.tournament_size = static_cast<int>(r.integer("tournament_size", o.tournament_size, 1, 1000000));
  o.crossover = r.choice("crossover", o.crossover, {"scattered", "intermediate", "blend"});
  o.mutation = r.choice("mutation", o.mutation, {"adaptive_feasible", "gaussian"});
  o.mutation_scale = r.number("mutation_scale", o.mutation_scale, 0.0);
  o.mutation_shrink = r.number("mutation_shrink", o.mutation_shrink, 0.0, 1.0);
  o.init_lower = read_vector(r, "init_lower", dimension);
  o.init_upper = read_vector(r, "init_upper", dimension);
  if (o.init_lower.empty() != o.init_upper.empty()) {
    r.fail(o.init_lower.empty() ? "init_lower" : "init_upper",
           "ga.init_lower and ga.init_upper must be given together");
  }
  for (std::size_t i = 0; i < o.init_lower.size(); ++i) {
    if (!(o.init_lower[i] <= o.init_upper[i])) {
      r.fail("init_lower", "element " + std::to_string(i) + " must be <= ga.init_upper's");
    }
  }
  o.max_evaluations =
      r.integer("max_evaluations", o.max_evaluations, 0, std::numeric_limits<long long>::max());
  o.sigma0 = r.number("sigma0", o.sigma0, 0.0, 1.0, true);
  o.lambda = static_cast<int>(r.integer("lambda", o.lambda, 0, 1000000));
  if (o.lambda == 1) r.fail("lambda", "must be 0 (default) or >= 2");
  o.active = r.boolean("active", o.active);
  o.restarts = static_cast<int>(r.integer("restarts", o.restarts, 0, 30));
  o.tol_x = r.number("tol_x", o.tol_x, 0.0);
  o.tol_fun = r.number("tol_fun", o.tol_fun, 0.0);
  o.max_condition = r.number("max_condition", o.max_condition, 1.0, std::nullopt, true);
  o.stagnation_generations =
      static_cast<int>(r.integer("stagnation_generations", o.stagnation_generations, 0, 100000000));
  o.batch_size = static_cast<int>(r.integer("batch_size", o.batch_size, 1, 100000));
  r.reject_unknown();
  return o;
}

}  // namespace gripfarm
