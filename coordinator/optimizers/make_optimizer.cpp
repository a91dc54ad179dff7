#include "coordinator/optimizer.hpp"
#include <stdexcept>
// TEMPORARY placeholder until the optimisers land.
namespace gripfarm {
std::unique_ptr<Optimizer> make_optimizer(const GaOptions& o, const Bounds&, std::uint64_t) {
  throw std::invalid_argument("ga.algorithm = " + o.algorithm + ": not implemented yet");
}
}  // namespace gripfarm
