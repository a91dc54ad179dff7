#pragma once
// A planar chain of rigid beam elements in an ODE world, joined by revolute joints about z with
// implicit torsional spring-dampers (a pin, and an angular motor's stop at lo = hi = 0 whose
// ERP/CFM encode k and b).
// The first joint ties element 0 to a root body (or to the static world when the root is 0).

#include <vector>

#include <ode/ode.h>

#include "common/object_shape.hpp"

namespace gripfarm {

struct ChainElement {
  Vec2 start;  ///< m; the joint to the previous element (or root) sits here
  Vec2 end;    ///< m
  double width_m{0};
};

/// Bending stiffness E·I of a rectangular section w × h (I = h·w³/12), N·m².
double bending_stiffness(double youngs_modulus_pa, double width_m, double thickness_m);

/// A joint standing for half of each neighbouring element: compliance l_a/(2·EI_a) + l_b/(2·EI_b).
/// Pass ei = infinity for a rigid (clamped) side. Returns N·m/rad.
double joint_stiffness(double length_a_m, double ei_a, double length_b_m, double ei_b);

/// ERP and CFM that make an ODE constraint row act as a spring k with damper b at step h.
struct SoftConstraint {
  double erp{0};
  double cfm{0};
};
SoftConstraint spring_damper(double stiffness, double damping, double time_step_s);

/// Force-dependent slip of every friction row, (m/s)/N: a sticking contact under 0.1 N creeps at
/// 1 µm/s, nothing next to the pull-out's millimetres, but rows that are redundant (two samples
/// of one element on one flat side) no longer make ODE's LCP singular.
inline constexpr double kFrictionSlip = 1e-5;

/// How a joint pins an element's start to its parent (docs/model.md, "Joints").
enum class JointPin {
  /// An ODE ball joint: 3 rows, one of them (along z) constraining nothing in the plane.
  kBall,
  /// Two distance rows in the plane: the same pin in 2 rows (ODE's dense solver costs m³ in the
  /// rows of an island, and both halves with the object make one island of 104 joint rows).
  kPlanar,
};

class BeamChain {
 public:
  /// `stiffness[i]` (N·m/rad) belongs to the joint at element i's start. Elements are cuboids of
  /// length |end − start|, width, `thickness_m` (along z) and `density`.
  BeamChain(dWorldID world, dBodyID root, const std::vector<ChainElement>& elements,
            const std::vector<double>& stiffness, double damping, double thickness_m,
            double density_kg_m3, JointPin pin = JointPin::kBall);

  // ODE holds a pointer to root_feedback_, so the chain stays where it was built.
  BeamChain(const BeamChain&) = delete;
  BeamChain& operator=(const BeamChain&) = delete;

  /// Re-derives every joint's ERP/CFM for the step size (they depend on it).
  void set_time_step(double time_step_s);
  /// Changes the joints' torsional damping (N·m·s/rad); takes effect at the next set_time_step.
  void set_damping(double damping) { damping_ = damping; }

  std::size_t size() const { return bodies_.size(); }
  dBodyID body(std::size_t i) const { return bodies_[i]; }
  double length(std::size_t i) const { return lengths_[i]; }
  double width(std::size_t i) const { return widths_[i]; }

  /// World position of the point at signed distance s from element i's centre along its axis.
  Vec2 point(std::size_t i, double s) const;
  Vec2 start(std::size_t i) const { return point(i, -lengths_[i] / 2); }
  Vec2 end(std::size_t i) const { return point(i, lengths_[i] / 2); }
  Vec2 centre(std::size_t i) const;
  /// Element i's axis angle from world +x, rad.
  double angle(std::size_t i) const;

  /// Force (N) the root exerted on element 0 during the last step.
  Vec2 root_force() const;

  /// Bending moment (N·m) in the spring of the joint at element i's start: k·θ, θ its angle from
  /// the rest pose (ODE's implicit spring row holds exactly k·θ at equilibrium).
  double joint_moment(std::size_t i) const;
  /// Joint i's angle from its rest pose, rad (element i against the previous one or the root).
  double joint_angle(std::size_t i) const;

  /// Before every world step: the springs' motors read their angles from here (user mode).
  void update_spring_angles();
  /// After every world step: z, out-of-plane velocities and tilts back to exactly zero.
  void project_to_plane();

 private:
  std::vector<dBodyID> bodies_;
  dBodyID root_{nullptr};
  JointPin pin_;
  std::vector<dJointID> springs_;    ///< the joints' angular springs (one-axis motors about z)
  std::vector<Vec2> rest_rotation_;  ///< each joint's rest rotation, (cos θ/2, sin θ/2)
  std::vector<double> lengths_, widths_, stiffness_;
  double damping_{0};
  /// The root joint's pin rows: a ball's feedback, or each distance row's.
  dJointFeedback root_feedback_[2]{};
};

}  // namespace gripfarm
