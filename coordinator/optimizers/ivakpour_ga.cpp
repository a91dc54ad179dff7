#include "coordinator/optimizers/ivakpour_ga.hpp"

#include <algorithm>
#include <cmath>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/crossover.hpp"
#include "coordinator/optimizers/gene_bounds.hpp"
#include "coordinator/optimizers/selection.hpp"
#include "coordinator/optimizers/stall.hpp"
#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

IvakpourGa::IvakpourGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed)
    : options_(options), bounds_(bounds), engine_(seed) {
  check_ga_options(options);
  check_bounds(bounds_);
  init_ = initial_range(options_, bounds_);
  std::vector<GeneVector> first(static_cast<std::size_t>(options_.population_size));
  for (auto& genes : first) genes = random_point(init_, engine_);
  begin_generation({}, std::move(first));
}

IvakpourGa::Roles IvakpourGa::roles(int generation, int population_size) {
  Roles r;
  if (generation == 0) {
    r.random_newcomers = population_size;
    return r;
  }
  r.elites = std::min(kElites, population_size - 1);
  int left = population_size - r.elites;
  r.gaussian_mutants = std::min(kGaussianMutants, left);
  left -= r.gaussian_mutants;
  r.random_newcomers = std::min(std::max(0, kRandomNewcomers - generation / 10), left);
  r.crossover_children = left - r.random_newcomers;
  return r;
}

void IvakpourGa::complete_generation(std::vector<Scored> population) {
  // 1. Stop criteria.
  const int generation = completed_generations();  // index of the generation to breed
  if (history().back().best_so_far <= options_.fitness_limit) return stop("fitness_limit");
  if (generation >= kMinGenerations && stalled(history(), kStallWindow, kStallTolerance, 0.0)) {
    return stop("stall");
  }
  if (generation >= options_.generations) return stop("generations");

  // 2. Who is who in the next generation.
  const Roles r = roles(generation, options_.population_size);
  const int elites = r.elites;
  const int gaussian = r.gaussian_mutants;
  const int newcomers = r.random_newcomers;
  const int children = r.crossover_children;

  std::vector<double> fitness(population.size());
  for (std::size_t i = 0; i < fitness.size(); ++i) fitness[i] = population[i].fitness;
  const std::vector<std::size_t> order = ranking(fitness);
  const std::vector<double> weights = inverse_fitness_weights(fitness);

  std::vector<Scored> carried;
  for (int r = 0; r < elites; ++r)
    carried.push_back(population[order[static_cast<std::size_t>(r)]]);

  // 3. Fresh members in a fixed order: crossover children, Gaussian mutants, newcomers.
  std::vector<GeneVector> fresh;
  const auto parents =
      select_roulette(weights, static_cast<std::size_t>(2 * children + gaussian), engine_);
  for (int k = 0; k < children; ++k) {
    fresh.push_back(blend_crossover(population[parents[2 * static_cast<std::size_t>(k)]].genes,
                                    population[parents[2 * static_cast<std::size_t>(k) + 1]].genes,
                                    bounds_, engine_));
  }
  const double sigma = kInitialSigma / std::pow(kSigmaDivisor, generation);
  for (int k = 0; k < gaussian; ++k) {
    // Thesis: add the Gaussian step, then clip (not reflect) to the bounds.
    GeneVector mutant = population[parents[static_cast<std::size_t>(2 * children + k)]].genes;
    for (std::size_t i = 0; i < mutant.size(); ++i) {
      mutant[i] += sigma * (bounds_.upper[i] - bounds_.lower[i]) * standard_normal(engine_);
    }
    clip_into(mutant, bounds_);
    fresh.push_back(std::move(mutant));
  }
  for (int k = 0; k < newcomers; ++k) fresh.push_back(random_point(bounds_, engine_));
  begin_generation(std::move(carried), std::move(fresh));
}

void IvakpourGa::checkpoint_state(StateWriter& out) const {
  out.tag("ivakpour");
  out.put(engine_);
}

void IvakpourGa::restore_state(StateReader& in) {
  in.tag("ivakpour");
  in.get(engine_);
}

}  // namespace gripfarm
