#pragma once
// What a simulation run reports as it goes: its simulated clock, and the trace frames of the
// gripper's pose that `gripfarm eval --trace` and the report's drawings read. The bottom of the
// worker: every simulation file may include it, it includes none of them.

#include <functional>
#include <string>
#include <vector>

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

/// The simulated clock of one run: the ODE steps taken and the simulated time, advanced together
/// by tick() after each step. The time is kept per stage: the run's first stage starts at the
/// time the descent begins; the pull-out starts a stage of its own (start_stage), its steps
/// summed from zero and added to the time it began at, so its time and step count since its
/// start are exact.
class SimClock {
 public:
  /// A clock at `start_s` (s), no step taken.
  explicit SimClock(double start_s = 0) : since_stage_s_(start_s) {}

  /// One step of `dt_s` (s) taken.
  void tick(double dt_s) {
    ++steps_;
    since_stage_s_ += dt_s;
  }
  /// Starts a new stage now; time_s() goes on from here.
  void start_stage() {
    stage_start_s_ = time_s();
    since_stage_s_ = 0;
    stage_start_steps_ = steps_;
  }

  /// Steps taken since the clock started.
  long long steps() const { return steps_; }
  /// Steps taken since the current stage started.
  long long stage_steps() const { return steps_ - stage_start_steps_; }
  /// Simulated time now (s).
  double time_s() const { return stage_start_s_ + since_stage_s_; }

 private:
  long long steps_{0};
  long long stage_start_steps_{0};
  double stage_start_s_{0};
  double since_stage_s_{0};
};

}  // namespace gripfarm
