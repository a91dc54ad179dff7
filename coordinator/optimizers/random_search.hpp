#pragma once
// "random": uniform random search, the baseline the thesis compared its GAs with.

#include "coordinator/optimizers/generational_optimizer.hpp"
#include "coordinator/optimizers/random_draws.hpp"

namespace gripfarm {

/// Draws uniformly in the initial range (default: the bounds), in batches of population_size
/// (the last batch cut to the budget); one GenerationRecord per batch. Budget: max_evaluations,
/// or population_size · generations when that is 0 ("max_evaluations"); also stops when
/// best ≤ fitness_limit after a batch ("fitness_limit").
class RandomSearch final : public GenerationalOptimizer {
 public:
  /// Throws std::invalid_argument for invalid options or bounds.
  RandomSearch(const GaOptions& options, const Bounds& bounds, std::uint64_t seed);

 private:
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;
  void begin_batch();

  GaOptions options_;
  Bounds range_;
  long long budget_;
  Engine engine_;
};

}  // namespace gripfarm
