#pragma once
// The object in the simulated world. In the thesis contact model it is fixed on the table during
// the descent and the hold (contacts attach to the static world, as the thesis has it); in the
// solid model it is a free rigid body resting on the table under its weight from the start. For
// the pull-out it is free with its weight off, standing on the table until the gripper lifts it,
// and is then pulled down out of the gripper at a constant speed (docs/model.md).

#include <vector>

#include <ode/ode.h>

#include "common/object_shape.hpp"
#include "worker/beam_chain.hpp"

namespace gripfarm {

class ObjectBody {
 public:
  /// `shape_m` in metres at its rest pose (standing on y = 0).
  ObjectBody(dWorldID world, const ObjectShape& shape_m);

  ObjectBody(const ObjectBody&) = delete;
  ObjectBody& operator=(const ObjectBody&) = delete;

  /// The contour at the current pose: signed distance and outward normal, world frame.
  SurfacePoint query(const Vec2& p) const;
  /// The shape's features (ObjectShape::features) at the current pose, world frame, into `out`
  /// (reused from step to step: no allocation in the stepping loop).
  void world_features(std::vector<Vec2>& out) const;
  /// A lower bound, cheap to compute, on how far the segment a–b (world frame) is outside the
  /// object: its distance from the object's bounding circle (0 or less: it may touch).
  double segment_clearance_bound(const Vec2& a, const Vec2& b) const;
  /// ObjectShape::segment_clearance at the current pose, world frame.
  double segment_clearance(const Vec2& a, const Vec2& b) const;
  const ObjectShape& shape() const { return shape_; }

  /// The body contacts attach to: null (the static world) until released.
  dBodyID body() const { return released_ ? body_ : nullptr; }
  bool released() const { return released_; }

  /// Makes the object a free rigid body of `mass_kg` with its in-plane inertia from its shape,
  /// weighing `weight_n` (N, applied by apply_rest_weight: its whole weight in the enclosure, a
  /// small share of it in the pull-out, until the pull starts). `vertical_only`: on a vertical
  /// slider (the mirror-symmetric half).
  void release(double mass_kg, bool vertical_only, double weight_n);
  /// Changes the weight applied before each step (N).
  void set_weight(double weight_n) { rest_weight_n_ = weight_n; }
  /// Adds this step's weight (call before each step).
  void apply_rest_weight();
  /// Height of the object's lowest outline point above the table (m).
  double lowest_y() const;
  /// While on, the object's velocity is damped a little every step (ODE body damping), so that a
  /// weightless object set free by a squeezing gripper drifts instead of being shot away.
  void set_damped(bool on);
  /// Speed of the object's centroid (m/s; 0 while fixed).
  double speed() const;

  /// From now on the object's vertical velocity is held at -speed (m/s, may be changed every
  /// step), with unlimited force; horizontal motion and rotation stay free.
  void pull_down(double speed_m_s);

  /// Adds this step's contacts between the object's contour and the table (y = 0).
  void add_table_contacts(dJointGroupID group, const SoftConstraint& soft, double margin_m,
                          double mu);

  /// Displacement of the reference point (the centroid) from its rest position, m.
  Vec2 displacement() const;
  /// Rotation from the rest pose, rad.
  double angle() const;
  /// Velocity of the object's material point at world position p (zero while fixed), m/s.
  Vec2 point_velocity(const Vec2& p) const;
  /// False once the body left the scene or turned non-finite.
  bool sane(double limit_m) const;

 private:
  /// World position of a point given in the rest frame.
  Vec2 to_world(const Vec2& rest) const;
  /// The released body's rotation in the plane.
  Eigen::Matrix2d turn() const;

  dWorldID world_;
  ObjectShape shape_;
  Vec2 centroid_;
  double polar_per_area_{0};
  double bounding_radius_{0};  ///< about the centroid, which the body turns about
  std::vector<Vec2> outline_;  ///< rest frame: where the object can touch the table
  dBodyID body_{nullptr};
  dJointID motor_{nullptr};
  bool released_{false};
  bool vertical_only_{false};
  double rest_weight_n_{0};
};

}  // namespace gripfarm
