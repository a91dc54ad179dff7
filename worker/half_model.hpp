#pragma once
// One half of the gripper (the elements right or left of the middle element) in its own ODE
// world, with its tip contacts against the object and the table. The middle element is a
// kinematic body driven by the robot, so the halves interact only through it and are simulated
// apart (docs/model.md).

#include <memory>
#include <string>
#include <vector>

#include <ode/ode.h>

#include "common/eval_result.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/beam_chain.hpp"
#include "worker/ode_world.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {

inline constexpr double kMetresPerMm = 1e-3;

/// A sampled point on a tip: element index in the chain and offset from its centre (m).
struct TipSample {
  std::size_t element{0};
  double offset_m{0};
};

/// What one half reports at the final state (world frame, mm and N).
struct HalfOutcome {
  std::vector<ContactReport> contacts;
  Vec2 beam_end_mm, tip_end_mm;
  Vec2 root_force_n{0, 0};
  double ground_force_n{0};  ///< upward force of the ground on this half's tips
  bool penetrates{false};
};

/// A half chain of elements with its tip samples (see the file comment).
class HalfModel {
 public:
  /// Builds the half's chain in its rest pose (side +1 right, -1 left), moving at `initial_vy`.
  HalfModel(const Scenario& s, const HalfLayout& layout, double side, const ObjectShape& object_m,
            double initial_vy);

  /// Re-derives the joints' and contacts' ERP/CFM for step h (s).
  void set_time_step(double h);

  /// One step with the attachment moving at `root_vy` (m/s). The contacts of the latest step
  /// keep their constraint forces: the final state's forces are read from them.
  void step(double root_vy);

  /// Largest speed of any element's centre (m/s), to tell when the gripper has come to rest.
  double max_speed() const;

  /// False once any body left the scene or became non-finite.
  bool sane(double limit_m) const;

  /// False when the final state left the model's validity: a joint pulled apart by more than 5 %
  /// of an element, or a tip sample's centre inside the object (the tip went through its
  /// surface) now or before the last step. These happen only when the kinematic drive jams the
  /// gripper into the object.
  bool valid_final_state() const;

  /// Contacts, forces and end positions of the final state (the last step's contacts).
  HalfOutcome outcome(double mu, const std::string& side_name) const;

  /// Appends this half's element poses (mm, deg) to a trace frame.
  void append_trace(TraceFrame& frame, const std::string& side_name) const;

  /// Position of E (the middle element's centre), mm.
  Vec2 root_position_mm() const;

 private:
  /// Contacts start `margin` before touching, so a point resting at a tiny equilibrium depth keeps
  /// its contact row between steps instead of switching it on and off every step.
  void add_contact(std::size_t sample, bool ground, const Vec2& p, const SurfacePoint& q);
  Vec2 to_m(const Vec2& mm) const { return Vec2(side_ * mm.x(), mm.y()) * kMetresPerMm; }

  OdeWorld world_;
  double side_;
  const ObjectShape& object_;
  int tip_begin_;
  dBodyID root_{nullptr};
  std::unique_ptr<BeamChain> chain_;
  std::vector<TipSample> samples_;
  struct ActiveContact {
    std::size_t sample;
    bool ground;
    Vec2 position;  ///< on the contact surface, m
    Vec2 normal;    ///< outward from the object (or up from the ground)
    double depth;   ///< m
    dJointFeedback feedback;
  };
  std::vector<ActiveContact> contacts_;
  double margin_m_{0};
  double root_half_length_m_{0};
  double tip_radius_m_{0}, contact_k_{0}, contact_b_{0}, h_{0};
  SoftConstraint contact_soft_;
};

/// The left half's outcome as the mirror image of the right half's.
HalfOutcome mirror(const HalfOutcome& right, const std::string& side_name);

}  // namespace gripfarm
