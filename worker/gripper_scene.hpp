#pragma once
// The simulated scene: one ODE world holding the gripper's simulated halves (the right one only
// when the mirror image stands for the left), the object and the table, stepped together. In the
// solid contact model the object rests free on the table from the start and the halves touch
// each other (or the mirror plane).

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/half_model.hpp"
#include "worker/object_body.hpp"
#include "worker/ode_world.hpp"
#include "worker/trace.hpp"

namespace gripfarm {

class GripperScene {
 public:
  /// Builds the halves in the pose `start` moving at `initial_vy` (m/s). `symmetric`: simulate
  /// the right half only; `middle_weight_n` is the weight of the held middle element.
  /// `object_mass_kg`: the solid model's free object.
  GripperScene(const Scenario& s, const HalfLayout& start, bool symmetric,
               const ObjectShape& object_m, double initial_vy, double middle_weight_n,
               double object_mass_kg);

  void set_time_step(double h);
  void set_joint_damping(double damping);
  /// See HalfModel::set_speculative_margin.
  void set_speculative_margin(double margin_m);
  /// See HalfModel::enable_beam_contacts.
  void enable_beam_contacts();

  /// One step of h (s) with E moving at root_vy (m/s); object contacts with friction `mu`
  /// (0: frictionless), the table present or not.
  void step(double root_vy, double mu, bool table);

  /// Holds E still until at rest, stepped at time_step_s × settle_step_factor (the implicit
  /// springs allow it: a larger step only speeds up the approach to the same static equilibrium),
  /// at most settle_s; then restores the step `h`. Each step ticks `clock`; `after_step` is
  /// called after each step. Returns false if the scene became insane.
  bool settle(const SimulationSpec& sim, double h, double mu, SimClock& clock,
              const std::function<void()>& after_step);

  bool symmetric() const { return halves_.size() == 1; }
  const HalfModel& right() const { return *halves_.front(); }
  const HalfModel& left() const { return *halves_.back(); }

  double max_speed() const;
  /// False once any body left the scene or turned non-finite.
  bool sane() const;
  bool valid_final_state() const;
  /// The robot's force on the gripper at E during the last step (N).
  Vec2 drive_force() const;
  /// Position of E, mm.
  Vec2 root_position_mm() const { return halves_.front()->root_position_mm(); }

  // The pull-out (docs/model.md).
  /// For the pull-out: the object free with its weight off but a small rest share, damped;
  /// under symmetry it carries half the mass on a vertical slider.
  void release_object(double mass_kg);
  /// The largest bending strain of any joint now, and where ("right" or "left").
  std::pair<JointStrain, const char*> max_joint_strain(const MaterialSpec& material) const;
  /// The largest normal force of any object contact in the last step (N).
  double largest_contact_force() const;
  /// Pulls the object down at speed_m_s from now on (without its rest weight). Its sideways
  /// motion and rotation stay free and damped: the pull is quasi-static, the object's inertia
  /// plays no part in what the gripper holds.
  void pull_object(double speed_m_s) { object_.pull_down(speed_m_s); }
  /// Force of the whole gripper on the whole object during the last step (N).
  Vec2 load_on_object() const;
  /// Sum of all tip contacts' normal forces on the object during the last step (N).
  double normal_force_on_object() const;
  /// Their upward component on the object (N).
  double normal_lift_on_object() const;
  bool touches_object() const;
  /// See HalfModel::beams_inside_object.
  bool beams_inside_object() const;
  /// Largest slide of any touching contact since the last reset (m).
  double max_slip() const;
  void reset_slip();
  const ObjectBody& object() const { return object_; }

  /// A trace frame of the current state.
  TraceFrame frame(double time_s, const char* phase, double l1_mm, double w1_mm) const;

 private:
  OdeWorld world_;
  ObjectBody object_;
  std::vector<std::unique_ptr<HalfModel>> halves_;
  double middle_weight_n_;
  double scene_limit_m_;
  /// The two halves' elements touch each other (asymmetric solid model; frictionless).
  void add_contacts_between_halves();

  double mu_table_;
  bool solid_;
  double margin_m_;
  double gravity_;
  double contact_k_, contact_b_;
  SoftConstraint table_soft_;
  double h_{0};
};

}  // namespace gripfarm
