#pragma once
// One half of the gripper (the elements right or left of the middle element) in an ODE world,
// with its contacts against the object, the table and (under mirror symmetry) the mirror plane.
// The middle element is a kinematic body driven by the robot. Two contact models
// (docs/model.md, "Contact"): solid capsules of every element's width, or the thesis' tip
// samples.

#include <memory>
#include <string>
#include <vector>

#include <ode/ode.h>

#include "common/eval_result.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/beam_chain.hpp"
#include "worker/object_body.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

inline constexpr double kMetresPerMm = 1e-3;

/// A thesis-model contact point: element index in the chain, offset from its centre (m), and
/// the radius of its disc (half the element's width).
struct TipSample {
  std::size_t element{0};
  double offset_m{0};
  double radius_m{0};
};

/// One element as a capsule in the world (m): the body, its centre line a -> b and its radius.
struct Capsule {
  dBodyID body{nullptr};
  Vec2 a, b;
  double radius{0};
};

/// What one half reports at the final state (world frame, mm and N).
struct HalfOutcome {
  std::vector<ContactReport> contacts;
  Vec2 beam_end_mm, tip_end_mm;
  Vec2 root_force_n{0, 0};
  double ground_force_n{0};  ///< upward force of the ground on this half
  bool penetrates{false};
};

/// The largest joint strain of a half at one moment (docs/model.md, "Strain").
struct JointStrain {
  double strain{0};
  int joint{0};
};

/// A half chain of elements with its contacts (see the file comment).
class HalfModel {
 public:
  /// Builds the half's chain in `world` in its rest pose (side +1 right, -1 left), moving at
  /// `initial_vy`; its contacts go into `contacts` (emptied by the caller after each step).
  /// `mirror_plane`: the half stands for both (mirror symmetry), so its elements touch the
  /// plane x = 0 as they would touch their mirror images. `pin`: how its joints pin the
  /// elements together (BeamChain).
  HalfModel(dWorldID world, dJointGroupID contacts, const Scenario& s, const HalfLayout& layout,
            double side, const ObjectBody& object, double initial_vy, bool mirror_plane,
            JointPin pin);

  /// Re-derives the joints' and contacts' ERP/CFM for step h (s).
  void set_time_step(double h);
  /// From now on, object contacts are made `margin_m` before touching and let the surfaces
  /// close that gap within a step (speculative contacts): for the pull-out, whose object moves
  /// far more per step than the descent's contact margin.
  void set_speculative_margin(double margin_m) { speculative_margin_m_ = margin_m; }
  /// Thesis model: from now on the top and vertical beams touch the object too (three discs per
  /// element), for the pull-out. The solid model has every element touching all along.
  void enable_beam_contacts() { beam_contacts_ = true; }
  /// Changes the joints' damping (N·m·s/rad) from the next set_time_step on.
  void set_joint_damping(double damping) { chain_->set_damping(damping); }

  /// Makes this step's contacts with the object (friction `mu`, 0 for none) and, when `table`,
  /// with the table, and sets the attachment's velocity (m/s). The contacts of the latest step
  /// keep their constraint forces: the final state's forces are read from them.
  void prepare_step(double root_vy, double mu, bool table);
  /// Adds a frictionless contact between two elements of different halves (asymmetric model),
  /// made by the scene; `normal` points from `other` towards `mine`.
  void add_element_contact(dBodyID mine, dBodyID other, const Vec2& at, const Vec2& normal,
                           double gap);

  /// After a step of h seconds: keeps each site's normal force (the next step's friction bound)
  /// and adds each touching contact's slide to that site's slip.
  void after_step(double h);
  /// Largest slip of any contact site since the last reset (m).
  double max_slip() const;
  void reset_slip();

  /// Force the gripper exerted on the object during the last step (N, world frame), each
  /// contact's friction counted up to mu times its own normal force of that step.
  Vec2 force_on_object() const;
  /// Sum of the normal forces between this half and the object in the last step (N).
  double normal_force_on_object() const;
  /// The same forces' upward component on the object (N): what holds it without friction.
  double normal_lift_on_object() const;
  /// True when some contact pressed on the object during the last step.
  bool touches_object() const;
  /// Largest normal force of any object contact in the last step (N).
  double largest_contact_force() const;

