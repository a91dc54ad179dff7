#include "coordinator/optimizers/matlab_ga.hpp"

#include <cmath>
#include <stdexcept>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/gene_bounds.hpp"
#include "coordinator/optimizers/selection.hpp"
#include "coordinator/optimizers/stall.hpp"
#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

MatlabGa::MatlabGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed)
    : options_(options),
      bounds_(bounds),
      crossover_(crossover_kind(options.crossover)),
      mutation_(mutation_kind(options.mutation)),
      engine_(seed) {
  check_ga_options(options);
  check_bounds(bounds_);
  const Bounds init = initial_range(options_, bounds_);
  std::vector<GeneVector> first(static_cast<std::size_t>(options_.population_size));
  for (auto& genes : first) genes = random_point(init, engine_);
  begin_generation({}, std::move(first));
}

std::vector<std::size_t> MatlabGa::select_parents(const std::vector<double>& fitness,
                                                  std::size_t count) {
  std::vector<std::size_t> parents;
  if (options_.selection == "tournament") {
    parents.resize(count);
    for (auto& p : parents) p = select_tournament(fitness, options_.tournament_size, engine_);
  } else {
    const std::vector<double> weights = rank_scaled_weights(fitness);
    parents = options_.selection == "roulette" ? select_roulette(weights, count, engine_)
                                               : select_stochastic_uniform(weights, count, engine_);
  }
  // Stochastic uniform hands out parents in population order; shuffle so pairs are random.
  for (std::size_t i = parents.size(); i > 1; --i) {
    std::swap(parents[i - 1], parents[uniform_index(engine_, i)]);
  }
  return parents;
}

void MatlabGa::complete_generation(std::vector<Scored> population) {
  // 1. Adapt the mutation step from the mutants just evaluated.
  if (!mutant_parent_fitness_.empty()) {
    int successes = 0;
    for (std::size_t k = 0; k < mutant_parent_fitness_.size(); ++k) {
      if (population[first_mutant_ + k].fitness < mutant_parent_fitness_[k]) ++successes;
    }
    step_.update(successes, static_cast<int>(mutant_parent_fitness_.size()));
  }

  // 2. Stop criteria.
  const GenerationRecord& last = history().back();
  if (last.best_so_far <= options_.fitness_limit) return stop("fitness_limit");
  if (stalled(history(), options_.stall_generations, options_.function_tolerance, 1.0)) {
    return stop("stall");
  }
  if (completed_generations() >= options_.generations) return stop("generations");

  // 3. Elites, then crossover children, then mutants.
  std::vector<double> fitness(population.size());
  for (std::size_t i = 0; i < fitness.size(); ++i) fitness[i] = population[i].fitness;
  const std::vector<std::size_t> order = ranking(fitness);
  const auto pop = static_cast<std::size_t>(options_.population_size);
  const auto elites = static_cast<std::size_t>(options_.elite_count);
  const std::size_t others = pop - elites;
  const auto n_crossover = static_cast<std::size_t>(
      std::lround(options_.crossover_fraction * static_cast<double>(others)));
  const std::size_t n_mutation = others - n_crossover;

  std::vector<Scored> carried;
  for (std::size_t r = 0; r < elites; ++r) carried.push_back(population[order[r]]);

  const std::vector<std::size_t> parents = select_parents(fitness, 2 * n_crossover + n_mutation);
  std::vector<GeneVector> fresh;
  fresh.reserve(others);
  for (std::size_t k = 0; k < n_crossover; ++k) {
    fresh.push_back(crossover(crossover_, population[parents[2 * k]].genes,
                              population[parents[2 * k + 1]].genes, bounds_, engine_));
  }
  const double sigma = gaussian_sigma(options_.mutation_scale, options_.mutation_shrink,
                                      completed_generations(), options_.generations);
  mutant_parent_fitness_.clear();
  first_mutant_ = carried.size() + fresh.size();
  for (std::size_t k = 0; k < n_mutation; ++k) {
    const Scored& parent = population[parents[2 * n_crossover + k]];
    fresh.push_back(
        mutation_ == MutationKind::kGaussian
            ? gaussian_mutation(parent.genes, sigma, bounds_, engine_)
            : adaptive_feasible_mutation(parent.genes, step_.length(), bounds_, engine_));
    mutant_parent_fitness_.push_back(parent.fitness);
  }
  begin_generation(std::move(carried), std::move(fresh));
}

void MatlabGa::checkpoint_state(StateWriter& out) const {
  out.tag("ga");
  out.put(engine_);
  out.put(step_.length());
  out.put_uint(first_mutant_);
  out.put(mutant_parent_fitness_);
}

void MatlabGa::restore_state(StateReader& in) {
  in.tag("ga");
  in.get(engine_);
  step_.set_length(in.get_double());
  first_mutant_ = in.get_size();
  mutant_parent_fitness_ = in.get_vector();
}

}  // namespace gripfarm
