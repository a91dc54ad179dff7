#include "worker/beam_chain.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace gripfarm {

double bending_stiffness(double youngs_modulus_pa, double width_m, double thickness_m) {
  return youngs_modulus_pa * thickness_m * width_m * width_m * width_m / 12.0;
}

double joint_stiffness(double length_a_m, double ei_a, double length_b_m, double ei_b) {
  const double compliance = length_a_m / (2 * ei_a) + length_b_m / (2 * ei_b);
  return 1.0 / compliance;
}

SoftConstraint spring_damper(double k, double b, double h) {
  // ODE manual: ERP = h·k / (h·k + b), CFM = 1 / (h·k + b).
  return SoftConstraint{h * k / (h * k + b), 1.0 / (h * k + b)};
}

namespace {

/// How far from a planar pin its two distance rows' far anchors sit (m): ten times the scene,
/// so that the rows' second-order error stays far below the pin's own.
constexpr double kPinArm = 1.0;

/// A rotation about z as the (w, z) part of its unit quaternion: (cos θ/2, sin θ/2).
Vec2 planar_rotation(dBodyID b) {
  if (b == nullptr) return Vec2(1, 0);  // the static world
  const dReal* q = dBodyGetQuaternion(b);
  return Vec2(q[0], q[3]);
}

/// a · conj(b) for two rotations about z: the rotation from b to a.
Vec2 relative_rotation(const Vec2& a, const Vec2& b) {
  return Vec2(a.x() * b.x() + a.y() * b.y(), a.y() * b.x() - a.x() * b.y());
}

/// The angle of a rotation about z, in (−π, π] (q and −q are the same rotation).
double rotation_angle(Vec2 q) {
  if (q.x() < 0) q = -q;
  return 2 * std::atan2(q.y(), q.x());
}

}  // namespace

BeamChain::BeamChain(dWorldID world, dBodyID root, const std::vector<ChainElement>& elements,
                     const std::vector<double>& stiffness, double damping, double thickness_m,
                     double density_kg_m3, JointPin pin)
    : pin_(pin), stiffness_(stiffness), damping_(damping) {
  if (elements.size() != stiffness.size())
    throw std::invalid_argument("BeamChain: one stiffness per element");
  for (const ChainElement& e : elements) {
    const Vec2 axis = e.end - e.start;
    const double len = axis.norm();
    const Vec2 c = (e.start + e.end) / 2;
    dBodyID b = dBodyCreate(world);
    dBodySetPosition(b, c.x(), c.y(), 0);
    dMatrix3 r;
    dRFromAxisAndAngle(r, 0, 0, 1, std::atan2(axis.y(), axis.x()));
    dBodySetRotation(b, r);
    dMass m;
    dMassSetBox(&m, density_kg_m3, len, e.width_m, thickness_m);
    dBodySetMass(b, &m);
    bodies_.push_back(b);
    lengths_.push_back(len);
    widths_.push_back(e.width_m);
  }
  for (std::size_t i = 0; i < elements.size(); ++i) {
    dBodyID parent = i == 0 ? root : bodies_[i - 1];
    const Vec2 at = elements[i].start;
    // The pin and a one-axis angular motor about z carrying the spring (1 row). A hinge takes 6
    // rows: its two out-of-plane rotation rows constrain nothing in a planar model. Nothing
    // pushes out of the plane; project_to_plane removes the round-off.
    if (pin_ == JointPin::kBall) {
      dJointID ball = dJointCreateBall(world, nullptr);
      dJointAttach(ball, bodies_[i], parent);
      dJointSetBallAnchor(ball, at.x(), at.y(), 0);
      if (i == 0) dJointSetFeedback(ball, &root_feedback_[0]);
    } else {
      // Two distance rows whose far anchors sit on the parent kPinArm away along x and along
      // y: each row's Jacobian is the pin's row along its arm (a point moving along the arm
      // does not change its moment), and a distance error differs from the pin's by
      // (sideways gap)²/(2·kPinArm), below 1e-12 of the gap itself.
      for (int axis = 0; axis < 2; ++axis) {
        dJointID arm = dJointCreateDBall(world, nullptr);
        dJointAttach(arm, bodies_[i], parent);
        dJointSetDBallAnchor1(arm, at.x(), at.y(), 0);
        dJointSetDBallAnchor2(arm, at.x() + (axis == 0 ? kPinArm : 0),
                              at.y() + (axis == 1 ? kPinArm : 0), 0);
        if (i == 0) dJointSetFeedback(arm, &root_feedback_[axis]);
      }
    }
    dJointID spring = dJointCreateAMotor(world, nullptr);
    dJointAttach(spring, bodies_[i], parent);
    dJointSetAMotorMode(spring, dAMotorUser);
    dJointSetAMotorNumAxes(spring, 1);
    dJointSetAMotorAxis(spring, 0, 1, 0, 0, 1);  // z of element i (the same in every frame)
    springs_.push_back(spring);
    rest_rotation_.push_back(
        relative_rotation(planar_rotation(bodies_[i]), planar_rotation(parent)));
  }
  root_ = root;
  update_spring_angles();
}

