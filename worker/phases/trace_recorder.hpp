#pragma once
// Records a run's trace frames (worker/trace.hpp) as its phases step: every `every` steps, each
// phase's closing frame, and in the pull-out each phase's first step.

#include <string>

#include "worker/gripper_scene.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

class TraceRecorder {
 public:
  /// Frames go to `sink` (may be empty: nothing is recorded), which must outlive the recorder;
  /// `l1_mm` and `w1_mm` are the middle element's length and width, which the frames draw.
  TraceRecorder(const TraceSink& sink, int every, double l1_mm, double w1_mm)
      : sink_(sink), every_(every), l1_mm_(l1_mm), w1_mm_(w1_mm) {}
  TraceRecorder(TraceSink&& temporary, int every, double l1_mm, double w1_mm) = delete;

  /// A frame of the scene now, unless one was recorded at this simulated time already (a
  /// phase's closing frame must not repeat its last step's).
  void record(const GripperScene& scene, const SimClock& clock, const char* phase);
  /// After a step: a frame on every `every`-th step of the clock's stage.
  void after_step(const GripperScene& scene, const SimClock& clock, const char* phase);
  /// After a step of the pull-out: as after_step, and on the first step of each phase, so a
  /// coarse --trace-every still shows each phase.
  void after_pullout_step(const GripperScene& scene, const SimClock& clock, const char* phase);

 private:
  const TraceSink& sink_;
  int every_;
  double l1_mm_, w1_mm_;
  double last_recorded_s_{-1};
  std::string last_pullout_phase_;
};

}  // namespace gripfarm
