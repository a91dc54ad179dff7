#pragma once
// The phase tests' scene: a bundled scenario's design set up as simulate_gripper sets it up for
// the descent (its plan, the scene in the plan's start pose, the run's clock), so that each
// phase can be run and checked on its own.

#include <memory>

#include "common/genes.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/gripper_scene.hpp"
#include "worker/phases/descent.hpp"
#include "worker/trace.hpp"

namespace gripfarm::test {

struct PhaseScene {
  PhaseScene(const Scenario& scenario, const Genes& genes)
      : s(scenario),
        object_mm(ObjectShape::from_spec(s.object, 1.0)),
        symmetric(s.simulation.use_symmetry && object_mm.mirror_symmetric()),
        plan(plan_descent(s, genes, object_mm, !symmetric)),
        scene(std::make_unique<GripperScene>(
            s, plan.start, symmetric, ObjectShape::from_spec(s.object, kMetresPerMm), plan.vy_m_s,
            s.material.density_kg_m3 * genes.l1_mm * genes.w1_mm * s.material.thickness_mm *
                1e-9 * s.environment.gravity_m_s2,
            s.object.mass_g * 1e-3)),
        clock(plan.start_time_s) {
    scene->set_time_step(s.simulation.time_step_s);
  }
  Scenario s;
  ObjectShape object_mm;
  bool symmetric;
  DescentPlan plan;
  std::unique_ptr<GripperScene> scene;
  SimClock clock;
};

}  // namespace gripfarm::test