double BeamChain::joint_angle(std::size_t i) const {
  const Vec2 parent = planar_rotation(i == 0 ? root_ : bodies_[i - 1]);
  const Vec2 bent = relative_rotation(planar_rotation(bodies_[i]), parent);
  return rotation_angle(relative_rotation(bent, rest_rotation_[i]));
}

void BeamChain::update_spring_angles() {
  for (std::size_t i = 0; i < springs_.size(); ++i)
    dJointSetAMotorAngle(springs_[i], 0, joint_angle(i));
}

void BeamChain::project_to_plane() {
  for (dBodyID b : bodies_) {
    const dReal* p = dBodyGetPosition(b);
    dBodySetPosition(b, p[0], p[1], 0);
    const dReal* v = dBodyGetLinearVel(b);
    dBodySetLinearVel(b, v[0], v[1], 0);
    const dReal* w = dBodyGetAngularVel(b);
    dBodySetAngularVel(b, 0, 0, w[2]);
    const Vec2 q = planar_rotation(b).normalized();
    const dQuaternion planar{q.x(), 0, 0, q.y()};
    dBodySetQuaternion(b, planar);
  }
}

void BeamChain::set_time_step(double h) {
  for (std::size_t i = 0; i < springs_.size(); ++i) {
    const SoftConstraint sc = spring_damper(stiffness_[i], damping_, h);
    // lo = hi = 0 keeps the stop row always active with unbounded force: a two-sided spring.
    dJointSetAMotorParam(springs_[i], dParamLoStop, 0);
    dJointSetAMotorParam(springs_[i], dParamHiStop, 0);
    dJointSetAMotorParam(springs_[i], dParamStopERP, sc.erp);
    dJointSetAMotorParam(springs_[i], dParamStopCFM, sc.cfm);
    dJointSetAMotorParam(springs_[i], dParamBounce, 0);
  }
}

Vec2 BeamChain::point(std::size_t i, double s) const {
  dVector3 out;
  dBodyGetRelPointPos(bodies_[i], s, 0, 0, out);
  return Vec2(out[0], out[1]);
}

Vec2 BeamChain::centre(std::size_t i) const {
  const dReal* p = dBodyGetPosition(bodies_[i]);
  return Vec2(p[0], p[1]);
}

double BeamChain::angle(std::size_t i) const { return rotation_angle(planar_rotation(bodies_[i])); }

double BeamChain::joint_moment(std::size_t i) const { return stiffness_[i] * joint_angle(i); }

Vec2 BeamChain::root_force() const {
  const dJointFeedback& first = root_feedback_[0];
  if (pin_ == JointPin::kBall) return Vec2(first.f1[0], first.f1[1]);
  const dJointFeedback& second = root_feedback_[1];
  return Vec2(first.f1[0] + second.f1[0], first.f1[1] + second.f1[1]);
}

}  // namespace gripfarm
