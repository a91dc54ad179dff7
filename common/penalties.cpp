#include "common/penalties.hpp"

#include <stdexcept>

namespace gripfarm {

EvalResult penalty_for(const Scenario& scenario, Reason reason) {
  switch (reason) {
    case Reason::kTimeout:
    case Reason::kLost:
      return penalty_result(reason, scenario.penalties.timeout);
    case Reason::kCrashed:
      return penalty_result(reason, scenario.penalties.crashed);
    default:
      throw std::invalid_argument("penalty_for: reason '" + reason_code(reason) +
                                  "' is not a process failure (timeout, lost, crashed)");
  }
}

}  // namespace gripfarm
