#pragma once
// The ask/tell interface every optimiser implements. The coordinator asks for individuals,
// dispatches them, and tells fitness back keyed by id, so arrival order never matters.

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/bounds.hpp"
#include "common/ga_options.hpp"

namespace gripfarm {

using GeneVector = std::vector<double>;

class StateWriter;  // coordinator/optimizers/state_io.hpp
class StateReader;

struct Individual {
  std::uint64_t id{0};  ///< unique per run, increasing in ask order
  GeneVector genes;
};

/// One completed generation (steady-state and random search: one per population_size results).
struct GenerationRecord {
  int generation{0};
  double best_fitness{std::numeric_limits<double>::infinity()};  ///< best of this generation
  double mean_fitness{0};
  double worst_fitness{0};
  GeneVector best_genes;  ///< best found so far (over all generations)
  double best_so_far{std::numeric_limits<double>::infinity()};
  long long evaluations{0};  ///< results told so far, cumulative
};

class Optimizer {
 public:
  virtual ~Optimizer() = default;

  /// Up to `max_count` new individuals ready for evaluation now; empty while the optimiser waits
  /// for results (generational) or when done. Never returns the same id twice.
  virtual std::vector<Individual> ask(std::size_t max_count) = 0;
  /// The fitness (minimised) of an individual returned by ask(). Throws std::invalid_argument for
  /// an unknown or already-told id.
  virtual void tell(std::uint64_t id, double fitness) = 0;

  virtual bool done() const = 0;
  /// Why the run stopped ("generations", "fitness_limit", "stall", "max_evaluations"); "" if
  /// running.
  virtual std::string stop_reason() const = 0;
  virtual double best_fitness() const = 0;
  virtual GeneVector best_genes() const = 0;
  virtual const std::vector<GenerationRecord>& history() const = 0;

  /// Individuals asked but not yet told, in ask order (what a restored optimiser still waits for).
  virtual std::vector<Individual> outstanding() const = 0;
  /// Writes the whole mutable state (engine included), exact to the bit: restore() of it into an
  /// optimiser made with the same options, bounds and seed continues exactly as this one would.
  virtual void checkpoint(StateWriter& out) const = 0;
  /// Replaces the state by one checkpoint() wrote. Throws std::runtime_error for a state that
  /// does not fit (another algorithm, dimension or population), leaving this optimiser unusable.
  virtual void restore(StateReader& in) = 0;
};

/// Builds the optimiser named by options.algorithm. Deterministic for a given seed and given
/// fitness values, whatever order they are told in (steady_state: in the order told).
std::unique_ptr<Optimizer> make_optimizer(const GaOptions& options, const Bounds& bounds,
                                          std::uint64_t seed);

}  // namespace gripfarm
