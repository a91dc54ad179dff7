#include "worker/simulate.hpp"

#include <algorithm>
#include <stdexcept>

#include "common/buildability.hpp"
#include "common/lift_verdict.hpp"
#include "common/object_shape.hpp"
#include "worker/fitness.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/half_model.hpp"
#include "worker/phases/descent.hpp"
#include "worker/phases/hold.hpp"
#include "worker/phases/lift.hpp"
#include "worker/phases/phase.hpp"
#include "worker/phases/pull.hpp"
#include "worker/phases/strain_tracker.hpp"
#include "worker/phases/trace_recorder.hpp"

namespace gripfarm {

namespace {

/// What a run has measured across its phases so far, and the results it ends with.
class RunTally {
 public:
  /// Starts with the run's clock (its start time) and the solver warnings so far.
  RunTally(const Scenario& s, const SimClock& clock)
      : s_(s),
        clock_(clock),
        start_time_s_(clock.time_s()),
        warnings_before_(ode_solver_warnings()) {}

  /// A phase's largest push of the robot (N).
  void add_push(double peak_push_n) { peak_push_n_ = std::max(peak_push_n_, peak_push_n); }
  /// A phase's largest joint strain.
  void add_strain(const StrainReport& strain) { strain_.add(strain); }
  double peak_push_n() const { return peak_push_n_; }
  const StrainReport& strain() const { return strain_.report; }

  /// Each phase's wall time, as far as the run got.
  PhaseTimes wall;

  /// The penalty of a run a phase ended with `end`, with what the run measured so far.
  EvalResult stopped(PhaseEnd end, double remaining_mm = 0) const {
    EvalResult r = stopped_result(s_, end, remaining_mm, strain_.report);
    r.simulated = true;
    r.steps = clock_.steps();
    r.solver_warnings = ode_solver_warnings() - warnings_before_;
    r.sim_time_s = clock_.time_s() - start_time_s_;
    r.peak_push_n = peak_push_n_;
    r.strain = strain_.report;
    r.f_weight_n = object_weight_n(s_);
    return r;
  }
  /// A scored result of the held state (`r`), with the run's totals and its lift verdict.
  EvalResult finished(EvalResult r) const {
    r.steps = clock_.steps();
    r.solver_warnings = ode_solver_warnings() - warnings_before_;
    r.sim_time_s = clock_.time_s() - start_time_s_;
    r.phase_wall = wall;
    r.strain = strain_.report;
    r.lift = lifts(s_, r);
    return r;
  }

 private:
  const Scenario& s_;
  const SimClock& clock_;
  double start_time_s_;
  long long warnings_before_;
  double peak_push_n_{0};
  StrainTracker strain_;
};

}  // namespace

EvalResult simulate_gripper(const Scenario& s, const Genes& genes, const TraceSink& trace_sink,
                            int trace_every) {
  if (!s.is_gripper())
    throw std::invalid_argument("simulate_gripper: scenario objective is not gripper");
  check_gene_ranges(genes, "genes");  // direct callers (tests, benches) too, not only evaluate()

  // 1. The pre-checks: a design that fails one is not simulated.
  if (const auto failed = precheck(s, genes)) {
    if (graded_reason(failed->reason))
      return graded_penalty_result(failed->reason, failed->penalty, failed->grade);
    return penalty_result(failed->reason, failed->penalty);
  }

  // The scene: the gripper where its free fall ends, over the object.
  const ObjectShape object_mm = ObjectShape::from_spec(s.object, 1.0);
  const ObjectShape object_m = ObjectShape::from_spec(s.object, kMetresPerMm);
  const bool symmetric = s.simulation.use_symmetry && object_mm.mirror_symmetric();
  const DescentPlan plan = plan_descent(s, genes, object_mm, !symmetric);
  const double middle_weight = s.material.density_kg_m3 * genes.l1_mm * genes.w1_mm *
                               s.material.thickness_mm * 1e-9 * s.environment.gravity_m_s2;
  GripperScene scene(s, plan.start, symmetric, object_m, plan.vy_m_s, middle_weight,
                     s.object.mass_g * 1e-3);
  SimClock clock(plan.start_time_s);
  RunTally run(s, clock);
  scene.set_time_step(s.simulation.time_step_s);
  TraceRecorder trace(trace_sink, trace_every, genes.l1_mm, genes.w1_mm);
  trace.record(scene, clock, "descent");

  // 2. The descent.
  const DescentResult descent = run_descent(scene, s, plan, clock, trace);
  run.add_push(descent.peak_push_n);
  run.add_strain(descent.strain);
  run.wall.descent_s = descent.wall_s;
  if (descent.end == PhaseEnd::kPushLimit) {
    EvalResult r = run.stopped(descent.end, descent.remaining_mm);
    r.phase_wall = run.wall;  // of the runs a phase stopped, only this one reports its wall time
    return r;
  }
  if (descent.end != PhaseEnd::kCompleted) return run.stopped(descent.end);

  // 3. The hold, at rest at the lowest position.
  const HoldResult hold = run_hold(scene, s, clock, trace);
  run.add_push(hold.peak_push_n);
  run.add_strain(hold.strain);
  run.wall.hold_s = hold.wall_s;
  if (hold.end != PhaseEnd::kCompleted) return run.stopped(hold.end);

  // 4. The post-checks on the held state, then the thesis' force-closure figure.
  EvalResult r = held_result(s, hold.held, run.peak_push_n());
  if (fails_post_checks(r, s, object_mm, hold.held)) return run.finished(r);
  r.thesis_fitness = thesis_fitness(r);

  // 5. The pull-out, lift then pull: how much load the gripper really holds.
  const LiftResult lift = run_lift(scene, s, clock, trace);
  run.add_strain(lift.strain);
  run.wall.lift_s = lift.wall_s;
  PullResult pull;
  if (lift.end == PhaseEnd::kCompleted) {
    pull = run_pull(scene, s, clock, trace);
    run.add_strain(pull.strain);
    run.wall.pull_s = pull.wall_s;
  }
  trace.record(scene, clock, "pull");  // the pull-out's closing frame, also when the lift ended it
  if (lift.end == PhaseEnd::kUnstable || pull.end == PhaseEnd::kUnstable)
    return run.stopped(PhaseEnd::kUnstable);
  r.pullout = pull.report;
  r.pullout.done = true;
  r.pullout.lift_mm = lift.lift_mm;
  r.pullout.lifted = lift.lifted;
  if (lift.end == PhaseEnd::kOverstrained) {
    penalise_overstrained_lift(r, s, run.strain());
    return run.finished(r);
  }

  // 6. The fitness of the scenario's kind.
  score_pulled(r, s, pull.f_hold_n, object_mm, hold.held);
  return run.finished(r);
}

}  // namespace gripfarm