  /// Largest speed of any element's centre (m/s), to tell when the gripper has come to rest.
  double max_speed() const;

  /// False once any body left the scene or became non-finite.
  bool sane(double limit_m) const;

  /// False when the final state left the model's validity: a joint pulled apart by more than 5 %
  /// of an element, or a contact point's centre (a tip sample's, or any element's centre line in
  /// the solid model) inside the object, now or before the last step. These happen only when the
  /// drive jams the gripper into the object.
  bool valid_final_state() const;

  /// True when a top or vertical beam's centre line (five points per element) lies inside the
  /// object.
  bool beams_inside_object() const;

  /// The largest bending strain of this half's joints now (material: E and thickness).
  JointStrain max_joint_strain(const MaterialSpec& material) const;

  /// The elements from the first vertical one on, as capsules (for contacts between halves).
  std::vector<Capsule> lower_capsules() const;

  /// Contacts, forces and end positions of the final state (the last step's contacts).
  HalfOutcome outcome(double mu, const std::string& side_name) const;

  /// Appends this half's element poses (mm, deg) to a trace frame.
  void append_trace(TraceFrame& frame, const std::string& side_name) const;

  /// Force (N) the attachment exerted on this half during the last step.
  Vec2 root_force() const { return chain_->root_force(); }

  /// Position of E (the middle element's centre), mm.
  Vec2 root_position_mm() const;

 private:
  enum class ContactKind { kObject, kTable, kMirror, kOtherHalf };
  /// Where a contact acts: an id for its friction bound and slip (a thesis sample, or a solid
  /// element's end or feature projection), the body and its radius.
  struct Site {
    std::size_t id;
    dBodyID body;
    double radius;
  };
  void prepare_thesis_contacts(double mu, bool table);
  void prepare_solid_contacts(double mu, bool table);
  /// Contacts start `margin` before touching, so a point resting at a tiny equilibrium depth keeps
  /// its contact row between steps instead of switching it on and off every step.
  void add_contact(const Site& site, ContactKind kind, const Vec2& p, const SurfacePoint& q,
                   double mu);
  /// Element i of the chain (i < size) or, for i == size, the right or left half of the middle
  /// element held by the robot, as a capsule in the world.
  Capsule capsule(std::size_t i) const;
  Vec2 to_m(const Vec2& mm) const { return Vec2(side_ * mm.x(), mm.y()) * kMetresPerMm; }

  dWorldID world_;
  dJointGroupID group_;
  double side_;
  const ObjectBody& object_;
  int tip_begin_;
  int vertical_begin_;
  bool solid_;
  bool mirror_plane_;
  dBodyID root_{nullptr};
  std::unique_ptr<BeamChain> chain_;
  double middle_width_m_{0};
  std::vector<TipSample> samples_;  ///< thesis model: the tips' samples, then the beams'
  std::size_t tip_samples_{0};
  bool beam_contacts_{false};
  std::size_t sites_per_element_{0};  ///< solid model: 2 ends + one per object feature
  std::vector<Vec2> features_;  ///< scratch: the object's features in the world, this step
  struct ActiveContact {
    std::size_t site;
    ContactKind kind;
    dBodyID body;
    Vec2 position;  ///< on the contact surface, m
    Vec2 normal;    ///< outward from the object (or up from the ground, or +x off the plane)
    double depth;   ///< m
    dJointFeedback feedback;
    /// Normal force on the gripper, N (0 for a contact within the margin, not yet touching).
    double normal_force() const;
  };
  std::vector<ActiveContact> contacts_;
  std::vector<double> slip_m_;         ///< per site
  std::vector<double> last_normal_n_;  ///< per site: object contact's normal force, last step
  double margin_m_{0};
  double speculative_margin_m_{0};
  /// How far outside the object a site still gets a contact row (speculative in the pull-out).
  double object_reach_m() const {
    return speculative_margin_m_ > 0 ? speculative_margin_m_ : margin_m_;
  }
  double mu_{0};  ///< friction coefficient of the latest step
  double root_half_length_m_{0};
  double tip_radius_m_{0}, contact_k_{0}, contact_b_{0}, h_{0};
  SoftConstraint contact_soft_;
};

/// The left half's outcome as the mirror image of the right half's.
HalfOutcome mirror(const HalfOutcome& right, const std::string& side_name);

}  // namespace gripfarm
