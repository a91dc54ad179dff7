#include "worker/pullout.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

namespace gripfarm {

namespace {
using Clock = std::chrono::steady_clock;
/// A load counts as still rising while it exceeds the last rise by this share of its size.
constexpr double kRise = 0.01;
/// ... and by at least this much (N): a load hovering at zero is not rising.
constexpr double kRiseFloorN = 1e-7;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
}  // namespace

PulloutOutcome run_pullout(GripperScene& scene, const Scenario& s, const PulloutObserver& observe) {
  const PulloutSpec& po = s.pullout;
  const double h = s.simulation.time_step_s;
  const double mu = s.object.mu;
  const double max_strain = s.material.max_strain;
  const bool solid = s.contact.model == ContactModel::kSolid;
  PulloutOutcome out;
  out.report.done = true;

  // Quasi-static from here on: the joints keep their springs, but their damping (a numerical
  // device of the descent) would add b·ω to every load the gripper takes and make it creep for
  // seconds (docs/model.md). The released object's own motion is damped until the pull instead.
  // Without damping the springs reach each equilibrium within a step or two, so the lift is
  // stepped like the hold, at time_step_s × settle_step_factor.
  const double h_lift = h * s.simulation.settle_step_factor;
  scene.set_joint_damping(po.joint_damping);
  scene.set_time_step(h_lift);
  scene.release_object(s.object.mass_g * 1e-3);
  // Thesis model: loaded tips pull the beams towards the object, so from now on they touch it.
  if (!solid) scene.enable_beam_contacts();
  // The object moves up to a speed times the step per step relative to the tips; contacts are
  // made three times that far ahead so that none is missed between steps.
  const double reach = std::max(po.speed_mm_s * h_lift, po.pull_speed_mm_s * h) * kMetresPerMm;
  scene.set_speculative_margin(3 * reach + s.contact.margin_mm * kMetresPerMm);
  const double margin_m = s.contact.margin_mm * kMetresPerMm;

  // One step of dt with E moving at root_vy; false (and the outcome unstable) once a body left
  // the scene or turned non-finite.
  auto advance = [&](double root_vy, bool table, double dt, const char* phase) {
    scene.step(root_vy, mu, table);
    ++out.steps;
    out.sim_time_s += dt;
    out.unstable = !scene.sane();
    if (!out.unstable && observe) observe(phase, out.sim_time_s);
    return !out.unstable;
  };
  // The strain limit belongs to the solid model (the thesis model reproduces the thesis).
  auto strained = [&] {
    return solid && scene.max_joint_strain(s.material).first.strain > max_strain;
  };

  // 1. The lift: E rises in strokes of lift_mm, each with a cosine velocity profile peaking at
  //    speed_mm_s, from rest to rest, and held until at rest, so the object (standing on the
  //    table) is not jerked: it comes along only if the gripper holds it. A soft gripper that
  //    pressed the object into the table must first unload it, so the strokes go on until the
  //    object has left the table, while the gripper still touches it, at most max_lift_mm.
  auto t0 = Clock::now();
  const double peak_speed = po.speed_mm_s * kMetresPerMm;
  const double max_lift_m = po.max_lift_mm * kMetresPerMm;
  double lifted_m = 0;
  while (lifted_m < max_lift_m * (1 - 1e-12)) {
    const double stroke_m = std::min(po.lift_mm * kMetresPerMm, max_lift_m - lifted_m);
    const long long stroke_steps =
        std::max(2LL, static_cast<long long>(std::ceil(2 * stroke_m / peak_speed / h_lift)));
    for (long long k = 0; k < stroke_steps; ++k) {
      // The mean of (1 - cos)/2 over the step, scaled so that the steps add up to the stroke.
      const double phase = 2 * std::numbers::pi * (k + 0.5) / stroke_steps;
      const double vy = (1 - std::cos(phase)) * stroke_m / (stroke_steps * h_lift);
      if (!advance(vy, true, h_lift, "lift")) return out;
    }
    if (!scene.settle(s.simulation, h, mu, out.steps, out.sim_time_s, [&] {
          if (observe) observe("lift", out.sim_time_s);
        })) {
      out.unstable = true;
      return out;
    }
    lifted_m += stroke_m;
    if (strained()) {
      out.overstrained = true;
      break;
    }
    if (scene.object().lowest_y() > margin_m) break;  // off the table: in the gripper's hold
    if (!scene.touches_object()) break;                // left behind: it will not come along
  }
  out.report.lift_mm = lifted_m / kMetresPerMm;
  out.report.lifted = scene.object().lowest_y() > margin_m;
  out.lift_wall_s = seconds_since(t0);
  if (out.overstrained) return out;

  // 2. The pull: in the air (no table), the object is pulled straight down at pull_speed with
  //    its sideways motion and rotation free, as a tensile tester would; the upward force the
  //    gripper exerts on it is the load it holds. F_hold is the peak of that load while no joint
  //    passes the strain limit. The pull ends once the object has slid slip_mm further without
  //    the load rising (on the signed load: a gripper still pressing the object down is
  //    unloading, which is a rise), once no contact has touched the object for slip_mm, once a
  //    joint passes the strain limit, or after travel_mm.
  t0 = Clock::now();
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
    if (!advance(0.0, false, h, "pull")) return out;
    t += h;
    travel += v * h;
    // A beam's centre line inside the object means its contacts were overrun (a jam): what
    // follows is not a physical state, so the pull ends with the peak held until then.
    if (scene.beams_inside_object()) {
      out.report.end = "beam_inside";
      break;
    }
    // Beyond the strain limit the glue yields and creeps: the load held up to here counts.
    if (strained()) {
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
  out.pull_wall_s = seconds_since(t0);
  return out;
}

}  // namespace gripfarm
