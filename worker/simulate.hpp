#pragma once
// The gripper simulation: pre-checks, the ODE descent over the object and the hold, the
// post-checks and the thesis' force-closure figure, then the pull-out and the fitness of the
// scenario's kind (docs/model.md).

#include <functional>
#include <string>

#include "common/eval_result.hpp"
#include "common/genes.hpp"
#include "common/scenario.hpp"

namespace gripfarm {

/// One recorded frame of the gripper: time and each element's centre and angle.
struct TraceFrame {
  double time_s{0};
  std::string phase;  ///< "descent" | "hold" | "lift" | "pull"
  /// The object's pose relative to where it stands at rest (it moves only in the pull-out).
  double object_dx_mm{0}, object_dy_mm{0}, object_angle_deg{0};
  double load_n{0};  ///< the upward force the gripper exerts on the object (once it is free)
  double max_contact_n{0};  ///< the largest normal force of any object contact in this step
  struct Element {
    std::string side;  ///< "left" | "right" | "middle"
    int index{0};      ///< along the chain from the middle element outwards
    double x_mm{0}, y_mm{0}, angle_deg{0}, length_mm{0}, width_mm{0};
  };
  std::vector<Element> elements;
};

/// Called with frames during the simulation (every `trace_every` steps); may be empty.
using TraceSink = std::function<void(const TraceFrame&)>;

/// Simulates one design. Never throws for an unbuildable or unstable design (penalised result).
EvalResult simulate_gripper(const Scenario& scenario, const Genes& genes,
                            const TraceSink& trace = {}, int trace_every = 10);

}  // namespace gripfarm
