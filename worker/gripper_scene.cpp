#include "worker/gripper_scene.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace gripfarm {

namespace {
/// Until the pull starts the released object keeps this share of its weight: negligible for the
/// holding force, but it keeps the object resting on the table (see ObjectBody).
constexpr double kRestWeightShare = 0.01;
}  // namespace

GripperScene::GripperScene(const Scenario& s, const HalfLayout& start, bool symmetric,
                           const ObjectShape& object_m, double initial_vy, double middle_weight_n,
                           double object_mass_kg)
    : object_(world_.id(), object_m),
      middle_weight_n_(middle_weight_n),
      scene_limit_m_(10 * s.environment.pos_ground_mm * kMetresPerMm),
      mu_table_(s.object.table_mu),
      solid_(s.contact.model == ContactModel::kSolid),
      margin_m_(s.contact.margin_mm * kMetresPerMm),
      gravity_(s.environment.gravity_m_s2),
      contact_k_(s.contact.stiffness_n_m),
      contact_b_(s.contact.damping_n_s_m) {
  dWorldSetGravity(world_.id(), 0, -s.environment.gravity_m_s2, 0);
  dWorldSetContactSurfaceLayer(world_.id(), 0);
  dWorldSetAutoDisableFlag(world_.id(), 0);
  if (solid_) {
    // The object rests free on the table under its own weight (half of it on a vertical slider
    // under mirror symmetry, where one half of the gripper acts on it).
    const double mass = symmetric ? object_mass_kg / 2 : object_mass_kg;
    object_.release(mass, symmetric, mass * gravity_);
  }
  // Both halves touching the object make one island, and ODE's dense solver costs m³ in its
  // rows: an object without mirror symmetry has its joints pinned with 3 rows instead of 4
  // (2.4× less to factorise; docs/model.md, "Joints in the full model"). A symmetric object
  // keeps the ball joints in either model: its full model is the check of the mirrored half,
  // which the planar pin's different LCP pivots move by 1.7e-5 of F_hold.
  const JointPin pin = object_m.mirror_symmetric() ? JointPin::kBall : JointPin::kPlanar;
  halves_.push_back(std::make_unique<HalfModel>(world_.id(), world_.contacts(), s, start, +1.0,
                                                object_, initial_vy, symmetric, pin));
  if (!symmetric) {
    halves_.push_back(std::make_unique<HalfModel>(world_.id(), world_.contacts(), s, start, -1.0,
                                                  object_, initial_vy, false, pin));
  }
}

