// The gripper simulation against physical expectations: force balance, mirror symmetry, mass and
// friction scaling, determinism, time-step convergence, and every penalty path. The thesis'
// force-closure formula is checked here (fitness.kind = thesis); the pull-out in pullout_test.

#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "common/scenario.hpp"
#include "tests/worker/bundled_designs.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {
namespace {

using test::bundled;
using test::simulate_example;
using test::simulate_genes;

double gripper_weight_n(const Scenario& s, const Genes& g) {
  const auto& n = s.elements;
  const double volume_mm3 =
      s.material.thickness_mm * (n.upper * g.l1_mm * g.w1_mm + 2 * n.vertical * g.l2_mm * g.w2_mm +
                                 2 * n.tip * g.l3_mm * g.w3_mm);
  return s.material.density_kg_m3 * volume_mm3 * 1e-9 * s.environment.gravity_m_s2;
}

const std::vector<std::string> kScenarios{"cylinder", "sphere", "prism45", "prism30",
                                          "prism15",  "box",    "polygon"};

const std::string kThesisKind = "fitness.kind=thesis";

TEST(Simulate, EveryBundledExampleDesignTouchesItsObjectAndScores) {
  for (const std::string& name : kScenarios) {
    const EvalResult r = simulate_example(name, {kThesisKind});
    EXPECT_FALSE(r.penalised) << name << ": " << reason_code(r.reason);
    EXPECT_TRUE(r.simulated) << name;
    EXPECT_FALSE(r.contacts.empty()) << name;
    EXPECT_GT(r.f_support_n, 0) << name;
    EXPECT_DOUBLE_EQ(r.fitness, r.f_weight_n / r.f_support_n) << name;
    EXPECT_EQ(r.thesis_fitness, r.fitness) << name;
  }
}

TEST(Simulate, ContactForcesBalanceTheDriveAndTheGrippersWeightAtTheFinalState) {
  for (const char* name : {"cylinder", "box", "prism45", "polygon"}) {
    const Scenario s = bundled(name);
    const EvalResult r = simulate_gripper(s, test::thesis_example_genes(s.name));
    ASSERT_FALSE(r.contacts.empty()) << name;
    // Forces on the gripper: drive + object contacts + table + gravity = 0.
    double fx = r.drive_force_n[0],
           fy = r.drive_force_n[1] + r.ground_force_n - gripper_weight_n(s, test::thesis_example_genes(s.name));
    double scale = gripper_weight_n(s, test::thesis_example_genes(s.name));
    for (const ContactReport& c : r.contacts) {
      fx -= c.normal_force_n * c.normal[0];  // c.normal is the push on the object
      fy -= c.normal_force_n * c.normal[1];
      scale = std::max(scale, c.normal_force_n);
    }
    EXPECT_NEAR(fx, 0, 0.01 * scale) << name;
    EXPECT_NEAR(fy, 0, 0.01 * scale) << name;
  }
}

TEST(Simulate, MirrorSymmetricDesignGivesMirrorSymmetricContactsWhenBothHalvesAreSimulated) {
  // A symmetric hexagon, simulated as two independent halves (no symmetry shortcut).
  const std::vector<std::string> hexagon{
      "object={\"type\":\"polygon\",\"mass_g\":8,\"mu\":0.7,"
      "\"points_mm\":[[-12,0],[12,0],[16,16],[10,34],[-10,34],[-16,16]]}",
      "simulation.use_symmetry=false"};
  const Scenario s = bundled("polygon", hexagon);
  const EvalResult r = simulate_gripper(s, test::thesis_example_genes(s.name));
  ASSERT_FALSE(r.contacts.empty());
  std::vector<const ContactReport*> left, right;
  for (const auto& c : r.contacts) (c.side == "left" ? left : right).push_back(&c);
  ASSERT_EQ(left.size(), right.size());
  for (std::size_t i = 0; i < left.size(); ++i) {
    EXPECT_EQ(left[i]->index, right[i]->index);
    EXPECT_NEAR(left[i]->normal_force_n, right[i]->normal_force_n, 1e-6 * right[i]->normal_force_n);
    EXPECT_NEAR(left[i]->position_mm[0], -right[i]->position_mm[0], 1e-6);
    EXPECT_NEAR(left[i]->position_mm[1], right[i]->position_mm[1], 1e-6);
  }
  EXPECT_NEAR(r.tip_left_mm[0], -r.tip_right_mm[0], 1e-6);
  EXPECT_NEAR(r.drive_force_n[0], 0, 1e-6 * std::abs(r.drive_force_n[1]));
}

TEST(Simulate, EveryRestingContactPushesWithTheContactStiffnessTimesItsDepth) {
  // The contact is a spring-damper (ODE's ERP/CFM from k_c and b_c): at the held, resting final
  // state the damper carries nothing, so F_n = k_c * depth. Checked at two stiffnesses, the
  // depth must follow.
  int checked = 0;
  for (const std::string& name : kScenarios) {
    for (const double k : {1e4, 1e5}) {
      const Scenario s = bundled(name, {"contact.stiffness_n_m=" + std::to_string(k), kThesisKind});
      const EvalResult r = simulate_gripper(s, test::thesis_example_genes(s.name));
      if (r.penalised) continue;  // a stiffer contact may turn a design into a penalty
      for (const ContactReport& c : r.contacts) {
        if (c.depth_mm <= 0) continue;  // inside the margin, not pushing
        EXPECT_NEAR(c.normal_force_n, k * c.depth_mm * 1e-3, 1e-4 * c.normal_force_n)
            << name << " k " << k << " " << c.side << " sample " << c.index;
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 2 * static_cast<int>(kScenarios.size()));  // most designs still hold
}

TEST(Simulate, AnAsymmetricObjectIsSimulatedWithBothHalvesNotAMirror) {
  // The polygon's left and right faces differ, so the shortcut (one half mirrored) must not be
  // taken even though use_symmetry is on: the two halves' contacts differ.
  const Scenario s = bundled("polygon", {kThesisKind});
  ASSERT_TRUE(s.simulation.use_symmetry);
  const EvalResult r = simulate_gripper(s, test::thesis_example_genes(s.name));
  ASSERT_FALSE(r.penalised);
  double left_n = 0, right_n = 0;
  for (const ContactReport& c : r.contacts)
    (c.side == "left" ? left_n : right_n) += c.normal_force_n;
  ASSERT_GT(left_n, 0);
  ASSERT_GT(right_n, 0);
  EXPECT_GT(std::abs(left_n - right_n), 0.1 * right_n) << left_n << " vs " << right_n;
  EXPECT_GT(std::abs(r.tip_left_mm[0] + r.tip_right_mm[0]), 0.01);
}

TEST(Simulate, SymmetryShortcutAgreesWithTheFullModel) {
  const EvalResult half = simulate_example("cylinder", {kThesisKind});
  const EvalResult full =
      simulate_example("cylinder", {"simulation.use_symmetry=false", kThesisKind});
  EXPECT_NEAR(full.fitness, half.fitness, 1e-6 * half.fitness);
  EXPECT_EQ(full.contacts.size(), half.contacts.size());
}

TEST(Simulate, SupportDoesNotDependOnTheObjectsMassSoFitnessScalesWithIt) {
  const EvalResult light = simulate_example("cylinder", {"object.mass_g=10", kThesisKind});
  const EvalResult heavy = simulate_example("cylinder", {"object.mass_g=25", kThesisKind});
  EXPECT_EQ(light.f_support_n, heavy.f_support_n);
  EXPECT_NEAR(heavy.fitness / light.fitness, 2.5, 1e-12);
}

TEST(Simulate, MoreFrictionNeverRaisesFitness) {
  for (const char* name : {"cylinder", "box", "prism30"}) {
    double previous = std::numeric_limits<double>::infinity();
    for (const char* mu : {"0", "0.2", "0.5", "0.72", "1.0"}) {
      const EvalResult r = simulate_example(name, {std::string("object.mu=") + mu, kThesisKind});
      if (r.penalised) continue;
      EXPECT_LE(r.fitness, previous) << name << " mu " << mu;
      previous = r.fitness;
    }
  }
}

TEST(Simulate, SameInputGivesBitIdenticalOutput) {
  for (const char* name : {"cylinder", "polygon"}) {
    EvalResult a = simulate_example(name);
    EvalResult b = simulate_example(name);
    a.wall_time_s = b.wall_time_s = 0;
    a.phase_wall = b.phase_wall = PhaseTimes{};
    EXPECT_EQ(to_json(a).dump(), to_json(b).dump()) << name;
  }
}

TEST(Simulate, HalvingTheTimeStepChangesEachExampleFitnessByUnderTwoPercent) {
  for (const std::string& name : kScenarios) {
    const Scenario s = bundled(name, {kThesisKind});
    const EvalResult coarse = simulate_gripper(s, test::thesis_example_genes(s.name));
    const Scenario fine_s = bundled(
        name,
        {kThesisKind, "simulation.time_step_s=" + std::to_string(s.simulation.time_step_s / 2)});
    const EvalResult fine = simulate_gripper(fine_s, test::thesis_example_genes(s.name));
    ASSERT_FALSE(coarse.penalised) << name;
    ASSERT_FALSE(fine.penalised) << name;
    EXPECT_NEAR(fine.fitness / coarse.fitness, 1.0, 0.02) << name;
  }
}

TEST(Simulate, SkippingTheFreeDescentDoesNotChangeTheResult) {
  for (const char* name : {"box", "prism15", "prism45"}) {
    const EvalResult skipped = simulate_example(name, {kThesisKind});
    const EvalResult full =
        simulate_example(name, {"simulation.approach_clearance_mm=1000", kThesisKind});
    EXPECT_GT(full.steps, skipped.steps) << name;
    EXPECT_NEAR(full.fitness / skipped.fitness, 1.0, 0.02) << name;
  }
}

// Penalty paths, each reached with crafted genes.

TEST(Penalties, TipCrossingIsDecidedWithoutSimulating) {
  // c - a = 3*6 - 0 >= 5*2/2: the straight tips reach past the centre line.
  const EvalResult r = simulate_genes("cylinder", "2,3,10,3,6,3,0,0");
  EXPECT_EQ(r.reason, Reason::kTipCrossing);
  EXPECT_EQ(r.fitness, 370);
  EXPECT_FALSE(r.simulated);
  EXPECT_EQ(r.steps, 0);
}

TEST(Penalties, UpperEdgeHitOnABoxIsDecidedWithoutSimulating) {
  // n_upper*l1/2 + a = 10 <= 14 (half the box width): the beams come down on the lid.
  const EvalResult r = simulate_genes("box", "4,3,10,3,3,3,0,80");
  EXPECT_EQ(r.reason, Reason::kUpperEdgeHit);
  EXPECT_EQ(r.fitness, 100);
  EXPECT_FALSE(r.simulated);
}

TEST(Penalties, BeamsReachingIntoTheCylinderAreAnUpperEdgeHit) {
  const EvalResult r = simulate_genes("cylinder", "7,3,10,3,5,3,0,30");
  EXPECT_EQ(r.reason, Reason::kUpperEdgeHit);
  EXPECT_TRUE(r.simulated);
  EXPECT_EQ(r.fitness, 100);
}

TEST(Penalties, InwardBeamsCrossingTheCentreLineAreABeamCrossing) {
  // alpha = -20: the beams lean inwards past x = 0; the tips point outwards so the pre-check
  // passes. A small sphere keeps the beams clear of the object.
  const EvalResult r = simulate_genes("sphere", "4,3,10,3,5,3,-20,100", {"object.radius_mm=3"});
  EXPECT_EQ(r.reason, Reason::kBeamCrossing);
  EXPECT_EQ(r.fitness, 380);
  EXPECT_LT(r.beam_end_right_mm[0], 0);
}

TEST(Penalties, TipsThatSagPastEachOtherAreATipsCrossing) {
  // Outward-splayed beams swing inwards under gravity; the inward tips end 0.6 mm short of the
  // centre line at rest, so the pre-check passes and the sag makes them cross.
  const EvalResult r = simulate_genes("sphere", "4,3,8,3,9.8,3,30,30",
                                      {"object.radius_mm=2", "material.youngs_modulus_pa=1e6"});
  EXPECT_EQ(r.reason, Reason::kTipsCrossing);
  EXPECT_EQ(r.fitness, 380);
  EXPECT_LT(r.tip_right_mm[0], r.tip_left_mm[0]);
}

TEST(Penalties, ShortBeamsThatStayAboveTheObjectAreNotLowEnough) {
  const EvalResult r = simulate_genes("cylinder", "9,3,2,3,3,3,5,30");
  EXPECT_EQ(r.reason, Reason::kNotLowEnough);
  EXPECT_EQ(r.fitness, 70);
}

TEST(Penalties, TipsMissingTheObjectAreNoContact) {
  const EvalResult r = simulate_genes("cylinder", "9.4,3,8,3,3,3,20,20");
  EXPECT_EQ(r.reason, Reason::kNoContact);
  EXPECT_EQ(r.fitness, 350);
  EXPECT_EQ(r.f_support_n, 0);
}

TEST(Penalties, TipsDrivenIntoTheTableAreHitsGround) {
  // Long straight-down beams: the robot pushes the tips into the table.
  const EvalResult r =
      simulate_genes("cylinder", "9,3,12,3,5,3,5,35", {"environment.pos_ground_mm=85"});
  EXPECT_EQ(r.reason, Reason::kHitsGround);
  EXPECT_GT(r.ground_force_n, 0.01);
}

TEST(Penalties, AGripperJammedIntoTheObjectIsUnstableNotAHugeSupport) {
  // Splayed beams with tips pointing inwards and up: the drive rams the tips through the
  // cylinder's side and pulls the chain apart (an optimiser found this at fitness 0.027).
  const EvalResult r = simulate_genes(
      "cylinder", "0.944,5,7.28,5,5.305175328210731,4.915729103111825,20.222494367730523,0.0806");
  EXPECT_EQ(r.reason, Reason::kUnstable);
  EXPECT_EQ(r.fitness, 400);
}

TEST(Penalties, TipsRammedThroughTheBoxBeforeTheLastStepAreUnstable) {
  // Tips pointing inwards and 13 deg down, pressed onto the box's lid beside its rounded edge.
  // In the hold's 5x step (50 ms) they never come to rest: every other step leaves the tip's
  // centre line about 1 mm inside the lid and the next pushes it out again. The final state is
  // outside, but the last step started with tip centres inside the box, so the forces read from
  // it mean nothing. Held at 10 ms instead, the same design rests on the lid (fitness 0.51): what
  // this catches is the hold step driving the tips in. Found by a random search over the box
  // bounds; the genes an optimiser had found at fitness 0.077 did the same until the clamped
  // first joint became a clamped end.
  const EvalResult r = simulate_genes("box", "8.93,4.05,9.26,4.97,10.90,2.46,14.03,26.72");
  EXPECT_EQ(r.reason, Reason::kUnstable);
  EXPECT_EQ(r.fitness, 400);
}

TEST(Penalties, PenaltyValuesComeFromTheScenario) {
  const EvalResult r =
      simulate_genes("cylinder", "2,3,10,3,6,3,0,0", {"penalties.tip_crossing=123"});
  EXPECT_EQ(r.fitness, 123);
}

}  // namespace
}  // namespace gripfarm
