#include "worker/simulate.hpp"
// TEMPORARY placeholder until the ODE model lands.
namespace gripfarm {
EvalResult simulate_gripper(const Scenario& s, const Genes&, const TraceSink&, int) {
  return penalty_result(Reason::kUnstable, s.penalties.unstable, s.lift_threshold);
}
}  // namespace gripfarm
