#include "worker/phases/pull.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "worker/half_model.hpp"
#include "worker/phases/pullout_step.hpp"

namespace gripfarm {

namespace {
/// A load counts as still rising while it exceeds the last rise by this share of its size.
constexpr double kRise = 0.01;
/// ... and by at least this much (N): a load hovering at zero is not rising.
constexpr double kRiseFloorN = 1e-7;
}  // namespace

PullResult run_pull(GripperScene& scene, const Scenario& s, SimClock& clock, TraceRecorder& trace) {
  const PulloutSpec& po = s.pullout;
  const double h = s.simulation.time_step_s;
  const double max_strain = s.material.max_strain;
  const bool solid = s.contact.model == ContactModel::kSolid;
  // The pull's strain limit bounds F_hold; a step past it is not counted.
  PulloutWatch watch(s, trace, "pull", max_strain);
  PullResult out;

  // The pull ends once the object has slid slip_mm further without the load rising (on the
  // signed load: a gripper still pressing the object down is unloading, which is a rise), once
  // no contact has touched the object for slip_mm, once a joint passes the strain limit, or
  // after travel_mm.
  const auto started = WallClock::now();
  const double speed = po.pull_speed_mm_s * kMetresPerMm;
  const double slip_limit = po.slip_mm * kMetresPerMm;
  // The pull speed ramps up (cosine) over its first slip_mm / 2 of travel: the friction at the
  // tips reverses from carrying the object up to holding it, gradually enough for the friction
  // bound, which lags one step (half_model.cpp), to follow.
  const double ramp_s = po.slip_mm * kMetresPerMm / speed;
  const long long max_steps = static_cast<long long>(
      std::ceil((po.travel_mm * kMetresPerMm + speed * ramp_s / 2) / (speed * h)));
  scene.reset_slip();
  double peak = 0, rise = -std::numeric_limits<double>::infinity(), last_rise = 0,
         last_touch = 0, travel = 0, t = 0;
  out.report.end = "travel";
  for (long long k = 1; k <= max_steps; ++k) {
    const double v = t + h <= ramp_s
                         ? speed * (1 - std::cos(std::numbers::pi * (t + h / 2) / ramp_s)) / 2
                         : speed;
    scene.pull_object(v);
    if (!pullout_step(scene, s, 0.0, false, h, clock, watch)) {
      out.end = PhaseEnd::kUnstable;
      out.strain = watch.strain();
      return out;
    }
    t += h;
    travel += v * h;
    // A beam's centre line inside the object means its contacts were overrun (a jam): what
    // follows is not a physical state, so the pull ends with the peak held until then.
    if (scene.beams_inside_object()) {
      out.report.end = "beam_inside";
      break;
    }
    // Beyond the strain limit the glue yields and creeps: the load held up to here counts.
    if (solid && scene.max_joint_strain(s.material).first.strain > max_strain) {
      out.report.end = "overstrained";
      break;
    }
    const double load = scene.load_on_object().y();
    if (load > peak) {
      peak = load;
      out.report.peak_travel_mm = travel / kMetresPerMm;
      out.report.peak_normal_n = scene.normal_force_on_object();
      out.report.peak_normal_up_n = scene.normal_lift_on_object();
    }
    if (load > rise + std::max(kRise * std::abs(rise), kRiseFloorN) || k == 1) {
      rise = load;
      last_rise = travel;
    }
    if (scene.touches_object()) last_touch = travel;
    out.report.travel_mm = travel / kMetresPerMm;
    out.report.last_rise_mm = last_rise / kMetresPerMm;
    out.report.slip_mm = scene.max_slip() / kMetresPerMm;
    if (travel >= po.travel_mm * kMetresPerMm) break;
    if (travel - last_touch > slip_limit) {
      out.report.end = "contact_lost";
      break;
    }
    if (travel - last_rise > slip_limit) {
      out.report.end = "slip";
      break;
    }
  }
  out.f_hold_n = peak;
  out.strain = watch.strain();
  out.wall_s = wall_seconds_since(started);
  return out;
}

}  // namespace gripfarm
