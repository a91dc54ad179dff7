#include "coordinator/optimizers/random_search.hpp"

#include <algorithm>

#include "coordinator/optimizers/check_options.hpp"
#include "coordinator/optimizers/gene_bounds.hpp"
#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

RandomSearch::RandomSearch(const GaOptions& options, const Bounds& bounds, std::uint64_t seed)
    : options_(options),
      budget_(options.max_evaluations > 0
                  ? options.max_evaluations
                  : static_cast<long long>(options.population_size) * options.generations),
      engine_(seed) {
  check_ga_options(options);
  check_bounds(bounds);
  range_ = initial_range(options_, bounds);
  begin_batch();
}

void RandomSearch::begin_batch() {
  const long long size = std::min<long long>(options_.population_size, budget_ - evaluations());
  std::vector<GeneVector> batch(static_cast<std::size_t>(size));
  for (auto& genes : batch) genes = random_point(range_, engine_);
  begin_generation({}, std::move(batch));
}

void RandomSearch::complete_generation(std::vector<Scored>) {
  if (history().back().best_so_far <= options_.fitness_limit) return stop("fitness_limit");
  if (evaluations() >= budget_) return stop("max_evaluations");
  begin_batch();
}

void RandomSearch::checkpoint_state(StateWriter& out) const {
  out.tag("random");
  out.put(engine_);
}

void RandomSearch::restore_state(StateReader& in) {
  in.tag("random");
  in.get(engine_);
}

}  // namespace gripfarm
