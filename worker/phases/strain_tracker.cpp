#include "worker/phases/strain_tracker.hpp"

namespace gripfarm {

void StrainTracker::observe(const GripperScene& scene, const MaterialSpec& m, const char* phase,
                            double t, double counted_up_to) {
  const auto [strain, side] = scene.max_joint_strain(m);
  if (strain.strain <= report.max_strain || strain.strain > counted_up_to) return;
  report = StrainReport{strain.strain, strain.strain * m.youngs_modulus_pa, phase, side,
                        strain.joint, t};
}

}  // namespace gripfarm
