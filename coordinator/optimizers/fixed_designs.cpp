#include "coordinator/optimizers/fixed_designs.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "coordinator/optimizers/state_io.hpp"

namespace gripfarm {

FixedDesigns::FixedDesigns(std::vector<GeneVector> designs, std::size_t batch)
    : designs_(std::move(designs)), batch_(batch) {
  if (designs_.empty()) throw std::invalid_argument("fixed designs: the list is empty");
  if (batch_ == 0) throw std::invalid_argument("fixed designs: batch must be >= 1");
  for (std::size_t i = 1; i < designs_.size(); ++i) {
    if (designs_[i].size() != designs_[0].size()) {
      throw std::invalid_argument("fixed designs: design " + std::to_string(i) + " has " +
                                  std::to_string(designs_[i].size()) + " genes, design 0 has " +
                                  std::to_string(designs_[0].size()));
    }
  }
  begin_batch();
}

void FixedDesigns::begin_batch() {
  const std::size_t end = std::min(designs_.size(), next_ + batch_);
  std::vector<GeneVector> fresh(designs_.begin() + static_cast<std::ptrdiff_t>(next_),
                                designs_.begin() + static_cast<std::ptrdiff_t>(end));
  next_ = end;
  begin_generation({}, std::move(fresh));
}

void FixedDesigns::complete_generation(std::vector<Scored>) {
  if (next_ >= designs_.size()) return stop("designs");
  begin_batch();
}

void FixedDesigns::checkpoint_state(StateWriter& out) const {
  out.tag("fixed_designs");
  out.put_uint(designs_.size());
  out.put_uint(next_);
}

void FixedDesigns::restore_state(StateReader& in) {
  in.tag("fixed_designs");
  if (in.get_size() != designs_.size())
    throw std::runtime_error("optimiser state: written for another list of designs");
  next_ = in.get_size();
  if (next_ > designs_.size())
    throw std::runtime_error("optimiser state: list position out of range");
}

}  // namespace gripfarm
