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
  for (Ahead& a : ahead_) {
    while (out.size() < max_count && a.handed_out < a.fresh.size()) {
      out.push_back(Individual{a.first_id + a.handed_out, a.fresh[a.handed_out]});
      ++a.handed_out;
    }
  }
  return out;
}

void GenerationalOptimizer::tell(std::uint64_t id, double fitness) {
  std::optional<double>* slot = nullptr;
  std::size_t* told = &told_;
  if (id >= first_id_ && id < first_id_ + handed_out_ && id - first_id_ < fresh_fitness_.size()) {
    slot = &fresh_fitness_[id - first_id_];
  }
  for (Ahead& a : ahead_) {
    if (id >= a.first_id && id < a.first_id + a.handed_out) {
      slot = &a.fitness[id - a.first_id];
      told = &a.told;
    }
  }
  if (slot == nullptr) {
    throw std::invalid_argument("tell: id " + std::to_string(id) +
                                " is not an individual awaiting its result");
  }
  if (*slot) throw std::invalid_argument("tell: id " + std::to_string(id) + " was already told");
  if (!std::isfinite(fitness)) {
    throw std::invalid_argument("tell: id " + std::to_string(id) + " has non-finite fitness");
  }
  *slot = fitness;
  ++*told;
  ++evaluations_;
  // A generation begun ahead may be complete already: it is finished right after the one before.
  while (!done() && !fresh_.empty() && told_ == fresh_.size()) finish_generation();
}

std::vector<Individual> GenerationalOptimizer::outstanding() const {
  std::vector<Individual> out;
  for (std::size_t i = 0; i < handed_out_ && i < fresh_fitness_.size(); ++i) {  // none once done
    if (!fresh_fitness_[i]) out.push_back(Individual{first_id_ + i, fresh_[i]});
  }
  for (const Ahead& a : ahead_) {
    for (std::size_t i = 0; i < a.handed_out; ++i) {
      if (!a.fitness[i]) out.push_back(Individual{a.first_id + i, a.fresh[i]});
    }
  }
  return out;
}

long long GenerationalOptimizer::untold() const {
  // fresh_ is empty between a generation's end and the next one's begin (told_ is then stale).
  auto count = fresh_.empty() ? 0LL : static_cast<long long>(fresh_.size() - told_);
  for (const Ahead& a : ahead_) count += static_cast<long long>(a.fresh.size() - a.told);
  return count;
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
  if (asks_ahead()) {
    out.put_uint(ahead_.size());
    for (const Ahead& a : ahead_) {
      out.put_uint(a.carried.size());
      for (const Scored& s : a.carried) {
        out.put(s.genes);
        out.put(s.fitness);
      }
      out.put_uint(a.fresh.size());
      for (std::size_t i = 0; i < a.fresh.size(); ++i) {
        out.put(a.fresh[i]);
        out.put(a.fitness[i]);
      }
      out.put_uint(a.first_id);
      out.put_uint(a.handed_out);
      out.put_uint(a.told);
    }
  }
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
  ahead_.clear();
  if (asks_ahead()) {
    // Generations begun ahead follow the current one id for id and are handed out after it.
    std::uint64_t expected_id = first_id_ + fresh_.size();
    bool all_handed_out = handed_out_ == fresh_.size();
    ahead_.resize(in.get_size());
    for (Ahead& a : ahead_) {
      a.carried.resize(in.get_size());
      for (Scored& s : a.carried) {
        s.genes = in.get_vector();
        s.fitness = in.get_double();
      }
      a.fresh.resize(in.get_size());
      a.fitness.resize(a.fresh.size());
      std::size_t told = 0;
      for (std::size_t i = 0; i < a.fresh.size(); ++i) {
        a.fresh[i] = in.get_vector();
        a.fitness[i] = in.get_optional();
        told += a.fitness[i] ? 1 : 0;
      }
      a.first_id = in.get_uint();
      a.handed_out = in.get_size();
      a.told = in.get_size();
      if (a.fresh.empty() || a.first_id != expected_id || a.handed_out > a.fresh.size() ||
          a.told != told || a.told > a.handed_out || (a.handed_out > 0 && !all_handed_out)) {
        throw std::runtime_error("optimiser state: a generation begun ahead is out of order");
      }
      expected_id += a.fresh.size();
      all_handed_out = a.handed_out == a.fresh.size();
    }
    if (!ahead_.empty() && expected_id != next_id_) {
      throw std::runtime_error("optimiser state: generations begun ahead do not end at the next id");
    }
  }
  restore_state(in);
}

double GenerationalOptimizer::best_fitness() const {
  return best_fitness_.value_or(std::numeric_limits<double>::infinity());
}

void GenerationalOptimizer::begin_generation(std::vector<Scored> carried,
                                             std::vector<GeneVector> fresh) {
  if (fresh.empty()) throw std::logic_error("begin_generation: a generation needs new members");
  if (!fresh_.empty()) {
    if (!asks_ahead()) throw std::logic_error("begin_generation: the current one is still out");
    Ahead a{std::move(carried), std::move(fresh), {}, next_id_, 0, 0};
    a.fitness.assign(a.fresh.size(), std::nullopt);
    next_id_ += a.fresh.size();
    ahead_.push_back(std::move(a));
    return;
  }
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
  promote_ahead();  // before complete_generation(), which begins generations behind it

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
  if (done()) {  // nothing is awaited any more, also not what was begun ahead
    fresh_.clear();
    fresh_fitness_.clear();
    ahead_.clear();
  } else if (fresh_.empty()) {
    throw std::logic_error("complete_generation: neither stopped nor began a generation");
  }
}

void GenerationalOptimizer::promote_ahead() {
  if (ahead_.empty()) return;
  Ahead& a = ahead_.front();
  carried_ = std::move(a.carried);
  fresh_ = std::move(a.fresh);
  fresh_fitness_ = std::move(a.fitness);
  first_id_ = a.first_id;
  handed_out_ = a.handed_out;
  told_ = a.told;
  ahead_.erase(ahead_.begin());
}

}  // namespace gripfarm