void GripperScene::add_contacts_between_halves() {
  // Capsule against capsule: the closest points of the two centre lines (segment-segment).
  auto closest = [](const Capsule& p, const Capsule& q, Vec2& on_p, Vec2& on_q) {
    const Vec2 d1 = p.b - p.a, d2 = q.b - q.a, r = p.a - q.a;
    const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
    const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
    double s = denom > 1e-30 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
    double t = (b * s + f) / e;
    if (t < 0) {
      t = 0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else if (t > 1) {
      t = 1;
      s = std::clamp((b - c) / a, 0.0, 1.0);
    }
    on_p = p.a + s * d1;
    on_q = q.a + t * d2;
  };
  const std::vector<Capsule> right = halves_.front()->lower_capsules();
  const std::vector<Capsule> left = halves_.back()->lower_capsules();
  for (const Capsule& r : right) {
    for (const Capsule& l : left) {
      Vec2 on_r, on_l;
      closest(r, l, on_r, on_l);
      const Vec2 d = on_r - on_l;
      const double dist = d.norm();
      const double gap = dist - r.radius - l.radius;
      if (gap >= margin_m_ || dist <= 0) continue;
      const Vec2 normal = d / dist;
      halves_.front()->add_element_contact(r.body, l.body, on_l + normal * l.radius, normal, gap);
    }
  }
}

void GripperScene::set_time_step(double h) {
  h_ = h;
  for (auto& half : halves_) half->set_time_step(h);
  table_soft_ = spring_damper(contact_k_, contact_b_, h);
}

void GripperScene::set_joint_damping(double damping) {
  for (auto& half : halves_) half->set_joint_damping(damping);
}

void GripperScene::set_speculative_margin(double margin_m) {
  for (auto& half : halves_) half->set_speculative_margin(margin_m);
}

void GripperScene::enable_beam_contacts() {
  for (auto& half : halves_) half->enable_beam_contacts();
}

void GripperScene::step(double root_vy, double mu, bool table) {
  for (auto& half : halves_) half->prepare_step(root_vy, mu, table);
  if (solid_ && halves_.size() == 2) add_contacts_between_halves();
  if (object_.released() && table)
    object_.add_table_contacts(world_.contacts(), table_soft_, margin_m_, mu_table_);
  object_.apply_rest_weight();
  dWorldStep(world_.id(), h_);
  for (auto& half : halves_) half->after_step(h_);
  dJointGroupEmpty(world_.contacts());
}

bool GripperScene::settle(const SimulationSpec& sim, double h, double mu, SimClock& clock,
                          const std::function<void()>& after_step) {
  const double h_settle = h * sim.settle_step_factor;
  set_time_step(h_settle);
  const double rest_speed = sim.rest_speed_mm_s * kMetresPerMm;
  const long long max_steps = static_cast<long long>(std::ceil(sim.settle_s / h_settle));
  for (long long k = 0; k < max_steps; ++k) {
    step(0.0, mu, true);
    clock.tick(h_settle);
    if (!sane()) return false;
    if (after_step) after_step();
    if (max_speed() < rest_speed) break;
  }
  set_time_step(h);
  return true;
}

double GripperScene::max_speed() const {
  double v = object_.speed();
  for (const auto& half : halves_) v = std::max(v, half->max_speed());
  return v;
}

bool GripperScene::sane() const {
  for (const auto& half : halves_) {
    if (!half->sane(scene_limit_m_)) return false;
  }
  return object_.sane(scene_limit_m_);
}

bool GripperScene::valid_final_state() const {
  for (const auto& half : halves_) {
    if (!half->valid_final_state()) return false;
  }
  return true;
}

Vec2 GripperScene::drive_force() const {
  const Vec2 right_root = right().root_force();
  const Vec2 left_root = symmetric() ? mirrored(right_root) : left().root_force();
  return right_root + left_root + Vec2(0, middle_weight_n_);
}

void GripperScene::release_object(double mass_kg) {
  const double mass = symmetric() ? mass_kg / 2 : mass_kg;
  if (object_.released()) {
    object_.set_weight(kRestWeightShare * mass * gravity_);
  } else {
    object_.release(mass, symmetric(), kRestWeightShare * mass * gravity_);
  }
  object_.set_damped(true);
}

std::pair<JointStrain, const char*> GripperScene::max_joint_strain(
    const MaterialSpec& material) const {
  const JointStrain right_strain = right().max_joint_strain(material);
  if (symmetric()) return {right_strain, "right"};
  const JointStrain left_strain = left().max_joint_strain(material);
  if (left_strain.strain > right_strain.strain) return {left_strain, "left"};
  return {right_strain, "right"};
}

double GripperScene::largest_contact_force() const {
  double f = 0;
  for (const auto& half : halves_) f = std::max(f, half->largest_contact_force());
  return f;
}

Vec2 GripperScene::load_on_object() const {
  if (symmetric()) return Vec2(0, 2 * right().force_on_object().y());
  return right().force_on_object() + left().force_on_object();
}

double GripperScene::normal_force_on_object() const {
  if (symmetric()) return 2 * right().normal_force_on_object();
  return right().normal_force_on_object() + left().normal_force_on_object();
}

double GripperScene::normal_lift_on_object() const {
  if (symmetric()) return 2 * right().normal_lift_on_object();
  return right().normal_lift_on_object() + left().normal_lift_on_object();
}

bool GripperScene::touches_object() const {
  for (const auto& half : halves_) {
    if (half->touches_object()) return true;
  }
  return false;
}

bool GripperScene::beams_inside_object() const {
  for (const auto& half : halves_) {
    if (half->beams_inside_object()) return true;
  }
  return false;
}

double GripperScene::max_slip() const {
  double slip = 0;
  for (const auto& half : halves_) slip = std::max(slip, half->max_slip());
  return slip;
}

void GripperScene::reset_slip() {
  for (auto& half : halves_) half->reset_slip();
}

TraceFrame GripperScene::frame(double time_s, const char* phase, double l1_mm, double w1_mm) const {
  TraceFrame f;
  f.time_s = time_s;
  f.phase = phase;
  const Vec2 e = root_position_mm();
  f.elements.push_back({"middle", 0, e.x(), e.y(), 0.0, l1_mm, w1_mm});
  right().append_trace(f, "right");
  if (!symmetric()) left().append_trace(f, "left");
  const Vec2 d = object_.displacement() / kMetresPerMm;
  f.object_dx_mm = d.x();
  f.object_dy_mm = d.y();
  f.object_angle_deg = object_.angle() * 180 / std::numbers::pi;
  if (object_.released()) f.load_n = load_on_object().y();
  f.max_contact_n = largest_contact_force();
  return f;
}

}  // namespace gripfarm
