#include "worker/object_body.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace gripfarm {

namespace {
/// Share of the released object's velocity removed each step until the pull (see set_damped).
constexpr double kReleaseDamping = 0.5;
}  // namespace

ObjectBody::ObjectBody(dWorldID world, const ObjectShape& shape_m)
    : world_(world), shape_(shape_m) {
  const ObjectShape::AreaMoments m = shape_.area_moments();
  centroid_ = m.centroid;
  polar_per_area_ = m.polar_per_area;
  bounding_radius_ = shape_.bounding_radius(centroid_);
  outline_ = shape_.outline(16);
}

Eigen::Matrix2d ObjectBody::turn() const {
  // The in-plane part of the body's rotation matrix (row-major 3x4), read without trigonometry:
  // every contact query goes through it.
  const dReal* r = dBodyGetRotation(body_);
  const double n = std::hypot(r[0], r[4]);
  const double c = r[0] / n, s = r[4] / n;
  Eigen::Matrix2d m;
  m << c, -s, s, c;
  return m;
}

Vec2 ObjectBody::to_world(const Vec2& rest) const {
  if (!released_) return rest;
  return centroid_ + displacement() + turn() * (rest - centroid_);
}

SurfacePoint ObjectBody::query(const Vec2& p) const {
  if (!released_) return shape_.query(p);
  const Eigen::Matrix2d turn = this->turn();
  SurfacePoint q = shape_.query(centroid_ + turn.transpose() * (p - centroid_ - displacement()));
  q.normal = turn * q.normal;
  return q;
}

void ObjectBody::world_features(std::vector<Vec2>& out) const {
  out.clear();
  for (const Vec2& f : shape_.features()) out.push_back(to_world(f));
}

double ObjectBody::segment_clearance_bound(const Vec2& a, const Vec2& b) const {
  const Vec2 centre = centroid_ + displacement();
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((centre - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - centre).norm() - bounding_radius_;
}

double ObjectBody::segment_clearance(const Vec2& a, const Vec2& b) const {
  if (!released_) return shape_.segment_clearance(a, b);
  const Eigen::Matrix2d back = turn().transpose();
  auto local = [&](const Vec2& p) { return Vec2(centroid_ + back * (p - centroid_ - displacement())); };
  return shape_.segment_clearance(local(a), local(b));
}

double ObjectBody::lowest_y() const {
  double lowest = std::numeric_limits<double>::infinity();
  for (const Vec2& rest : outline_) lowest = std::min(lowest, to_world(rest).y());
  return lowest;
}

void ObjectBody::release(double mass_kg, bool vertical_only, double weight_n) {
  rest_weight_n_ = weight_n;
  body_ = dBodyCreate(world_);
  dBodySetPosition(body_, centroid_.x(), centroid_.y(), 0);
  dMass m;
  // Planar: only I_zz matters; the out-of-plane terms just need to be positive and alike.
  const double izz = mass_kg * polar_per_area_;
  dMassSetParameters(&m, mass_kg, 0, 0, 0, izz, izz, izz, 0, 0, 0);
  dBodySetMass(body_, &m);
  dBodySetGravityMode(body_, 0);  // its weight is the force apply_rest_weight adds
  if (vertical_only) {
    dJointID slider = dJointCreateSlider(world_, nullptr);
    dJointAttach(slider, body_, nullptr);
    dJointSetSliderAxis(slider, 0, 1, 0);
  }
  vertical_only_ = vertical_only;
  released_ = true;
}

void ObjectBody::pull_down(double speed_m_s) {
  rest_weight_n_ = 0;  // the pull is in the air: no weight at all
  if (motor_ == nullptr) {
    motor_ = dJointCreateLMotor(world_, nullptr);
    dJointAttach(motor_, body_, nullptr);
    dJointSetLMotorNumAxes(motor_, 1);
    dJointSetLMotorAxis(motor_, 0, 0, 0, 1, 0);  // rel 0: a world-fixed axis
    dJointSetLMotorParam(motor_, dParamFMax, dInfinity);
  }
  dJointSetLMotorParam(motor_, dParamVel, -speed_m_s);
}

void ObjectBody::add_table_contacts(dJointGroupID group, const SoftConstraint& soft,
                                    double margin_m, double mu) {
  // Like the tips' contacts, these start within the margin so that a resting object keeps its
  // rows from step to step (without them, a cap pressing the released object down moved it
  // 8 mm into the table in one step). The object's small weight on the table (see release)
  // keeps such a resting row from being a degenerate pair with no force and no velocity.
  // On the slider the object cannot slide sideways at all; free, one friction row suffices:
  // rows along x at points of one body on y = 0 are identical, and ODE's LCP turns singular.
  bool friction = mu > 0 && !vertical_only_;
  for (const Vec2& rest : outline_) {
    const Vec2 p = to_world(rest);
    if (p.y() >= margin_m) continue;
    dContact c{};
    c.surface.mode = dContactSoftERP | dContactSoftCFM;
    if (friction) {
      c.surface.mode |= dContactMu2 | dContactFDir1 | dContactApprox1 | dContactSlip1;
      c.surface.mu = mu;
      c.surface.slip1 = kFrictionSlip;
      c.fdir1[0] = 1;
      friction = false;
    }
    c.surface.soft_erp = soft.erp;
    c.surface.soft_cfm = soft.cfm;
    c.geom.pos[0] = p.x();
    c.geom.pos[1] = 0;
    c.geom.normal[1] = 1;
    c.geom.depth = -p.y();
    dJointAttach(dJointCreateContact(world_, group, &c), body_, nullptr);
  }
}

void ObjectBody::set_damped(bool on) {
  if (!released_) return;
  dBodySetLinearDamping(body_, on ? kReleaseDamping : 0.0);
  dBodySetAngularDamping(body_, on ? kReleaseDamping : 0.0);
  // ODE damps only above a speed threshold (0.01 m/s by default): damp every motion.
  dBodySetLinearDampingThreshold(body_, 0);
  dBodySetAngularDampingThreshold(body_, 0);
}

double ObjectBody::speed() const {
  if (!released_) return 0;
  const dReal* v = dBodyGetLinearVel(body_);
  return std::hypot(v[0], v[1]);
}

void ObjectBody::apply_rest_weight() {
  if (released_ && rest_weight_n_ > 0) dBodyAddForce(body_, 0, -rest_weight_n_, 0);
}

Vec2 ObjectBody::displacement() const {
  if (!released_) return Vec2(0, 0);
  const dReal* p = dBodyGetPosition(body_);
  return Vec2(p[0], p[1]) - centroid_;
}

double ObjectBody::angle() const {
  if (!released_) return 0;
  const dReal* r = dBodyGetRotation(body_);
  return std::atan2(r[4], r[0]);
}

Vec2 ObjectBody::point_velocity(const Vec2& p) const {
  if (!released_) return Vec2(0, 0);
  dVector3 v;
  dBodyGetPointVel(body_, p.x(), p.y(), 0, v);
  return Vec2(v[0], v[1]);
}

bool ObjectBody::sane(double limit_m) const {
  if (!released_) return true;
  const Vec2 d = displacement();
  return std::isfinite(d.x()) && std::isfinite(d.y()) && std::isfinite(angle()) &&
         d.norm() < limit_m;
}

}  // namespace gripfarm
