// The thesis' checks (MODEL.md §5) at their boundaries, in the thesis contact model whose
// pre-checks they are (the solid model's width-aware pre-checks: tests/worker/solid_model_test):
// each input sits 1 % on either side of the boundary, which the test derives from the geometry
// (a = sin(alpha)·n_vert·l2, c = cos(beta - alpha)·n_tip·l3, the top beam's half length
// n_upper·l1/2, the object's size).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

#include "common/buildability.hpp"
#include "common/scenario.hpp"

namespace gripfarm {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Scenario scenario_of(const nlohmann::json& object) {
  return parse_scenario({{"object", object}, {"contact", {{"model", "thesis"}}}});
}

const nlohmann::json kCylinder = {
    {"type", "cylinder"}, {"mass_g", 10}, {"mu", 0.72}, {"radius_mm", 23.6}};
const nlohmann::json kBox = {{"type", "box"},  {"mass_g", 6},     {"mu", 0.72},
                             {"width_mm", 28}, {"height_mm", 31}, {"edge_radius_mm", 3}};
const nlohmann::json kPrism = {
    {"type", "prism"}, {"mass_g", 5}, {"mu", 0.72}, {"height_mm", 30}, {"half_angle_deg", 30}};

std::optional<Reason> precheck_reason(const Scenario& s, const Genes& g) {
  const auto failed = precheck(s, g);
  return failed ? std::optional<Reason>(failed->reason) : std::nullopt;
}

TEST(Precheck, TipCrossingStartsWhereStraightTipsReachTheCentreLine) {
  const Scenario s = scenario_of(kCylinder);
  // alpha = beta = 0: a = 0, c = n_tip·l3; the tips meet at x = 0 when c = n_upper·l1/2.
  const double l1 = 4;
  const double l3_at_boundary = s.elements.upper * l1 / 2 / s.elements.tip;
  Genes g{l1, 3, 10, 3, 0, 3, 0, 0};
  g.l3_mm = 0.99 * l3_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), std::nullopt);
  g.l3_mm = 1.01 * l3_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), Reason::kTipCrossing);
  EXPECT_EQ(precheck(s, g)->penalty, s.penalties.tip_crossing);
}

TEST(Precheck, TipCrossingAccountsForSplayedBeamsAndTurnedTips) {
  const Scenario s = scenario_of(kCylinder);
  const double l1 = 6, l2 = 9, alpha = 10, beta = 40;
  const double a = std::sin(alpha * kDeg) * s.elements.vertical * l2;
  // c - a = n_upper·l1/2 at the boundary, with c = cos(beta - alpha)·n_tip·l3.
  const double l3_at_boundary =
      (s.elements.upper * l1 / 2 + a) / (std::cos((beta - alpha) * kDeg) * s.elements.tip);
  Genes g{l1, 3, l2, 3, 0, 3, alpha, beta};
  g.l3_mm = 0.99 * l3_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), std::nullopt);
  g.l3_mm = 1.01 * l3_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), Reason::kTipCrossing);
}

TEST(Precheck, UpperEdgeHitOnABoxStartsWhereTheBeamsComeDownOnItsLid) {
  const Scenario s = scenario_of(kBox);
  // Straight beams (alpha = 0, a = 0) land on the lid while n_upper·l1/2 <= W/2.
  const double l1_at_boundary = 2 * (28.0 / 2) / s.elements.upper;
  Genes g{0, 3, 10, 3, 3, 3, 0, 80};  // tips nearly upright: c is far below the tip crossing
  g.l1_mm = 0.99 * l1_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), Reason::kUpperEdgeHit);
  EXPECT_EQ(precheck(s, g)->penalty, s.penalties.upper_edge_hit);
  g.l1_mm = 1.01 * l1_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), std::nullopt);
}

TEST(Precheck, UpperEdgeHitOnAPrismUsesItsBaseHalfWidthAndTheBeamsSplay) {
  const Scenario s = scenario_of(kPrism);
  const double half_base = 30 * std::tan(30 * kDeg);
  const double l2 = 8, alpha = 5;
  const double a = std::sin(alpha * kDeg) * s.elements.vertical * l2;
  const double l1_at_boundary = 2 * (half_base - a) / s.elements.upper;
  Genes g{0, 3, l2, 3, 3, 3, alpha, 60};
  g.l1_mm = 0.99 * l1_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), Reason::kUpperEdgeHit);
  g.l1_mm = 1.01 * l1_at_boundary;
  EXPECT_EQ(precheck_reason(s, g), std::nullopt);
}

