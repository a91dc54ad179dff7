#pragma once
// "fixed designs": not an optimiser but a given list of designs asked once each, so a list of
// evaluations (`gripfarm robustness`) runs through the farm like any run: the same workers,
// timeouts, journal, resume and progress output.

#include <cstddef>
#include <vector>

#include "coordinator/optimizers/generational_optimizer.hpp"

namespace gripfarm {

/// Asks `designs` in order, `batch` at a time (one GenerationRecord per batch, the last one
/// possibly shorter), each once even if equal to another (the coordinator's cache answers the
/// repeats); stops with reason "designs" after the last. Its state is the list position, so a
/// checkpoint restores only into one made with the same list.
class FixedDesigns final : public GenerationalOptimizer {
 public:
  /// Throws std::invalid_argument for an empty list, a design of another length than the first,
  /// or batch 0.
  FixedDesigns(std::vector<GeneVector> designs, std::size_t batch);

 private:
  void complete_generation(std::vector<Scored> population) override;
  void checkpoint_state(StateWriter& out) const override;
  void restore_state(StateReader& in) override;
  void begin_batch();

  std::vector<GeneVector> designs_;
  std::size_t batch_;
  std::size_t next_{0};  ///< first design not handed to a generation yet
};

}  // namespace gripfarm
