// The solid contact model (docs/model.md, "A gripper you can build"): the buildability
// pre-checks with widths, the mirror plane, every element solid in every frame, the robot's
// force limit, the strain limit and the lift verdict. Expected values are derived by hand from
// the genes (closed-form geometry), not read from the simulation.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "bundled_designs.hpp"
#include "common/gripper_geometry.hpp"
#include "common/object_shape.hpp"
#include "common/scenario.hpp"
#include "worker/simulate.hpp"

namespace gripfarm {
namespace {

using test::solid_bundled;

constexpr double kDeg = std::numbers::pi / 180;

/// The cylinder best of a run before the solid model (the buildable-gripper issue): its 5 mm
/// tips overlap at rest.
const Genes kFusedTips = Genes::parse_csv(
    "0.944693804059073,4.998449652533899,7.987131680136966,4.999713854990003,"
    "5.999387675710412,4.999443694420511,21.73943085556329,39.364106771230915");

/// x of the right tip's end at rest, by the thesis' own formula: top half-width plus the
/// vertical beam's outward shift a minus the tip's inward reach c (MODEL.md §5).
double rest_tip_end_x(const Scenario& s, const Genes& g) {
  const double a = std::sin(g.alpha_deg * kDeg) * s.elements.vertical * g.l2_mm;
  const double c = std::cos((g.beta_deg - g.alpha_deg) * kDeg) * s.elements.tip * g.l3_mm;
  return s.elements.upper * g.l1_mm / 2 + a - c;
}

/// The l1 that puts the tips' inner edges `gap` apart at rest (the tip end is the innermost
/// point of a tip pointing inwards, its end cap of radius w3/2 the innermost edge).
double l1_for_gap(const Scenario& s, Genes g, double gap) {
  const double other = rest_tip_end_x(s, g) - s.elements.upper * g.l1_mm / 2;
  return ((gap + g.w3_mm) / 2 - other) / (s.elements.upper / 2.0);
}

double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

TEST(SolidPrecheck, TheFusedTipsOfTheOldCylinderBestAreRefusedWithTheirGrade) {
  const Scenario s = solid_bundled("cylinder");
  const EvalResult r = simulate_gripper(s, kFusedTips);
  EXPECT_EQ(r.reason, Reason::kTipGap);
  EXPECT_FALSE(r.simulated);
  EXPECT_EQ(r.steps, 0);
  // Gap between the inner edges: twice (tip end x - w3/2); the grade v / (v + R).
  const double gap = 2 * (rest_tip_end_x(s, kFusedTips) - kFusedTips.w3_mm / 2);
  ASSERT_LT(gap, -4.9);  // the measurement: about 5 mm of overlap
  const double v = s.build.min_gap_mm - gap;
  EXPECT_NEAR(r.grade, v / (v + s.object.radius_mm), 1e-12);
  EXPECT_NEAR(r.fitness, s.penalties.tip_gap + r.grade, 1e-12);
  EXPECT_FALSE(r.lift);
}

TEST(SolidPrecheck, TheTipGapIsDecidedAtBuildMinGapMm) {
  const Scenario s = solid_bundled("cylinder");
  for (double gap : {0.5, 2.0}) {  // on either side of a 1 mm rule, and of a 1.5 mm one
    const Scenario ruled = solid_bundled("cylinder", {"build.min_gap_mm=" + std::to_string(gap)});
    Genes g = kFusedTips;
    g.l1_mm = l1_for_gap(s, g, gap + 0.01);
    EXPECT_NE(simulate_gripper(ruled, g).reason, Reason::kTipGap) << gap;
    g.l1_mm = l1_for_gap(s, g, gap - 0.01);
    const EvalResult r = simulate_gripper(ruled, g);
    EXPECT_EQ(r.reason, Reason::kTipGap) << gap;
    EXPECT_NEAR(r.grade, 0.01 / (0.01 + s.object.radius_mm), 1e-9) << gap;
  }
}

/// The least clearance of the right half's elements from the cylinder and the table at the start
/// pose, edge to edge, by point-segment distance to the cylinder's centre.
double start_clearance(const Scenario& s, const Genes& g) {
  const HalfLayout pose = right_half_layout(g, s.elements, s.environment.pos_ground_mm);
  const Vec2 centre(0, s.object.radius_mm);
  double least = std::numeric_limits<double>::infinity();
  auto check = [&](const Vec2& a, const Vec2& b, double w) {
    least = std::min(least, point_segment_distance(centre, a, b) - s.object.radius_mm - w / 2);
    least = std::min(least, std::min(a.y(), b.y()) - w / 2);
  };
  check(pose.middle.start, pose.middle.end, pose.middle.width_mm);
  for (const ElementLayout& e : pose.elements) check(e.start, e.end, e.width_mm);
  return least;
}

TEST(SolidPrecheck, ADesignThatStartsInsideTheCylinderIsRefusedWithoutSimulating) {
  // Straight-down beams 5 mm off the axis, 60 mm long from E at 90 mm: through the cylinder.
  const Scenario s = solid_bundled("cylinder");
  // Tips pointing almost straight down, so the tips keep their build gap.
  const Genes g = Genes::parse_csv("2,3,12,3,3,3,0,80");
  const EvalResult r = simulate_gripper(s, g);
  EXPECT_EQ(r.reason, Reason::kStartsInside);
  EXPECT_FALSE(r.simulated);
  EXPECT_EQ(r.steps, 0);
  const double v = -start_clearance(s, g);
  ASSERT_GT(v, 10);
  EXPECT_NEAR(r.grade, v / (v + s.object.radius_mm), 1e-9);
}

TEST(SolidPrecheck, StartsInsideIsDecidedWhereTheStartPoseTouchesTheObject) {
  // The same beams, shorter: find the start height at which they just touch the cylinder (the
  // clearance rises with the start height) and try 0.01 mm above and below it.
  const Genes g = Genes::parse_csv("2,3,9,3,3,3,0,80");
  double lo = 50, hi = 150;
  for (int k = 0; k < 60; ++k) {
    const double mid = (lo + hi) / 2;
    const Scenario s =
        solid_bundled("cylinder", {"environment.pos_ground_mm=" + std::to_string(mid)});
    (start_clearance(s, g) < 0 ? lo : hi) = mid;
  }
  auto at = [&](double height) {
    return simulate_gripper(
        solid_bundled("cylinder", {"environment.pos_ground_mm=" + std::to_string(height)}), g);
  };
  EXPECT_NE(at(hi + 0.01).reason, Reason::kStartsInside);
  const EvalResult inside = at(lo - 0.01);
  EXPECT_EQ(inside.reason, Reason::kStartsInside);
  EXPECT_LT(inside.grade, 0.02 / (0.02 + 23.6));
}

// ---- every element solid in every frame -----------------------------------------------------

struct Segment {
  std::string side;
  int index{0};
  Vec2 a, b;
  double radius{0};
};

std::vector<Segment> segments_of(const TraceFrame& f) {
  std::vector<Segment> out;
  for (const TraceFrame::Element& e : f.elements) {
    if (e.side == "middle") continue;  // held by the robot: kinematic, checked by the contacts
    const Vec2 c(e.x_mm, e.y_mm);
    const Vec2 half = e.length_mm / 2 * Vec2(std::cos(e.angle_deg * kDeg), std::sin(e.angle_deg * kDeg));
    out.push_back(Segment{e.side, e.index, c - half, c + half, e.width_mm / 2});
  }
  return out;
}

/// The least signed distance of a segment from the object in pose (dx, dy, angle), sampled
/// densely along it (independent of the contact model's candidate points).
double sampled_clearance(const ObjectShape& object, const Segment& seg, const TraceFrame& f,
                         const Vec2& centroid) {
  const double turn = -f.object_angle_deg * kDeg;
  const Vec2 shift(f.object_dx_mm, f.object_dy_mm);
  auto to_rest = [&](const Vec2& p) {
    const Vec2 q = p - shift - centroid;
    return Vec2(centroid + Vec2(std::cos(turn) * q.x() - std::sin(turn) * q.y(),
                                std::sin(turn) * q.x() + std::cos(turn) * q.y()));
  };
  double least = std::numeric_limits<double>::infinity();
  constexpr int kSamples = 400;
  for (int k = 0; k <= kSamples; ++k) {
    const Vec2 p = seg.a + (seg.b - seg.a) * (static_cast<double>(k) / kSamples);
    least = std::min(least, object.signed_distance(to_rest(p)));
  }
  return least - seg.radius;
}

double segment_distance(const Segment& p, const Segment& q) {
  return std::min({point_segment_distance(p.a, q.a, q.b), point_segment_distance(p.b, q.a, q.b),
                   point_segment_distance(q.a, p.a, p.b), point_segment_distance(q.b, p.a, p.b)});
}

TEST(SolidContact, EveryElementOfEveryBundledBestStaysOutOfTheObjectAndTheOtherHalf) {
  for (const char* name : {"cylinder", "prism15", "prism30", "box", "polygon"}) {
    const Scenario s = solid_bundled(name);
    ASSERT_TRUE(s.example_genes.has_value()) << name;
    const ObjectShape object = ObjectShape::from_spec(s.object, 1.0);
    const Vec2 centroid = object.area_moments().centroid;
    std::vector<TraceFrame> frames;
    const EvalResult r = simulate_gripper(s, *s.example_genes,
                                          [&](const TraceFrame& f) { frames.push_back(f); }, 1);
    ASSERT_FALSE(r.penalised) << name << ": " << reason_code(r.reason);
    ASSERT_GT(frames.size(), 100u) << name;
    const bool symmetric = object.mirror_symmetric();
    const int vertical_begin = (s.elements.upper - 1) / 2;  // the top beam continues across x = 0
    double deepest = 0, closest_object = 1e9;  // over all frames: did anything press at all?
    for (const TraceFrame& f : frames) {
      // A soft contact sinks in by F / k_c: that is its modelled compliance, not a pass-through;
      // and a contact row made at the start of a step is linear in it, while an element moves
      // up to the descent's v·h (0.08 mm) in a step. Beams with no contact, or tips sampled 3·l3/8
      // apart, pass by millimetres (0.58 mm between two samples of a 15 mm tip).
      const double allowed = s.contact.margin_mm + 1e3 * f.max_contact_n / s.contact.stiffness_n_m +
                             s.environment.speed_mm_s * s.simulation.time_step_s;
      const std::vector<Segment> segs = segments_of(f);
      for (const Segment& seg : segs) {
        const double c = sampled_clearance(object, seg, f, centroid);
        closest_object = std::min(closest_object, c);
        deepest = std::max(deepest, -c);
        ASSERT_GE(c, -allowed) << name << " " << seg.side << " " << seg.index << " at t = "
                               << f.time_s << " (" << f.phase << ")";
        if (symmetric && seg.index >= vertical_begin) {
          ASSERT_GE(std::min(seg.a.x(), seg.b.x()) - seg.radius, -s.contact.margin_mm - 0.05)
              << name << " crosses the mirror plane: element " << seg.index << " at t = "
              << f.time_s;
        }
      }
      if (!symmetric) {
        for (const Segment& p : segs) {
          for (const Segment& q : segs) {
            if (p.side != "right" || q.side != "left" || p.index < vertical_begin ||
                q.index < vertical_begin)
              continue;
            ASSERT_GE(segment_distance(p, q) - p.radius - q.radius, -s.contact.margin_mm - 0.05)
                << name << ": right " << p.index << " and left " << q.index << " at t = "
                << f.time_s;
          }
        }
      }
    }
    // The check must have had something to check: the gripper touched the object.
    EXPECT_LT(closest_object, s.contact.margin_mm) << name;
  }
}

/// How deep the apex (25, 31) of a prism15-shaped triangle shifted 25 mm to the right sinks into
/// the right half's tip (its capsules), deepest over every frame of the design's simulation.
double apex_depth_mm(const std::string& model) {
  const std::vector<std::string> overrides{
      "object={\"type\":\"polygon\",\"mass_g\":5,\"mu\":0.73,"
      "\"points_mm\":[[16.69,0],[33.31,0],[25,31]]}",
      "contact.model=" + model, "environment.max_push_n=100", "material.max_strain=10",
      "contact.stiffness_n_m=10000"};
  const Scenario s = solid_bundled("prism15", overrides);
  // A long thin tip (l3 = 15, w3 = 2 mm) nearly level, whose middle comes down on the apex:
  // vertical beams at x = 2.5 l1 = 46.5 mm, bottom 28 mm below E; the tip 5° below level.
  const Genes g = Genes::parse_csv("18.6,3,5.6,3,15,2,0,5");
  std::vector<TraceFrame> frames;
  (void)simulate_gripper(s, g, [&](const TraceFrame& f) { frames.push_back(f); }, 1);
  const Vec2 apex(25, 31);
  const int tip_begin = (s.elements.upper - 1) / 2 + s.elements.vertical;
  double deepest = -1e9;
  for (const TraceFrame& f : frames) {
    const Vec2 moved = apex + Vec2(f.object_dx_mm, f.object_dy_mm);  // it barely turns
    for (const Segment& seg : segments_of(f)) {
      if (seg.side != "right" || seg.index < tip_begin) continue;
      deepest = std::max(deepest, seg.radius - point_segment_distance(moved, seg.a, seg.b));
    }
  }
  return deepest;
}

TEST(SolidContact, AThinLongTipOnAPrismApexSinksNoDeeperThanTheContactsOwnCompliance) {
  // Solid model: the apex is a feature of the contour, so its projection onto the tip is a
  // contact candidate wherever it falls. Sinking in: the margin, F/k_c of the largest contact
  // force (about 0.1 N here on 1e4 N/m: 0.01 mm) and a step of travel.
  const double solid = apex_depth_mm("solid");
  EXPECT_GT(solid, -0.01) << "the tip never reached the apex";
  EXPECT_LT(solid, 0.01 + 0.03 + 0.08);
  // The thesis' 8 samples per tip, 3·l3/8 = 5.6 mm apart on discs of 1 mm: the apex passes
  // between two of them (by r - sqrt(r² - (d/2)²) in the limit, all of the 1 mm here).
  EXPECT_GT(apex_depth_mm("thesis"), 0.3);
}

TEST(SolidContact, ATopBeamPressedOnASpikeInTheDescentTakesTheCantileverForce) {
  // Two spikes of a symmetric polygon stand under the top beam, at x = ±27 mm, 20 mm high; the
  // top beam (11 elements of l1 = 6 mm, w1 = 3 mm: clamped at the held middle element's end
  // x = 3 mm, the spike 4 l1 = 24 mm out) comes down to E at 21 mm, so its lower face (E − w1/2)
  // would pass 0.5 mm below the apex. No gravity and no friction: the spike's push is the only
  // load, and beam theory gives it from the cantilever's compliance a³/(3 E I) in series with the
  // apex contact (1/k_c) and the object's two table contacts (1/(2 k_c)).
  const std::vector<std::string> overrides{
      "object={\"type\":\"polygon\",\"mass_g\":5,\"mu\":0,\"points_mm\":[[-30,0],[30,0],"
      "[30,4],[29,4],[27,20],[25,4],[-25,4],[-27,20],[-29,4],[-30,4]]}",
      "elements.upper=11", "environment.gravity_m_s2=0", "environment.descent_mm=69",
      "contact.stiffness_n_m=100000", "simulation.rest_speed_mm_s=1e-5",
      "simulation.settle_s=100"};
  const Scenario s = solid_bundled("box", overrides);
  // Vertical beams splayed 45° out from the corner at x = 33 mm, tips level: both clear.
  const Genes g = Genes::parse_csv("6,3,3,3,3,3,45,45");
  const EvalResult r = simulate_gripper(s, g);
  ASSERT_TRUE(r.simulated) << reason_code(r.reason);
  double pushed = 0;
  for (const ContactReport& c : r.contacts) {
    if (c.side != "right") continue;
    EXPECT_NEAR(c.position_mm[0], 27, 0.1) << "only the spike's apex touches";
    pushed += c.normal_force_n;
  }
  const double e_i = s.material.youngs_modulus_pa * (s.material.thickness_mm * 1e-3) *
                     std::pow(3e-3, 3) / 12;
  const double a = 24e-3, depth = 0.5e-3, k = s.contact.stiffness_n_m;
  const double expected = depth / (a * a * a / (3 * e_i) + 1 / k + 1 / (2 * k));
  ASSERT_GT(pushed, 0);
  EXPECT_NEAR(pushed / expected, 1.0, 0.01) << "simulated " << pushed << " N, beam theory "
                                           << expected << " N";
}

TEST(SolidContact, TipsPressedTogetherOnAFlatTopStopAtTheMirrorPlane) {
  // Tips 30° below level with a 1.2 mm gap land on the box's flat top (frictionless, so they can
  // slide): pressed up, each tip turns towards level, which moves its end inwards, onto the
  // plane x = 0 where it meets its mirror image. There it stops, sunk in by no more than the
  // contact's compliance (k_c 1e4 N/m) and a step of travel.
  const Scenario s = solid_bundled("box", {"object.mu=0", "environment.max_push_n=100",
                                           "material.max_strain=10"});
  Genes g = Genes::parse_csv("6,3,4.35,3,7.07,3,10,40");
  g.l1_mm = l1_for_gap(s, g, 1.2);
  std::vector<TraceFrame> frames;
  (void)simulate_gripper(s, g, [&](const TraceFrame& f) { frames.push_back(f); }, 1);
  ASSERT_GT(frames.size(), 10u);
  double innermost = 1e9;
  for (const TraceFrame& f : frames) {
    for (const Segment& seg : segments_of(f)) {
      if (seg.index < (s.elements.upper - 1) / 2) continue;  // vertical beams and tips
      innermost = std::min(innermost, std::min(seg.a.x(), seg.b.x()) - seg.radius);
    }
  }
  EXPECT_LT(innermost, 0.05) << "the tips never reached the plane (0.6 mm away at rest)";
  EXPECT_GT(innermost, -0.1) << "a tip passed through the mirror plane";
}

// ---- the robot's force limit and the strain limit --------------------------------------------

TEST(SolidLimits, ADesignPushedPastMaxPushFailsAndOneJustWithinItDoesNot) {
  const Scenario base = solid_bundled("cylinder", {"environment.max_push_n=1000"});
  const Genes g = *base.example_genes;
  const EvalResult free = simulate_gripper(base, g);
  ASSERT_FALSE(free.penalised) << reason_code(free.reason);
  const double push = free.peak_push_n;
  ASSERT_GT(push, 0.05);
  const EvalResult within = simulate_gripper(
      solid_bundled("cylinder", {"environment.max_push_n=" + std::to_string(push * 1.001)}), g);
  EXPECT_EQ(within.reason, Reason::kNone);
  EXPECT_DOUBLE_EQ(within.f_hold_n, free.f_hold_n);
  const Scenario limited =
      solid_bundled("cylinder", {"environment.max_push_n=" + std::to_string(push * 0.999)});
  const EvalResult beyond = simulate_gripper(limited, g);
  EXPECT_EQ(beyond.reason, Reason::kPushLimit);
  EXPECT_TRUE(beyond.simulated);
  EXPECT_GT(beyond.peak_push_n, push * 0.999);
  EXPECT_GE(beyond.grade, 0);
  EXPECT_LT(beyond.grade, 1);
  EXPECT_NEAR(beyond.fitness, limited.penalties.push_limit + beyond.grade, 1e-12);
}

TEST(SolidLimits, ADesignBentPastMaxStrainFailsAndOneJustWithinItDoesNot) {
  const Scenario base = solid_bundled("cylinder", {"material.max_strain=1"});
  const Genes g = *base.example_genes;
  const EvalResult free = simulate_gripper(base, g);
  ASSERT_FALSE(free.penalised) << reason_code(free.reason);
  const double strain = free.strain.max_strain;
  ASSERT_GT(strain, 1e-4);
  EXPECT_NEAR(free.strain.max_stress_pa, strain * base.material.youngs_modulus_pa, 1e-9);
  // Where the largest strain happened before the pull: the strain limit rules the placing.
  const bool before_pull = free.strain.phase == "descent" || free.strain.phase == "hold" ||
                           free.strain.phase == "lift";
  const std::string limit_above = "material.max_strain=" + std::to_string(strain * 1.001);
  const std::string limit_below = "material.max_strain=" + std::to_string(strain * 0.999);
  EXPECT_NE(simulate_gripper(solid_bundled("cylinder", {limit_above}), g).reason,
            Reason::kOverstrained);
  const EvalResult beyond = simulate_gripper(solid_bundled("cylinder", {limit_below}), g);
  if (before_pull) {
    EXPECT_EQ(beyond.reason, Reason::kOverstrained);
    EXPECT_GT(beyond.strain.max_strain, strain * 0.999);
  } else {
    // A strain reached only in the pull bounds F_hold instead: the pull ends there.
    EXPECT_EQ(beyond.pullout.end, "overstrained");
    EXPECT_LE(beyond.f_hold_n, free.f_hold_n);
  }
}

TEST(SolidLimits, TheStrainOfAJointIsSixTimesItsMomentOverEHW2) {
  // A straight cantilever (the top beam, long thin vertical beams hanging straight down) under
  // its own weight at rest: the clamp joint's moment is the weight of the half times its lever.
  // Checked on the hold state of a design held high above the object (no contact).
  // At rest to 1e-5 mm/s: the sag's creep (b/k about 1 s) is then 1e-5 of its size.
  const Scenario s = solid_bundled("cylinder", {"environment.pos_ground_mm=400",
                                                "environment.descent_mm=1",
                                                "simulation.rest_speed_mm_s=1e-5",
                                                "simulation.settle_s=100"});
  // A stiff top beam (w1 = 5 mm) so that the sag hardly moves the levers (a 2 mm top beam
  // sagged 3° and shortened the vertical beam's lever by 6 %).
  const Genes g = Genes::parse_csv("9,5,8,2,3,2,0,0");
  const EvalResult r = simulate_gripper(s, g);
  ASSERT_TRUE(r.simulated);
  // Moment at the clamp (x = l1/2): top elements (2 of l1) and the beam below their end.
  const double rho = s.material.density_kg_m3, h = s.material.thickness_mm * 1e-3;
  const double l1 = g.l1_mm * 1e-3, l2 = g.l2_mm * 1e-3, l3 = g.l3_mm * 1e-3;
  const double w = 2e-3, w_top = 5e-3, gacc = s.environment.gravity_m_s2;
  const double top_mass = rho * 2 * l1 * w_top * h, vert_mass = rho * 5 * l2 * w * h,
               tip_mass = rho * 3 * l3 * w * h;
  // Tips point straight inwards (beta = alpha = 0): their centre is 1.5 l3 inside the corner.
  const double moment = top_mass * gacc * l1 + vert_mass * gacc * 2 * l1 +
                        tip_mass * gacc * (2 * l1 - 1.5 * l3);
  const double expected = 6 * moment / (s.material.youngs_modulus_pa * h * w_top * w_top);
  EXPECT_NEAR(r.strain.max_strain / expected, 1.0, 0.005)
      << "simulated " << r.strain.max_strain << ", beam theory " << expected;
  EXPECT_EQ(r.strain.joint, 0);
}

// ---- the lift verdict -------------------------------------------------------------------------

TEST(SolidVerdict, LiftIsTheHoldingForceAgainstLiftSafetyTimesTheWeight) {
  const Scenario s = solid_bundled("cylinder");
  const EvalResult r = simulate_gripper(s, *s.example_genes);
  ASSERT_FALSE(r.penalised);
  ASSERT_GT(r.safety_factor, 1);
  EXPECT_TRUE(r.lift);
  auto lift_with = [&](double safety) {
    return simulate_gripper(solid_bundled("cylinder", {"lift_safety=" + std::to_string(safety)}),
                            *s.example_genes)
        .lift;
  };
  EXPECT_TRUE(lift_with(r.safety_factor * 0.999));
  EXPECT_FALSE(lift_with(r.safety_factor * 1.001));
  // The thesis' x16 is not GripFarm's rule: a design holding 1/16 of the weight does not lift.
  EXPECT_FALSE(simulate_gripper(solid_bundled("cylinder", {"object.mass_g=" +
                                                           std::to_string(10 * r.safety_factor *
                                                                          8)}),
                                *s.example_genes)
                   .lift);
}

}  // namespace
}  // namespace gripfarm