TEST(Precheck, RoundObjectsHaveNoUpperEdgePrecheck) {
  // A top beam far narrower than the cylinder passes the pre-check: the thesis checks round
  // objects for beams in the object only after simulating.
  const Scenario s = scenario_of(kCylinder);
  EXPECT_EQ(precheck_reason(s, Genes{1, 3, 10, 3, 3, 3, 0, 80}), std::nullopt);
}

/// A final state that passes every post-check on the cylinder: beam ends beside and below its
/// top, tips apart, some support, no push on the table.
FinalShape passing_shape() {
  FinalShape f;
  f.beam_end_left = Vec2(-30, 30);
  f.beam_end_right = Vec2(30, 30);
  f.tip_left = Vec2(-10, 20);
  f.tip_right = Vec2(10, 20);
  f.support_n = 0.5;
  f.ground_force_n = 0;
  return f;
}

std::optional<Reason> postcheck_reason(const Scenario& s, const FinalShape& f) {
  const auto failed = postcheck(s, ObjectShape::from_spec(s.object, 1.0), f);
  return failed ? std::optional<Reason>(failed->reason) : std::nullopt;
}

TEST(Postcheck, ThePassingShapePassesAndBeamsInTheObjectAreAnUpperEdgeHit) {
  const Scenario s = scenario_of(kCylinder);
  FinalShape f = passing_shape();
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.beams_penetrate_object = true;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kUpperEdgeHit);
}

TEST(Postcheck, BeamCrossingStartsWhereABeamEndPassesTheCentreLine) {
  const Scenario s = scenario_of(kCylinder);
  const double step = 0.01 * 23.6;  // 1 % of the object's half width either side of x = 0
  FinalShape f = passing_shape();
  f.beam_end_right.x() = step;
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.beam_end_right.x() = -step;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kBeamCrossing);
  f = passing_shape();
  f.beam_end_left.x() = -step;
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.beam_end_left.x() = step;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kBeamCrossing);
}

TEST(Postcheck, TipsCrossingStartsWhereTheRightTipEndPassesTheLeftOne) {
  const Scenario s = scenario_of(kCylinder);
  FinalShape f = passing_shape();
  f.tip_left.x() = 2;  // both tips right of the centre line; the boundary is tip_right.x = 2
  f.tip_right.x() = 2 * 1.01;
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.tip_right.x() = 2 * 0.99;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kTipsCrossing);
}

TEST(Postcheck, NotLowEnoughStartsAtTheObjectsTopMinusTheDepth) {
  for (const auto& object : {kCylinder, kBox}) {
    const Scenario s = scenario_of(object);
    // The cylinder's top is its diameter; the box's its height, less the thesis' 6 mm.
    const double top = object["type"] == "cylinder" ? 2 * 23.6 : 31.0;
    const double boundary = top - s.penalties.low_enough_depth_mm;
    for (const bool left : {false, true}) {
      FinalShape f = passing_shape();
      f.beam_end_left.y() = f.beam_end_right.y() = 0.5 * boundary;
      Vec2& end = left ? f.beam_end_left : f.beam_end_right;
      end.y() = 0.99 * boundary;
      EXPECT_EQ(postcheck_reason(s, f), std::nullopt) << object["type"];
      end.y() = 1.01 * boundary;
      EXPECT_EQ(postcheck_reason(s, f), Reason::kNotLowEnough) << object["type"];
    }
  }
}

TEST(Postcheck, HitsGroundStartsPastTheGroundForceLimit) {
  const Scenario s = scenario_of(kCylinder);
  FinalShape f = passing_shape();
  f.ground_force_n = 0.99 * s.penalties.ground_force_limit_n;
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.ground_force_n = 1.01 * s.penalties.ground_force_limit_n;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kHitsGround);
}

TEST(Postcheck, NoContactIsExactlyZeroSupport) {
  const Scenario s = scenario_of(kCylinder);
  FinalShape f = passing_shape();
  f.support_n = 0.01 * 1e-3;  // 1 % of a milli-newton still counts as contact
  EXPECT_EQ(postcheck_reason(s, f), std::nullopt);
  f.support_n = 0;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kNoContact);
  f.support_n = -0.01 * 1e-3;
  EXPECT_EQ(postcheck_reason(s, f), Reason::kNoContact);
}

}  // namespace
}  // namespace gripfarm
