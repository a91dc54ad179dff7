// Every numeric scenario key's range, the one place they are written down (docs/scenario.md).

#include <stdexcept>
#include <string>

#include "common/scenario_reading.hpp"

namespace gripfarm {

namespace {

constexpr KeyRange kKeyRanges[] = {
    {"timeout_s", {1e-3, 86400, "s"}},
    {"lift_threshold", {0, 1e6, ""}},
    {"lift_safety", {0, 1e6, ""}},
    {"fault.hang_probability", {0, 1, ""}},
    {"fault.crash_probability", {0, 1, ""}},
    {"robustness.deviations.l1", {0, 100, "mm"}},
    {"robustness.deviations.w1", {0, 100, "mm"}},
    {"robustness.deviations.l2", {0, 100, "mm"}},
    {"robustness.deviations.w2", {0, 100, "mm"}},
    {"robustness.deviations.l3", {0, 100, "mm"}},
    {"robustness.deviations.w3", {0, 100, "mm"}},
    {"robustness.deviations.alpha", {0, 90, "deg"}},
    {"robustness.deviations.beta", {0, 90, "deg"}},
    {"robustness.relative_pct.l1", {0, 100, "%"}},
    {"robustness.relative_pct.w1", {0, 100, "%"}},
    {"robustness.relative_pct.l2", {0, 100, "%"}},
    {"robustness.relative_pct.w2", {0, 100, "%"}},
    {"robustness.relative_pct.l3", {0, 100, "%"}},
    {"robustness.relative_pct.w3", {0, 100, "%"}},
    {"robustness.relative_pct.alpha", {0, 100, "%"}},
    {"robustness.relative_pct.beta", {0, 100, "%"}},
    {"object.mass_g", {0.01, 1e4, "g"}},
    {"object.mu", {0, 10, ""}},
    {"object.table_mu", {0, 10, ""}},
    {"object.radius_mm", {1, 500, "mm"}},
    {"object.height_mm", {1, 500, "mm"}},
    {"object.half_angle_deg", {1, 89, "deg"}},
    {"object.width_mm", {1, 1000, "mm"}},
    {"object.edge_radius_mm", {0, 250, "mm"}},
    {"object.points_mm", {-500, 500, "mm"}},
    {"object.offset_mm", {-100, 100, "mm"}},
    {"penalties.not_robust", {0, 1e6, ""}},
    {"robust.variants", {0, 4096, ""}},
    {"robust.quantile", {0, 0.5, ""}},
    {"robust.build_scale", {0, 2, ""}},
    {"robust.offset_mm", {0, 50, "mm"}},
    {"robust.size_pct", {0, 50, "%"}},
    {"robust.mass_pct", {0, 90, "%"}},
    {"robust.mu_pct", {0, 90, "%"}},
    {"robust.youngs_pct", {0, 90, "%"}},
    {"environment.pos_ground_mm", {1, 2000, "mm"}},
    {"environment.descent_mm", {0.1, 1990, "mm"}},
    {"environment.speed_mm_s", {0.01, 1000, "mm/s"}},
    {"environment.gravity_m_s2", {0, 100, "m/s^2"}},
    {"environment.max_push_n", {1e-3, 1e6, "N"}},
    {"material.youngs_modulus_pa", {1e4, 1e11, "Pa"}},
    {"material.density_kg_m3", {10, 1e5, "kg/m^3"}},
    {"material.thickness_mm", {0.1, 100, "mm"}},
    {"material.damping", {0, 10, "N*m*s/rad"}},
    {"material.max_strain", {1e-6, 10, ""}},
    {"elements.upper", {1, 99, ""}},
    {"elements.vertical", {1, 99, ""}},
    {"elements.tip", {1, 99, ""}},
    {"contact.stiffness_n_m", {1, 1e9, "N/m"}},
    {"contact.damping_n_s_m", {0, 1e6, "N*s/m"}},
    {"contact.points_per_tip", {1, 1000, ""}},
    {"contact.margin_mm", {0, 1, "mm"}},
    {"simulation.time_step_s", {1e-6, 0.1, "s"}},
    {"simulation.settle_s", {0, 3600, "s"}},
    {"simulation.settle_step_factor", {1, 1000, ""}},
    {"simulation.rest_speed_mm_s", {1e-6, 1000, "mm/s"}},
    {"simulation.approach_clearance_mm", {0, 1e4, "mm"}},
    {"pullout.lift_mm", {0.01, 1000, "mm"}},
    {"pullout.max_lift_mm", {0.01, 1000, "mm"}},
    {"pullout.speed_mm_s", {0.01, 1e4, "mm/s"}},
    {"pullout.pull_speed_mm_s", {0.01, 1e4, "mm/s"}},
    {"pullout.slip_mm", {0.01, 1000, "mm"}},
    {"pullout.travel_mm", {0.01, 1e4, "mm"}},
    {"pullout.joint_damping", {0, 1000, "N*m*s/rad"}},
    {"build.min_gap_mm", {0, 100, "mm"}},
    {"build.max_fold_share", {0.05, 1, ""}},
    {"build.layers", {1, 1000, ""}},
    {"build.temperature_c", {60, 300, "°C"}},
    {"build.speed_mm_s", {0.01, 100, "mm/s"}},
    {"penalties.tip_crossing", {0, 1e6, ""}},
    {"penalties.upper_edge_hit", {0, 1e6, ""}},
    {"penalties.beam_crossing", {0, 1e6, ""}},
    {"penalties.tips_crossing", {0, 1e6, ""}},
    {"penalties.not_low_enough", {0, 1e6, ""}},
    {"penalties.no_contact", {0, 1e6, ""}},
    {"penalties.hits_ground", {0, 1e6, ""}},
    {"penalties.ground_force_limit_n", {0, 1e6, "N"}},
    {"penalties.timeout", {0, 1e6, ""}},
    {"penalties.crashed", {0, 1e6, ""}},
    {"penalties.unstable", {0, 1e6, ""}},
    {"penalties.no_grip", {0, 1e6, ""}},
    {"penalties.low_enough_depth_mm", {0, 1000, "mm"}},
    {"penalties.tip_gap", {0, 1e6, ""}},
    {"penalties.folded", {0, 1e6, ""}},
    {"penalties.starts_inside", {0, 1e6, ""}},
    {"penalties.push_limit", {0, 1e6, ""}},
    {"penalties.overstrained", {0, 1e6, ""}},
    {"penalties.object_pushed", {0, 1e6, ""}},
    {"penalties.object_shift_mm", {0, 1000, "mm"}},
    {"penalties.object_tilt_deg", {0, 180, "deg"}},
    {"synthetic.mean_sleep_s", {0, 3600, "s"}},
    {"synthetic.pareto_shape", {1.01, 100, ""}},
};

}  // namespace

std::span<const KeyRange> scenario_key_ranges() { return kKeyRanges; }

namespace scenario_reading {

const PhysicalRange& range_of(const std::string& dotted_key) {
  // objects[i].mass_g has the range of object.mass_g
  if (dotted_key.starts_with("objects[")) {
    if (const auto close = dotted_key.find("]."); close != std::string::npos)
      return range_of("object." + dotted_key.substr(close + 2));
  }
  for (const KeyRange& k : kKeyRanges) {
    if (k.key == dotted_key) return k.range;
  }
  throw std::logic_error(dotted_key + ": no range in kKeyRanges");
}

double ranged(ConfigReader& r, const std::string& key, std::optional<double> fallback) {
  return r.number_in(key, fallback, range_of(r.key_path(key)));
}

int ranged_int(ConfigReader& r, const std::string& key, long long fallback) {
  const PhysicalRange& range = range_of(r.key_path(key));
  return static_cast<int>(r.integer(key, fallback, static_cast<long long>(range.min),
                                    static_cast<long long>(range.max)));
}

}  // namespace scenario_reading

}  // namespace gripfarm
