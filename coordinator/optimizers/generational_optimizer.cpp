#include "coordinator/optimizers/generational_optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace gripfarm {

std::vector<Individual> GenerationalOptimizer::ask(std::size_t max_count) {
  std::vector<Individual> out;
  if (done()) return out;
  while (out.size() < max_count && handed_out_ < fresh_.size()) {
    out.push_back(Individual{first_id_ + handed_out_, fresh_[handed_out_]});
    ++handed_out_;
  }
  return out;
}

void GenerationalOptimizer::tell(std::uint64_t id, double fitness) {
  if (id < first_id_ || id >= first_id_ + handed_out_) {
    throw std::invalid_argument("tell: id " + std::to_string(id) +
                                " is not an individual awaiting its result");
  }
  auto& slot = fresh_fitness_[id - first_id_];
  if (slot) throw std::invalid_argument("tell: id " + std::to_string(id) + " was already told");
  if (!std::isfinite(fitness)) {
    throw std::invalid_argument("tell: id " + std::to_string(id) + " has non-finite fitness");
  }
  slot = fitness;
  ++told_;
  ++evaluations_;
  if (told_ == fresh_.size()) finish_generation();
}

double GenerationalOptimizer::best_fitness() const {
  return best_fitness_.value_or(std::numeric_limits<double>::infinity());
}

void GenerationalOptimizer::begin_generation(std::vector<Scored> carried,
                                             std::vector<GeneVector> fresh) {
  if (fresh.empty()) throw std::logic_error("begin_generation: a generation needs new members");
  carried_ = std::move(carried);
  fresh_ = std::move(fresh);
  fresh_fitness_.assign(fresh_.size(), std::nullopt);
  first_id_ = next_id_;
  next_id_ += fresh_.size();
  handed_out_ = 0;
  told_ = 0;
}

void GenerationalOptimizer::finish_generation() {
  std::vector<Scored> population = std::move(carried_);
  for (std::size_t i = 0; i < fresh_.size(); ++i) {
    population.push_back(Scored{std::move(fresh_[i]), *fresh_fitness_[i]});
  }
  fresh_.clear();
  fresh_fitness_.clear();

  GenerationRecord record;
  record.generation = completed_generations();
  record.worst_fitness = -std::numeric_limits<double>::infinity();
  double sum = 0;
  const Scored* best = nullptr;
  for (const Scored& s : population) {
    if (!best || s.fitness < best->fitness) best = &s;
    record.worst_fitness = std::max(record.worst_fitness, s.fitness);
    sum += s.fitness;
  }
  record.best_fitness = best->fitness;
  record.mean_fitness = sum / static_cast<double>(population.size());
  if (!best_fitness_ || best->fitness < *best_fitness_) {
    best_fitness_ = best->fitness;
    best_genes_ = best->genes;
  }
  record.best_so_far = *best_fitness_;
  record.best_genes = best_genes_;
  record.evaluations = evaluations_;
  history_.push_back(std::move(record));

  complete_generation(std::move(population));
  if (!done() && fresh_.empty()) {
    throw std::logic_error("complete_generation: neither stopped nor began a generation");
  }
}

}  // namespace gripfarm
