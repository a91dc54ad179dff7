#pragma once
// The largest joint strain a run reaches, and where (docs/model.md, "Strain"): each phase
// tracks its own, and the run keeps the largest of its phases'.

#include <limits>

#include "common/eval_result.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"

namespace gripfarm {

/// Tracks the largest joint strain of a phase (or a run) and where it happened.
struct StrainTracker {
  StrainReport report;
  /// Reads the scene's largest strain now, at simulated time `t` (s); a strain above
  /// `counted_up_to` is not recorded (the pull's steps past the strain limit do not count).
  void observe(const GripperScene& scene, const MaterialSpec& m, const char* phase, double t,
               double counted_up_to = std::numeric_limits<double>::infinity());
  /// Takes a later phase's report if its strain is larger (on a tie, the earlier one stays, as
  /// observing both phases' steps in one tracker would keep it).
  void add(const StrainReport& later) {
    if (later.max_strain > report.max_strain) report = later;
  }
};

/// The grade of a largest strain beyond `limit`, in [0, 1) (0 within it).
inline double strain_grade(const StrainReport& report, double limit) {
  return violation_grade(report.max_strain - limit, limit);
}

}  // namespace gripfarm
