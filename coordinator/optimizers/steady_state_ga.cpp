#include "coordinator/optimizers/steady_state_ga.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <span>
#include <stdexcept>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/gene_bounds.hpp"
#include "coordinator/optimizers/selection.hpp"
#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

SteadyStateGa::SteadyStateGa(const GaOptions& options, const Bounds& bounds, std::uint64_t seed)
    : options_(options),
      bounds_(bounds),
      crossover_(crossover_kind(options.crossover)),
      mutation_(mutation_kind(options.mutation)),
      budget_(options.max_evaluations > 0
                  ? options.max_evaluations
                  : static_cast<long long>(options.population_size) * options.generations),
      engine_(seed),
      best_fitness_(std::numeric_limits<double>::infinity()) {
  check_ga_options(options);
  check_bounds(bounds_);
  init_ = initial_range(options_, bounds_);
}

std::vector<Individual> SteadyStateGa::ask(std::size_t max_count) {
  std::vector<Individual> out;
  while (!done() && out.size() < max_count && static_cast<long long>(next_id_) < budget_) {
    const bool initial =
        next_id_ < static_cast<std::uint64_t>(options_.population_size) || population_.empty();
    Pending pending = initial ? Pending{random_point(init_, engine_), std::nullopt} : breed();
    out.push_back(Individual{next_id_, pending.genes});
    outstanding_.emplace(next_id_, std::move(pending));
    ++next_id_;
  }
  return out;
}

SteadyStateGa::Pending SteadyStateGa::breed() {
  const std::span<const double> fitness(population_fitness_);
  const int size = options_.tournament_size;
  if (uniform01(engine_) < options_.crossover_fraction) {
    const Scored& a = population_[select_tournament(fitness, size, engine_)];
    const Scored& b = population_[select_tournament(fitness, size, engine_)];
    return Pending{crossover(crossover_, a.genes, b.genes, bounds_, engine_), std::nullopt};
  }
  const Scored& parent = population_[select_tournament(fitness, size, engine_)];
  if (mutation_ == MutationKind::kGaussian) {
    // MATLAB's shrinking sigma, with progress measured in evaluations instead of generations.
    const double progress = static_cast<double>(next_id_) / static_cast<double>(budget_);
    const double sigma =
        std::max(0.0, options_.mutation_scale * (1.0 - options_.mutation_shrink * progress));
    return Pending{gaussian_mutation(parent.genes, sigma, bounds_, engine_), parent.fitness};
  }
  return Pending{adaptive_feasible_mutation(parent.genes, step_.length(), bounds_, engine_),
                 parent.fitness};
}

void SteadyStateGa::tell(std::uint64_t id, double fitness) {
  const auto it = outstanding_.find(id);
  if (it == outstanding_.end()) {
    throw std::invalid_argument("tell: id " + std::to_string(id) +
                                " is not an individual awaiting its result");
  }
  if (!std::isfinite(fitness)) {
    throw std::invalid_argument("tell: id " + std::to_string(id) + " has non-finite fitness");
  }
  Pending pending = std::move(it->second);
  outstanding_.erase(it);
  ++evaluations_;
  if (fitness < best_fitness_) {
    best_fitness_ = fitness;
    best_genes_ = pending.genes;
  }
  if (pending.parent_fitness) {
    ++window_mutants_;
    if (fitness < *pending.parent_fitness) ++window_successes_;
  }

  // Insert: fill up, then replace the worst (the last of equal worsts) if strictly better.
  if (population_.size() < static_cast<std::size_t>(options_.population_size)) {
    population_.push_back(Scored{std::move(pending.genes), fitness});
    population_fitness_.push_back(fitness);
  } else {
    std::size_t worst = 0;
    for (std::size_t i = 1; i < population_fitness_.size(); ++i) {
      if (population_fitness_[i] >= population_fitness_[worst]) worst = i;
    }
    if (fitness < population_fitness_[worst]) {
      population_[worst] = Scored{std::move(pending.genes), fitness};
      population_fitness_[worst] = fitness;
    }
  }

  if (done()) return;  // a late result after the stop: kept, but no more records
  window_.push_back(fitness);
  const bool limit = best_fitness_ <= options_.fitness_limit;
  const bool budget_used = evaluations_ >= budget_;
  if (window_.size() >= static_cast<std::size_t>(options_.population_size) ||
      ((limit || budget_used) && !window_.empty())) {
    close_window();
  }
  if (limit) {
    stop_reason_ = "fitness_limit";
  } else if (budget_used) {
    stop_reason_ = "max_evaluations";
  }
}

void SteadyStateGa::close_window() {
  GenerationRecord record;
  record.generation = static_cast<int>(history_.size());
  record.best_fitness = *std::min_element(window_.begin(), window_.end());
  record.worst_fitness = *std::max_element(window_.begin(), window_.end());
  record.mean_fitness =
      std::accumulate(window_.begin(), window_.end(), 0.0) / static_cast<double>(window_.size());
  record.best_genes = best_genes_;
  record.best_so_far = best_fitness_;
  record.evaluations = evaluations_;
  history_.push_back(std::move(record));
  step_.update(window_successes_, window_mutants_);
  window_.clear();
  window_successes_ = 0;
  window_mutants_ = 0;
}

std::vector<Individual> SteadyStateGa::outstanding() const {
  std::vector<Individual> out;
  for (const auto& [id, pending] : outstanding_) out.push_back(Individual{id, pending.genes});
  return out;
}

void SteadyStateGa::checkpoint(StateWriter& out) const {
  out.tag("steady_state");
  out.put(engine_);
  out.put(step_.length());
  out.put_uint(next_id_);
  out.put_uint(outstanding_.size());
  for (const auto& [id, pending] : outstanding_) {
    out.put_uint(id);
    out.put(pending.genes);
    out.put(pending.parent_fitness);
  }
  out.put_uint(population_.size());
  for (const Scored& s : population_) {
    out.put(s.genes);
    out.put(s.fitness);
  }
  out.put_int(evaluations_);
  out.put(window_);
  out.put_int(window_successes_);
  out.put_int(window_mutants_);
  out.put(best_fitness_);
  out.put(best_genes_);
  out.put_string(stop_reason_);
  out.put(history_);
}

void SteadyStateGa::restore(StateReader& in) {
  in.tag("steady_state");
  in.get(engine_);
  step_.set_length(in.get_double());
  next_id_ = in.get_uint();
  outstanding_.clear();
  for (std::size_t i = 0, n = in.get_size(); i < n; ++i) {
    const std::uint64_t id = in.get_uint();
    Pending pending;
    pending.genes = in.get_vector();
    pending.parent_fitness = in.get_optional();
    outstanding_.emplace(id, std::move(pending));
  }
  population_.resize(in.get_size());
  population_fitness_.clear();
  for (Scored& s : population_) {
    s.genes = in.get_vector();
    s.fitness = in.get_double();
    population_fitness_.push_back(s.fitness);
  }
  evaluations_ = in.get_int();
  window_ = in.get_vector();
  window_successes_ = static_cast<int>(in.get_int());
  window_mutants_ = static_cast<int>(in.get_int());
  best_fitness_ = in.get_double();
  best_genes_ = in.get_vector();
  stop_reason_ = in.get_string();
  history_ = in.get_history();
}

}  // namespace gripfarm
