#include "coordinator/optimizers/drive.hpp"

#include <stdexcept>

namespace gripfarm {

long long drive(Optimizer& optimizer, const Objective& objective, std::size_t batch) {
  long long evaluations = 0;
  while (!optimizer.done()) {
    const std::vector<Individual> individuals = optimizer.ask(batch);
    if (individuals.empty()) {
      if (optimizer.done()) break;
      throw std::logic_error("drive: the optimiser is waiting although every result was told");
    }
    for (const Individual& individual : individuals) {
      optimizer.tell(individual.id, objective(individual.genes));
      ++evaluations;
    }
  }
  return evaluations;
}

}  // namespace gripfarm
