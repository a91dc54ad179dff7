#include "coordinator/optimizers/generational_optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "coordinator/optimizers/state_io.hpp"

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
  if (id < first_id_ || id >= first_id_ + handed_out_ || id - first_id_ >= fresh_fitness_.size()) {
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

std::vector<Individual> GenerationalOptimizer::outstanding() const {
  std::vector<Individual> out;
  for (std::size_t i = 0; i < handed_out_ && i < fresh_fitness_.size(); ++i) {  // none once done
    if (!fresh_fitness_[i]) out.push_back(Individual{first_id_ + i, fresh_[i]});
  }
  return out;
}

void GenerationalOptimizer::checkpoint(StateWriter& out) const {
  out.tag("generational");
  out.put_uint(carried_.size());
  for (const Scored& s : carried_) {
    out.put(s.genes);
    out.put(s.fitness);
  }
  out.put_uint(fresh_.size());
  for (std::size_t i = 0; i < fresh_.size(); ++i) {
    out.put(fresh_[i]);
    out.put(fresh_fitness_[i]);
  }
  out.put_uint(first_id_);
  out.put_uint(next_id_);
  out.put_uint(handed_out_);
  out.put_uint(told_);
  out.put_int(evaluations_);
  out.put_string(stop_reason_);
  out.put(history_);
  out.put(best_genes_);
  out.put(best_fitness_);
  checkpoint_state(out);
}

void GenerationalOptimizer::restore(StateReader& in) {
  in.tag("generational");
  carried_.resize(in.get_size());
  for (Scored& s : carried_) {
    s.genes = in.get_vector();
    s.fitness = in.get_double();
  }
  fresh_.resize(in.get_size());
  fresh_fitness_.resize(fresh_.size());
  for (std::size_t i = 0; i < fresh_.size(); ++i) {
    fresh_[i] = in.get_vector();
    fresh_fitness_[i] = in.get_optional();
  }
  first_id_ = in.get_uint();
  next_id_ = in.get_uint();
  handed_out_ = in.get_size();
  told_ = in.get_size();
  if ((!fresh_.empty() && handed_out_ > fresh_.size()) || told_ > handed_out_) {
    throw std::runtime_error("optimiser state: generation counters out of range");
  }
  evaluations_ = in.get_int();
  stop_reason_ = in.get_string();
  history_ = in.get_history();
  best_genes_ = in.get_vector();
  best_fitness_ = in.get_optional();
  restore_state(in);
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
