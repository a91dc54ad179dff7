#include "worker/phases/trace_recorder.hpp"

namespace gripfarm {

void TraceRecorder::record(const GripperScene& scene, const SimClock& clock, const char* phase) {
  const double time_s = clock.time_s();
  if (!sink_ || time_s == last_recorded_s_) return;
  last_recorded_s_ = time_s;
  sink_(scene.frame(time_s, phase, l1_mm_, w1_mm_));
}

void TraceRecorder::after_step(const GripperScene& scene, const SimClock& clock,
                               const char* phase) {
  if (clock.stage_steps() % every_ == 0) record(scene, clock, phase);
}

void TraceRecorder::after_pullout_step(const GripperScene& scene, const SimClock& clock,
                                       const char* phase) {
  if (clock.stage_steps() % every_ == 0 || last_pullout_phase_ != phase) record(scene, clock, phase);
  last_pullout_phase_ = phase;
}

}  // namespace gripfarm
