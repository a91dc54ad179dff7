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

BeamChain::BeamChain(dWorldID world, dBodyID root, const std::vector<ChainElement>& elements,
                     const std::vector<double>& stiffness, double damping, double thickness_m,
                     double density_kg_m3)
    : stiffness_(stiffness), damping_(damping) {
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
    dJointID j = dJointCreateHinge(world, nullptr);
    dJointAttach(j, bodies_[i], i == 0 ? root : bodies_[i - 1]);
    dJointSetHingeAnchor(j, elements[i].start.x(), elements[i].start.y(), 0);
    dJointSetHingeAxis(j, 0, 0, 1);  // the rest pose is angle 0
    joints_.push_back(j);
  }
  dJointSetFeedback(joints_.front(), &root_feedback_);
}

void BeamChain::set_time_step(double h) {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const SoftConstraint sc = spring_damper(stiffness_[i], damping_, h);
    // lo = hi = 0 keeps the stop row always active with unbounded force: a two-sided spring.
    dJointSetHingeParam(joints_[i], dParamLoStop, 0);
    dJointSetHingeParam(joints_[i], dParamHiStop, 0);
    dJointSetHingeParam(joints_[i], dParamStopERP, sc.erp);
    dJointSetHingeParam(joints_[i], dParamStopCFM, sc.cfm);
    dJointSetHingeParam(joints_[i], dParamBounce, 0);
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

double BeamChain::angle(std::size_t i) const {
  const dReal* r = dBodyGetRotation(bodies_[i]);  // row-major 3x4; first column is the body x axis
  return std::atan2(r[4], r[0]);
}

double BeamChain::joint_moment(std::size_t i) const {
  return stiffness_[i] * dJointGetHingeAngle(joints_[i]);
}

Vec2 BeamChain::root_force() const { return Vec2(root_feedback_.f1[0], root_feedback_.f1[1]); }

}  // namespace gripfarm
